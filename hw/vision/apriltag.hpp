// AprilTag (36h11) detection and camera_T_target from one tag (OpenCV's ArUco module, which
// reads the AprilTag dictionaries). Poses are 4x4 matrices: p_camera = camera_T_target * p_target.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "hw/vision/chessboard.hpp"

namespace hec::hw {

/// One square AprilTag of the 36h11 family with black border side `size` (session length unit).
/// Target frame: origin at the tag centre, x to the tag's right, y to its top, z out of the tag
/// towards the camera. The tag's id fixes its orientation, so there is no flip ambiguity.
struct AprilTagSpec {
  double size = 1;
  int id = -1;  ///< the tag to use; -1: the only tag in the image
};

/// The 4 tag corners in the target frame, in the order of the detected corners (top-left,
/// top-right, bottom-right, bottom-left of the tag).
std::vector<cv::Point3f> apriltag_points(const AprilTagSpec& spec);

/// Finds the tag (ArUco detector with AprilTag corner refinement). Not found when there is no
/// 36h11 tag, or several and spec.id does not pick one.
CornerDetection detect_apriltag(const cv::Mat& image, const AprilTagSpec& spec);

/// camera_T_target by IPPE for squares, refined by Levenberg-Marquardt.
TargetPose solve_apriltag_pose(const std::vector<cv::Point2f>& corners, const AprilTagSpec& spec,
                               const Intrinsics& intrinsics);

}  // namespace hec::hw
