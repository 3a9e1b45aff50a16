// `hec import FORMAT INPUT... -o SESSION`: sessions from other tools' files.
#include <fmt/core.h>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../importers.hpp"

namespace hec::cli {
namespace {

struct ImportArgs {
  std::string format;
  std::vector<std::string> inputs;
  std::string output;
  std::string setup;
  std::string unit = "m", robot_unit, camera_unit;
  std::string session_unit;
  std::string camera_poses = "target_T_camera", robot_poses = "base_T_hand";
  std::string rotation, robot_rotation, camera_rotation;
  std::string robot_model;
  std::string camera_info;
  double max_dt = 0.01;
  std::string pairing;
  std::string target;
};

RotationConvention convention(const std::string& text, const char* option) {
  const auto c = rotation_convention_from_string(text);
  if (!c)
    throw Failure(exit_usage, fmt::format("{}: expected quat-xyzw, quat-wxyz, rotvec, matrix, euler-ABC-deg|rad or "
                                          "fixed-ABC-deg|rad (ABC three different axes of x y z; docs/cli.md), got "
                                          "\"{}\"",
                                          option, text));
  return *c;
}

void run(const ImportArgs& a) {
  ImportOptions o;
  if (!a.setup.empty()) {
    o.setup = setup_from_string(a.setup);
    if (!o.setup) throw Failure(exit_usage, "--setup: expected eye-in-hand or eye-to-hand, got \"" + a.setup + "\"");
  }
  o.input_unit = a.unit;
  if (!a.robot_unit.empty()) o.robot_unit = a.robot_unit;
  if (!a.camera_unit.empty()) o.camera_unit = a.camera_unit;
  if (!a.session_unit.empty()) o.session_unit = a.session_unit;
  o.max_time_difference = a.max_dt;
  o.pairing_given = !a.pairing.empty();
  o.pairing = a.pairing == "nearest" ? Pairing::nearest : a.pairing == "index" ? Pairing::index : Pairing::stream;
  o.camera_files_hold_target_T_camera = a.camera_poses == "target_T_camera";
  o.robot_files_hold_hand_T_base = a.robot_poses == "hand_T_base";
  if (!a.rotation.empty()) o.robot_rotation = o.camera_rotation = convention(a.rotation, "--rotation");
  if (!a.robot_rotation.empty()) o.robot_rotation = convention(a.robot_rotation, "--robot-rotation");
  if (!a.camera_rotation.empty()) o.camera_rotation = convention(a.camera_rotation, "--camera-rotation");
  o.camera_info_path = a.camera_info;
  o.output_path = a.output;
  o.target = a.target;
  const bool stamped = a.format == "csv" || a.format == "tum";
  if (!stamped && (!a.rotation.empty() || !a.robot_rotation.empty() || !a.camera_rotation.empty() ||
                   !a.robot_unit.empty() || !a.camera_unit.empty() || !a.pairing.empty()))
    throw Failure(exit_usage, "import " + a.format +
                                  ": --rotation, --robot-rotation, --camera-rotation, --robot-unit, --camera-unit and "
                                  "--pairing are for csv and tum");
  const auto need_inputs = [&](std::size_t n, const char* what) {
    if (a.inputs.size() != n)
      throw Failure(exit_usage,
                    fmt::format("import {}: expected {}, got {} input(s)", a.format, what, a.inputs.size()));
  };
  Session s;
  if (a.format == "visp") {
    need_inputs(1, "one folder");
    s = import_visp(a.inputs[0], o);
  } else if (a.format == "moveit") {
    need_inputs(1, "one pose_samples.json");
    s = import_moveit(a.inputs[0], o);
  } else if (a.format == "csv") {
    need_inputs(2, "two files (hand poses, camera poses)");
    s = import_csv(a.inputs[0], a.inputs[1], o);
  } else if (a.format == "tum") {
    need_inputs(2, "two files (hand trajectory, camera trajectory)");
    s = import_tum(a.inputs[0], a.inputs[1], o);
  } else {
    throw Failure(exit_usage, "import: unknown format \"" + a.format + "\" (visp, moveit, csv, tum)");
  }
  if (!a.robot_model.empty()) s.robot_model = a.robot_model;
  write_file_atomic(a.output, to_json(s));
  std::size_t with_camera = 0;
  for (const auto& f : s.frames) with_camera += f.camera_T_target ? 1 : 0;
  fmt::print(stderr, "hec: wrote {} ({} frames, {} with a camera pose{}, {}, lengths in {})\n", a.output,
             s.frames.size(), with_camera,
             s.robot_stream.empty() ? "" : fmt::format(", a robot stream of {} poses", s.robot_stream.size()),
             to_string(s.setup), s.length_unit);
}

}  // namespace

void add_import_command(CLI::App& app) {
  auto args = std::make_shared<ImportArgs>();
  auto* c = app.add_subcommand("import", "Convert another tool's data into a session file");
  c->add_option("format", args->format, "visp | moveit | csv | tum")
      ->required()
      ->check(CLI::IsMember({"visp", "moveit", "csv", "tum"}));
  c->add_option("inputs", args->inputs,
                "visp: a folder; moveit: pose_samples.json; csv, tum: hand-pose file then camera-pose file")
      ->required();
  c->add_option("-o,--output", args->output, "Session file to write")->required();
  c->add_option("--setup", args->setup,
                "eye-in-hand | eye-to-hand (default: visp, csv, tum eye-in-hand; moveit eye-to-hand)")
      ->check(CLI::IsMember({"eye-in-hand", "eye-to-hand"}));
  c->add_option("--unit", args->unit, "csv, tum: length unit of both files: m, mm, cm or in")
      ->check(CLI::IsMember({"m", "mm", "cm", "in"}))
      ->capture_default_str();
  c->add_option("--robot-unit", args->robot_unit, "csv, tum: length unit of the hand file (over --unit)")
      ->check(CLI::IsMember({"m", "mm", "cm", "in"}));
  c->add_option("--camera-unit", args->camera_unit, "csv, tum: length unit of the camera file (over --unit)")
      ->check(CLI::IsMember({"m", "mm", "cm", "in"}));
  c->add_option("--session-unit", args->session_unit, "Length unit written to the session (default: the input's, or m)")
      ->check(CLI::IsMember({"m", "mm"}));
  c->add_option("--rotation", args->rotation,
                "csv, tum: how both files write rotations: quat-xyzw (default), quat-wxyz, rotvec (radians), "
                "matrix (16 numbers of the 4x4 pose instead of x y z and the rotation), euler-ABC-deg|rad or "
                "fixed-ABC-deg|rad (docs/cli.md: UR, KUKA, ABB, Fanuc, AUBO)");
  c->add_option("--robot-rotation", args->robot_rotation, "csv, tum: --rotation for the hand file only");
  c->add_option("--camera-rotation", args->camera_rotation, "csv, tum: --rotation for the camera file only");
  c->add_option("--robot-poses", args->robot_poses,
                "csv, tum: the first file holds base_T_hand (the hand in the base frame) or hand_T_base")
      ->check(CLI::IsMember({"base_T_hand", "hand_T_base"}))
      ->capture_default_str();
  c->add_option("--camera-poses", args->camera_poses,
                "csv, tum: the second file holds target_T_camera (camera pose in the target frame) or camera_T_target")
      ->check(CLI::IsMember({"target_T_camera", "camera_T_target"}))
      ->capture_default_str();
  c->add_option("--pairing", args->pairing,
                "csv, tum: stream (the hand file as a robot stream, hec calibrate finds the time offset; the default "
                "with times) | nearest (pairs by nearest time stamp within --max-dt) | index (row i with row i; "
                "files without a time column)")
      ->check(CLI::IsMember({"stream", "nearest", "index"}));
  c->add_option("--max-dt", args->max_dt, "csv, tum with --pairing nearest: largest time difference of a pair [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--camera-info", args->camera_info,
                "Camera intrinsics from a ROS camera_info YAML or an OpenCV FileStorage file (YAML or XML)");
  c->add_option("--robot-model", args->robot_model, "Robot model written to the session");
  c->add_option("--target", args->target,
                "The target as JSON or @FILE, lengths in the session's unit (docs/session-format.md): e.g. "
                "'{\"type\": \"charuco\", \"squares_x\": 5, \"squares_y\": 7, \"square\": 0.036, \"marker\": "
                "0.018, \"dictionary\": \"DICT_6X6_250\"}'; replaces the input's")
      ->type_name("JSON|@FILE");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
