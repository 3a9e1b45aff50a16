// Chessboard detection with sub-pixel corners in a consistent order, intrinsic calibration and
// camera_T_target by PnP (OpenCV). Poses are 4x4 matrices: p_camera = camera_T_target * p_target.
#pragma once
#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace hec::hw {

/// A chessboard of cols x rows inner corners with squares of `square` (session length unit).
/// Target frame: origin at the first inner corner, x along a row (cols), y along a column
/// (rows), z = x cross y (into the board when seen from the camera).
struct ChessboardSpec {
  int cols = 9, rows = 6;
  double square = 1;
};

/// Pinhole intrinsics with OpenCV's distortion k1 k2 p1 p2 [k3].
struct Intrinsics {
  int width = 0, height = 0;
  cv::Matx33d K = cv::Matx33d::eye();
  std::vector<double> distortion;
};

/// Corners of one image, or the reason why none were found.
struct CornerDetection {
  std::vector<cv::Point2f> corners;  ///< cols*rows, row by row; empty when not found
  std::string reason;                ///< why not found
  bool found() const { return !corners.empty(); }
};

/// Pose of the target in one image.
struct TargetPose {
  std::optional<Eigen::Matrix4d> camera_T_target;  ///< empty when PnP failed
  double reprojection_rms_px = 0;
  std::string reason;
};

/// Target points (hec::target_points, session unit) as OpenCV's.
std::vector<cv::Point3f> as_cv_points(const std::vector<Eigen::Vector3d>& points);

/// The 3D corner positions in the target frame, in the order of the detected corners.
std::vector<cv::Point3f> chessboard_points(const ChessboardSpec& spec);

/// Finds the inner corners (findChessboardCorners + cornerSubPix) and puts them in the canonical order: the first row
/// runs towards +x in the image. For a board with cols != rows only a 180-degree ambiguity remains, which this removes
/// for camera rotations about the optical axis below 90 degrees; see orient_by_motion().
CornerDetection detect_chessboard(const cv::Mat& image, const ChessboardSpec& spec);

/// Reverses the corner order (the 180-degree flip of the board's frame).
std::vector<cv::Point2f> flipped_corners(const std::vector<cv::Point2f>& corners);

/// The pose of the flipped target frame: camera_T_target * F, with F = Rz(180 deg) moved to the
/// last corner ((cols-1) s, (rows-1) s, 0).
Eigen::Matrix4d flip_target_frame(const Eigen::Matrix4d& camera_T_target, const ChessboardSpec& spec);

/// camera_T_target by PnP (iterative, refined by Levenberg-Marquardt) and its RMS reprojection error.
TargetPose solve_target_pose(const std::vector<cv::Point2f>& corners, const ChessboardSpec& spec,
                             const Intrinsics& intrinsics);

/// camera_T_target of any planar target from matched target points and image points: PnP with
/// `pnp_method` (a cv::SOLVEPNP_* flag), refined by Levenberg-Marquardt; the RMS reprojection error.
TargetPose solve_planar_pose(const std::vector<cv::Point3f>& target_points,
                             const std::vector<cv::Point2f>& image_points, const Intrinsics& intrinsics,
                             int pnp_method);

/// Whether target points span a plane rather than a line: the smaller spread over the larger
/// above 1 % (a row of corners alone leaves the board's tilt about it open).
bool points_span_plane(const std::vector<cv::Point3f>& points);

/// The image as 8-bit grey (colour and deeper images converted).
cv::Mat gray8(const cv::Mat& image);

/// Intrinsic calibration (calibrateCamera: fx, fy, cx, cy, k1, k2, p1, p2, k3) from the corner
/// sets of several images. Returns the RMS reprojection error in pixels.
double calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& corner_sets, const ChessboardSpec& spec,
                            cv::Size image_size, Intrinsics& out);

/// The same from views of any planar target, each image's points with the target points they
/// are (a partial view's subset): object_sets[k][j] is seen at image_sets[k][j].
double calibrate_intrinsics(const std::vector<std::vector<cv::Point3f>>& object_sets,
                            const std::vector<std::vector<cv::Point2f>>& image_sets, cv::Size image_size,
                            Intrinsics& out);

/// Makes the target frame consistent across frames using the robot: the rotation angle of every
/// relative camera motion must equal that of the matching robot motion (A X = X B preserves
/// angles). For each frame, picks the original or the flipped target frame, whichever matches
/// the first frame with a pose better. Returns the indices (into the vectors) that were flipped.
std::vector<std::size_t> orient_by_motion(std::vector<std::optional<Eigen::Matrix4d>>& camera_T_target,
                                          const std::vector<Eigen::Matrix4d>& base_T_hand, bool eye_in_hand,
                                          const ChessboardSpec& spec);

}  // namespace hec::hw
