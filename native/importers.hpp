// Importers from other tools' files into sessions. Include last (see support.hpp).
#pragma once
#include <optional>
#include <string>
#include <vector>

#include "support.hpp"

namespace hec::cli {

/// How csv and tum rows are paired into frames.
enum class Pairing {
  stream,   ///< the hand file is the robot stream, every camera row a frame with its time
  nearest,  ///< hand and camera rows whose time stamps differ by at most max_time_difference
  index,    ///< row i of the hand file with row i of the camera file (files without times too)
};

/// What the command line says where a format does not.
struct ImportOptions {
  std::optional<Setup> setup;                          ///< empty: the format's default
  std::string input_unit = "m";                        ///< csv, tum: unit of the translations in both files
  std::optional<std::string> robot_unit, camera_unit;  ///< csv, tum: per file (m, mm, cm, in), over input_unit
  std::optional<std::string> session_unit;             ///< unit written; empty: the robot file's unit (m or mm)
  Pairing pairing = Pairing::stream;                   ///< csv, tum; files without times are paired by index
  bool pairing_given = false;                          ///< the command line chose the pairing
  double max_time_difference = 0.01;                   ///< csv, tum, nearest pairs: pairing tolerance in seconds
  bool camera_files_hold_target_T_camera = true;       ///< csv, tum: second file is the camera pose in the target frame
  bool robot_files_hold_hand_T_base = false;           ///< csv, tum: the first file holds the inverse robot poses
  /// csv, tum: how each file writes its rotations (the ethz-asl and TUM layouts: x y z w).
  RotationConvention robot_rotation{RotationConvention::Kind::quat_xyzw};
  RotationConvention camera_rotation{RotationConvention::Kind::quat_xyzw};
  std::string camera_info_path;  ///< intrinsics from a ROS camera_info YAML or an OpenCV FileStorage file
  std::string output_path;       ///< where the session goes (image paths are relative to it)
  /// The target's description (docs/session-format.md, "target"), as JSON text or @FILE; lengths
  /// in the written session's unit. It replaces what the input describes.
  std::string target;
};

/// The target description of `text` (JSON, or @FILE for a file's): checked as a session's
/// `target` in the unit `length_unit`. Throws Failure naming the field that is wrong.
TargetInfo target_description(const std::string& text, const std::string& length_unit);

/// Intrinsics from a ROS camera_info YAML (ROS 1 camera_calibration_parsers or a ROS 2 message:
/// image_width/width, camera_matrix/k, distortion_coefficients/d, plumb_bob or rational
/// polynomial) or an OpenCV FileStorage file, YAML or XML (camera_matrix / cameraMatrix / K,
/// distortion_coefficients / dist_coeffs / distCoeffs / D, image_width and image_height, or
/// width and height, or image_size). Throws Failure naming the file and the field.
CameraInfo read_camera_info(const std::string& path);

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
