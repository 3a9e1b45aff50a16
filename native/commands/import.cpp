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
  std::string unit = "m";
  std::string session_unit;
  std::string camera_poses = "target_T_camera";
  std::string robot_model;
  double max_dt = 0.01;
  std::string pairing = "stream";
};

void run(const ImportArgs& a) {
  ImportOptions o;
  if (!a.setup.empty()) {
    o.setup = setup_from_string(a.setup);
    if (!o.setup) throw Failure(exit_usage, "--setup: expected eye-in-hand or eye-to-hand, got \"" + a.setup + "\"");
  }
  o.input_unit = a.unit;
  if (!a.session_unit.empty()) o.session_unit = a.session_unit;
  o.max_time_difference = a.max_dt;
  o.nearest_pairs = a.pairing == "nearest";
  o.camera_files_hold_target_T_camera = a.camera_poses == "target_T_camera";
  o.output_path = a.output;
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
  c->add_option("--unit", args->unit, "csv, tum: length unit of the input files")
      ->check(CLI::IsMember({"m", "mm"}))
      ->capture_default_str();
  c->add_option("--session-unit", args->session_unit, "Length unit written to the session (default: the input's)")
      ->check(CLI::IsMember({"m", "mm"}));
  c->add_option("--camera-poses", args->camera_poses,
                "csv, tum: the second file holds target_T_camera (camera pose in the target frame) or camera_T_target")
      ->check(CLI::IsMember({"target_T_camera", "camera_T_target"}))
      ->capture_default_str();
  auto* pairing =
      c->add_option("--pairing", args->pairing,
                    "csv, tum: stream (the hand file as a robot stream, hec calibrate finds the time offset) "
                    "| nearest (pairs by nearest time stamp within --max-dt)")
          ->check(CLI::IsMember({"stream", "nearest"}))
          ->capture_default_str();
  c->add_option("--max-dt", args->max_dt, "csv, tum with --pairing nearest: largest time difference of a pair [s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  (void)pairing;
  c->add_option("--robot-model", args->robot_model, "Robot model written to the session");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
