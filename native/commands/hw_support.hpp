// Shared pieces of the hardware commands (detect, record, sim-robot): pattern detection over a
// whole session. Include LAST (imports hec modules through support.hpp).
#pragma once
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "hw/vision/chessboard.hpp"
#include "../support.hpp"

namespace hec::cli {

/// Outcome of detecting the pattern in one session frame.
struct FrameDetectionInfo {
  bool found = false;
  std::string reason;  ///< why there is no camera pose
  double reprojection_rms_px = 0;
  bool flipped_by_motion = false;
};

/// Board description of a session; throws Failure if the session has no usable chessboard target.
hw::ChessboardSpec chessboard_of(const Session& s);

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
