// Kalibr's AprilGrid: a grid of AprilTags found by OpenCV's aruco module (its AprilTag
// dictionaries, the AprilTag library's codes), each tag's four corners numbered as Kalibr numbers
// them, any part of the grid; camera_T_target by PnP from the corners found. Poses are 4x4
// matrices: p_camera = camera_T_target * p_target.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "hw/vision/charuco.hpp"
#include "hw/vision/chessboard.hpp"

namespace hec::hw {

/// tags_x by tags_y tags of `family` ("tag36h11") with side `tag` (session length unit, edge to
/// edge of the black border), `spacing` apart as a fraction of the side (Kalibr's tagSpacing).
/// Tag t at column t % tags_x and row t / tags_x from the bottom; target frame and corner
/// numbers as hec::target_points gives them (Kalibr's): x right, y up the printed grid.
struct AprilGridSpec {
  int tags_x = 6, tags_y = 6;
  double tag = 1, spacing = 0.3;
  std::string family = "tag36h11";
};

/// The bits across one of the grid's tags: its code's and Kalibr's black border of 2 bits on
/// either side (10 for tag36h11).
int aprilgrid_tag_bits(const AprilGridSpec& spec);

/// The grid as Kalibr prints it (kalibr_create_target_pdf), upright (tag 0 at the bottom left):
/// each tag's code turned by 180 degrees inside a black border of 2 bits, a black square of the
/// gap's side at every tag corner; `pixels_per_tag` a multiple of aprilgrid_tag_bits(); white
/// between the tags and a white border of one gap (round(spacing * pixels_per_tag)) around the
/// grid, so that the grid's origin is that many pixels in from the image's bottom left. Empty for
/// an unknown family.
cv::Mat draw_aprilgrid(const AprilGridSpec& spec, int pixels_per_tag);

/// The grid's tag corners in the target frame, by corner number.
std::vector<cv::Point3f> aprilgrid_points(const AprilGridSpec& spec);

/// The grid's tags found in the image and their corners by number (a partial view is one);
/// tags whose ids the grid does not have are ignored. With `intrinsics` the tags are found in
/// the image undistorted (where their edges are straight lines, as the refinement fits them) and
/// their corners mapped back. Not found (with the reason) when fewer than `min_corners` corners
/// are seen, or when they lie on one line.
CharucoDetection detect_aprilgrid(const cv::Mat& image, const AprilGridSpec& spec, const Intrinsics* intrinsics,
                                  int min_corners = 6);

/// camera_T_target by PnP from the corners found (iterative, refined by Levenberg-Marquardt).
TargetPose solve_aprilgrid_pose(const CharucoDetection& d, const AprilGridSpec& spec, const Intrinsics& intrinsics);

}  // namespace hec::hw
