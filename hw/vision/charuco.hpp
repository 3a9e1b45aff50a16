// ChArUco board detection (OpenCV's aruco module: markers, corners interpolated between them,
// sub-pixel refinement) and camera_T_target by PnP from the corners found, which may be any
// part of the board. Poses are 4x4 matrices: p_camera = camera_T_target * p_target.
#pragma once
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "hw/vision/chessboard.hpp"

namespace hec::hw {

/// OpenCV's ChArUco board: squares_x by squares_y squares of side `square` with markers of side
/// `marker` (session length unit) from `dictionary` (an OpenCV name, "DICT_6X6_250"). Target
/// frame: OpenCV's board frame; inner corner k at ((k % (squares_x - 1)) + 1,
/// (k / (squares_x - 1)) + 1) * square, z = 0. The markers' ids fix the frame: no flip.
struct CharucoSpec {
  int squares_x = 5, squares_y = 7;
  double square = 1, marker = 0.5;
  std::string dictionary = "DICT_6X6_250";
};

/// The board as OpenCV draws it: squares_x * pixels_per_square columns, squares_y *
/// pixels_per_square rows, the markers' bitmaps in their squares; the board frame's y axis up
/// the image. Empty for an unknown dictionary.
cv::Mat draw_charuco(const CharucoSpec& spec, int pixels_per_square);

/// The board's inner corners in the target frame, by corner number.
std::vector<cv::Point3f> charuco_points(const CharucoSpec& spec);

/// Corners of a partial view: their numbers and pixels.
struct CharucoDetection {
  std::vector<int> ids;
  std::vector<cv::Point2f> corners;
  std::string reason;  ///< why there are too few for a pose
  bool found() const { return !ids.empty(); }
};

/// Finds the board's markers and the corners between them. Not found (with the reason) when
/// fewer than `min_corners` corners are seen, or when they lie on one line.
CharucoDetection detect_charuco(const cv::Mat& image, const CharucoSpec& spec, const Intrinsics* intrinsics,
                                int min_corners = 6);

/// camera_T_target by PnP from the corners found (iterative, refined by Levenberg-Marquardt).
TargetPose solve_charuco_pose(const CharucoDetection& d, const CharucoSpec& spec, const Intrinsics& intrinsics);

/// The same for any coded target's partial view: `points` holds the target's points by number.
TargetPose solve_partial_view_pose(const CharucoDetection& d, const std::vector<cv::Point3f>& points,
                                   const Intrinsics& intrinsics);

}  // namespace hec::hw
