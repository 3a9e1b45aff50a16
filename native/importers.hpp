// Importers from other tools' files into sessions. Include last (see support.hpp).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "support.hpp"

namespace hec::cli {

/// What the command line says where a format does not.
struct ImportOptions {
  std::optional<Setup> setup;                     ///< empty: the format's default
  std::string input_unit = "m";                   ///< csv, tum: unit of the translations in the files
  std::optional<std::string> session_unit;        ///< unit written; empty: the input's unit
  bool nearest_pairs = false;                     ///< csv, tum: pair by nearest time stamp instead of a robot stream
  double max_time_difference = 0.01;              ///< csv, tum, nearest pairs: pairing tolerance in seconds
  bool camera_files_hold_target_T_camera = true;  ///< csv, tum: second file is the camera pose in the target frame
  std::string output_path;                        ///< where the session goes (image paths are relative to it)
};

/// A folder of ViSP pose files (pose_fPe_N + pose_cPo_N, or *_pose_rPe_N with images).
Session import_visp(const std::string& folder, const ImportOptions& options);
/// MoveIt calibration's pose_samples.json: [[base_T_hand 4x4, camera_T_target 4x4], ...], metres.
Session import_moveit(const std::string& file, const ImportOptions& options);
/// ethz-asl hand_eye_calibration CSV: `t, x, y, z, q_x, q_y, q_z, q_w`, hand file + camera file:
/// the hand file becomes the robot stream, each camera row a frame with its time (or, with
/// nearest_pairs, frames of hand and camera rows paired by time stamp).
Session import_csv(const std::string& hand_file, const std::string& camera_file, const ImportOptions& options);
/// TUM trajectories `timestamp tx ty tz qx qy qz qw`, hand file + camera file.
Session import_tum(const std::string& hand_file, const std::string& camera_file, const ImportOptions& options);

}  // namespace hec::cli
