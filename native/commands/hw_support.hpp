// Shared pieces of the hardware commands (detect, record, sim-robot): pattern detection over a
// whole session. Include LAST (imports hec modules through support.hpp).
#pragma once
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "hw/vision/aprilgrid.hpp"
#include "hw/vision/apriltag.hpp"
#include "hw/vision/charuco.hpp"
#include "hw/vision/chessboard.hpp"
#include "hw/vision/circles.hpp"
#include "../support.hpp"

namespace hec::cli {

/// Outcome of detecting the pattern in one session frame.
struct FrameDetectionInfo {
  bool found = false;
  std::string reason;  ///< why there is no camera pose
  double reprojection_rms_px = 0;
  bool flipped_by_motion = false;
};

/// The session's pattern: a chessboard, one AprilTag 36h11, a ChArUco board, an AprilGrid or a
/// circle grid.
struct PatternSpec {
  bool apriltag = false, charuco = false, aprilgrid = false, circles = false;
  hw::ChessboardSpec board;  // (for a circle grid without a marked origin: its 180-degree turn)
  hw::AprilTagSpec tag;
  hw::CharucoSpec coded;
  hw::AprilGridSpec tags;
  hw::CircleGridSpec grid;
  /// Identified corner by corner, so that any part of it counts (corner_ids).
  bool partial_views() const { return charuco || aprilgrid; }
  /// The numbering can turn by 180 degrees between images: undone with the robot's motions.
  bool ambiguous() const {
    return !apriltag && !partial_views() && !(circles && (grid.asymmetric || grid.marked_origin));
  }
};

/// The session's target as a pattern to detect; throws Failure naming what is missing.
PatternSpec pattern_of(const Session& s);

/// The pattern's image points in one image: a chessboard's, a tag's or a grid's in the target's
/// order, or a ChArUco board's or an AprilGrid's, any part of it, with their numbers.
struct PatternDetection {
  hw::CornerDetection corners;
  hw::CharucoDetection coded;
  std::string reason;  ///< why not found
  bool found() const { return corners.found() || coded.found(); }
};
PatternDetection detect_pattern(const cv::Mat& image, const PatternSpec& pattern, const hw::Intrinsics* intrinsics);

/// camera_T_target by PnP from a detection.
hw::TargetPose pose_of_pattern(const PatternDetection& d, const PatternSpec& pattern, const hw::Intrinsics& intr);

/// The detection's image points into the frame (corners, and a ChArUco view's corner_ids);
/// `flipped`: in the order of the target frame turned by 180 degrees.
void store_points(SessionFrame& f, const PatternDetection& d, bool flipped);

/// Intrinsics of the session's camera.
hw::Intrinsics intrinsics_of(const CameraInfo& c);
/// The session's camera description from intrinsics.
CameraInfo camera_info_of(const hw::Intrinsics& in);

/// Fills camera_T_target of every frame with an image (and the intrinsics when the session has
/// none, or when `recalibrate`): detection, optional calibrateCamera, PnP, order check against
/// the robot motions. Image paths are relative to `session_dir`. A frame without a pose gets
/// its reason under "detection" in its extra fields. Returns one entry per frame.
std::vector<FrameDetectionInfo> detect_session(Session& s, const std::filesystem::path& session_dir, bool recalibrate,
                                               bool quiet = false);

/// Stores `info` as the frame's "detection" extra field (keeping other extra fields).
void set_detection_extra(SessionFrame& f, const FrameDetectionInfo& info);

/// Pose from a 4x4 matrix / matrix from a pose.
Pose pose_of(const Eigen::Matrix4d& m);
Eigen::Matrix4d matrix_of(const Pose& p);

/// Detected image points as the session stores them (SessionFrame::corners).
std::vector<std::array<double, 2>> corners_of(const std::vector<cv::Point2f>& points);

}  // namespace hec::cli
