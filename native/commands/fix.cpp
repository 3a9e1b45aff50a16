// `hec fix SESSION -o OUT`: a corrected copy of a session (what the input doctor's findings
// propose): poses inverted, rotations re-read, translations scaled, camera poses shifted, the
// setup changed. Written atomically; nothing else changes, and the session records the change.
#include <fmt/core.h>
#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "../support.hpp"

namespace hec::cli {
namespace {

struct FixArgs {
  std::string session_path, output;
  bool invert_robot = false, invert_camera = false;
  std::string setup, robot_rotation, camera_rotation;
  double robot_length_scale = 1, camera_length_scale = 1;
  int shift_camera = 0;
};

/// `inverse`, or the convention the numbers were really written in (docs/cli.md, "Rotation conventions").
RotationFix rotation_fix(const std::string& text, const char* option) {
  if (text == "inverse") return {RotationFix::Kind::inverse, {}};
  const auto c = rotation_convention_from_string(text);
  if (!c)
    throw Failure(exit_usage, fmt::format("{}: expected inverse, xyzw, wxyz, rotvec, matrix, euler-ABC-deg|rad or "
                                          "fixed-ABC-deg|rad (ABC three different axes of x y z), got \"{}\"",
                                          option, text));
  return {RotationFix::Kind::reread, *c};
}

void run(const FixArgs& a) {
  InputCorrection c;
  c.invert_robot = a.invert_robot;
  c.invert_camera = a.invert_camera;
  if (!a.setup.empty()) {
    c.setup = setup_from_string(a.setup);
    if (!c.setup) throw Failure(exit_usage, "--setup: expected eye-in-hand or eye-to-hand, got \"" + a.setup + "\"");
  }
  if (!a.robot_rotation.empty()) c.robot_rotation = rotation_fix(a.robot_rotation, "--robot-rotation");
  if (!a.camera_rotation.empty()) c.camera_rotation = rotation_fix(a.camera_rotation, "--camera-rotation");
  c.robot_length_scale = a.robot_length_scale;
  c.camera_length_scale = a.camera_length_scale;
  c.camera_shift = a.shift_camera;
  if (c.empty())
    throw Failure(exit_usage,
                  "fix: nothing to do: give at least one of --invert-robot, --invert-camera, --setup, "
                  "--robot-rotation, --camera-rotation, --robot-length-scale, --camera-length-scale, --shift-camera");
  const Session s = load_session(a.session_path);
  if (c.setup && *c.setup == s.setup)
    throw Failure(exit_usage, "--setup: " + a.session_path + " is " + std::string(to_string(s.setup)) + " already");
  const ReadConventions read = read_conventions(s);
  const auto same_size = [](const std::optional<RotationFix>& f, const RotationConvention& as_read,
                            const char* option) {
    if (f && f->kind == RotationFix::Kind::reread && f->as.size() != as_read.size())
      throw Failure(exit_usage,
                    fmt::format("{}: {} takes {} numbers, but the poses were read as {} ({} numbers)", option,
                                to_string(f->as), f->as.size(), to_string(as_read), as_read.size()));
  };
  same_size(c.robot_rotation, read.robot, "--robot-rotation");
  same_size(c.camera_rotation, read.camera, "--camera-rotation");
  const Session fixed = apply_correction(s, c);
  write_file_atomic(a.output, to_json(fixed));
  fmt::print(stderr, "hec: wrote {} ({})\n", a.output, fixed.corrections.back().description);
}

}  // namespace

void add_fix_command(CLI::App& app) {
  auto args = std::make_shared<FixArgs>();
  auto* c = app.add_subcommand(
      "fix", "Write a corrected copy of a session: inverted poses, rotation conventions, units, pairing, setup");
  c->add_option("session", args->session_path, "Session file (hec-session JSON)")->required();
  c->add_option("-o,--output", args->output, "Corrected session file to write")->required();
  c->add_flag("--invert-robot", args->invert_robot, "The robot poses given are hand_T_base: invert them");
  c->add_flag("--invert-camera", args->invert_camera, "The camera poses given are target_T_camera: invert them");
  c->add_option("--setup", args->setup, "The session's real setup: eye-in-hand | eye-to-hand")
      ->check(CLI::IsMember({"eye-in-hand", "eye-to-hand"}));
  c->add_option("--robot-rotation", args->robot_rotation,
                "inverse (each rotation transposed, translation kept) | the convention the robot's rotation numbers "
                "were really written in: xyzw, wxyz, rotvec, euler-zyx-deg, fixed-xyz-deg, ...");
  c->add_option("--camera-rotation", args->camera_rotation, "As --robot-rotation, for the camera poses");
  c->add_option("--robot-length-scale", args->robot_length_scale, "Multiply the robot's translations by F")
      ->check(CLI::PositiveNumber);
  c->add_option("--camera-length-scale", args->camera_length_scale,
                "Multiply the camera's translations (and target.square) by F")
      ->check(CLI::PositiveNumber);
  c->add_option("--shift-camera", args->shift_camera,
                "Frame i takes the camera pose (image, corners) of frame i+K in file order")
      ->check(CLI::Range(-1000000, 1000000));
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
