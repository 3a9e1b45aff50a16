// `hec simulate -o SESSION`: a simulated session (endoscope or cone mode) with ground truth.
#include <nlohmann/json.hpp>
#include <fmt/core.h>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "commands.hpp"
#include "../support.hpp"

import hec.simulate;

namespace hec::cli {
namespace {

struct SimulateArgs {
  std::string output;
  std::string mode = "endoscope";
  std::string setup = "eye-in-hand";
  std::string preset, scenario;
  SimulationOptions o;
  bool frames_given = false;
  std::string remount;  ///< ROT_DEG,LENGTH: the default camera moved by a re-mount of that size
  bool stream = false;
  StreamSimulationOptions so;
};

/// `--stream`: a continuous recording, robot stream and camera frames on their own clocks.
void write_stream(const SimulateArgs& a) {
  StreamSimulationOptions o = a.so;
  o.seed = a.o.seed;
  o.camera_rotation_noise_deg = a.o.camera_rotation_noise_deg;
  o.camera_translation_noise = a.o.camera_translation_noise;
  o.robot_rotation_noise_deg = a.o.robot_rotation_noise_deg;
  o.robot_translation_noise = a.o.robot_translation_noise;
  o.spike_fraction = a.o.spike_fraction;
  o.spike_rotation_deg = a.o.spike_rotation_deg;
  o.spike_translation = a.o.spike_translation;
  if (!(std::abs(o.time_offset) < 0.5 * o.duration))
    throw Failure(exit_usage, "--time-offset must be shorter than half the --duration");
  if (o.duration * o.robot_rate > 1e6 || o.duration * o.camera_rate > 1e6 || o.duration > 1e4)
    throw Failure(exit_usage, "--duration x rate: at most 10^6 robot poses and images, 10^4 s");
  const SimulatedStream sim = simulate_stream(o);
  Session s;
  s.length_unit = "mm";
  s.setup = Setup::eye_in_hand;
  s.robot_model = "simulated endoscope robot";
  for (const TimedFrame& f : sim.frames) {
    SessionFrame sf;
    sf.index = f.index;
    sf.time = f.time;
    sf.camera_T_target = f.camera_T_target;
    s.frames.push_back(std::move(sf));
  }
  s.robot_stream = sim.robot_stream;
  s.ground_truth = GroundTruth{sim.hand_T_camera, sim.base_T_target, sim.time_offset};
  nlohmann::ordered_json info = {{"mode", "stream"},
                                 {"seed", o.seed},
                                 {"duration", o.duration},
                                 {"robot_rate", o.robot_rate},
                                 {"camera_rate", o.camera_rate},
                                 {"time_offset", o.time_offset},
                                 {"spike_samples", sim.spike_samples}};
  s.extra = nlohmann::ordered_json{{"simulation", info}}.dump();
  write_file_atomic(a.output, to_json(s));
  fmt::print(stderr,
             "hec: wrote {} ({} images at {:g} Hz, {} robot poses at {:g} Hz, time offset {:g} s, {} spiked poses)\n",
             a.output, s.frames.size(), o.camera_rate, s.robot_stream.size(), o.robot_rate, o.time_offset,
             sim.spike_samples.size());
}

/// The camera X moved as --remount ROT_DEG,LENGTH says (random directions from the seed).
Pose remounted_by(const std::string& remount, const Pose& X, std::uint64_t seed) {
  const RotationLength r = parse_rotation_length(remount, "--remount", "mm");
  return remounted(X, r.rotation_deg, r.length, seed);
}

/// `--scenario`: the poor start session of a guidance scenario (hec.simulate), with its truth.
void write_scenario(const SimulateArgs& a) {
  const bool trocar = a.scenario == "trocar";
  const int frames = a.frames_given ? a.o.frames : 6;
  if (frames < 3 || frames > 1000) throw Failure(exit_usage, "--frames must be 3 to 1000 with --scenario");
  GuidanceScenario g =
      guidance_scenario(trocar ? GuidanceScenarioKind::trocar : GuidanceScenarioKind::free_robot, a.o.seed, frames);
  if (!a.remount.empty()) g.hand_T_camera = remounted_by(a.remount, g.hand_T_camera, a.o.seed);
  Session s;
  s.length_unit = "mm";
  s.setup = g.setup;
  s.robot_model = trocar ? "simulated endoscope robot" : "simulated robot arm";
  // The free robot looks at a 9 x 6 board of 25 mm squares (next-pose keeps its centre in view).
  if (!trocar) s.target = chessboard_target(9, 6, 25.0);
  for (std::size_t i = 0; i < g.start.size(); ++i) {
    const Observation o = observe(g, g.start[i], static_cast<int>(i));
    SessionFrame f;
    f.index = o.index;
    f.base_T_hand = o.base_T_hand;
    f.camera_T_target = o.camera_T_target;
    s.frames.push_back(f);
  }
  s.ground_truth = GroundTruth{g.hand_T_camera, g.base_T_target, std::nullopt};
  nlohmann::ordered_json info = {{"scenario", a.scenario}, {"seed", a.o.seed}};
  if (g.fulcrum) info["trocar_point"] = {g.fulcrum->x(), g.fulcrum->y(), g.fulcrum->z()};
  s.extra = nlohmann::ordered_json{{"simulation", info}}.dump();
  write_file_atomic(a.output, to_json(s));
  fmt::print(stderr,
             "hec: wrote {} ({} frames of the {} scenario: camera rotation axes in a narrow cone, lengths in mm)\n",
             a.output, s.frames.size(), a.scenario);
}

void run(SimulateArgs a) {
  if (!a.scenario.empty()) {
    write_scenario(a);
    return;
  }
  if (!a.preset.empty()) {
    // Keep explicitly given flags; the preset fills in the rest.
    const int frames = a.preset == "alf1" ? 55 : 100;
    const SimulationOptions p = alf_like_options(frames, a.o.seed);
    a.o = p;
  }
  a.o.mode = a.mode == "cone" ? SimulationMode::cone : SimulationMode::endoscope;
  a.o.setup = a.setup == "eye-to-hand" ? Setup::eye_to_hand : Setup::eye_in_hand;
  if (a.o.mode == SimulationMode::endoscope && a.o.setup == Setup::eye_to_hand)
    throw Failure(exit_usage, "--setup eye-to-hand needs --mode cone (the endoscope carries its camera)");
  if (a.o.frames < 2) throw Failure(exit_usage, "--frames must be at least 2");
  ProgressPrinter progress;
  progress("simulate", 0.0);
  if (!a.remount.empty()) {
    // The default camera of the mode, then moved as a re-mount moves it.
    SimulationOptions first = a.o;
    first.frames = 2;
    a.o.hand_T_camera = remounted_by(a.remount, a.o.hand_T_camera.value_or(simulate(first).hand_T_camera), a.o.seed);
  }
  const SimulatedSession sim = simulate(a.o);
  Session s;
  s.length_unit = "mm";
  s.setup = sim.setup;
  s.robot_model = a.o.mode == SimulationMode::endoscope ? "simulated endoscope robot" : "simulated robot (cone mode)";
  s.frames = frames_from_observations(sim.frames);
  for (std::size_t i = 0; i < s.frames.size() && i < sim.times.size(); ++i) s.frames[i].time = sim.times[i];
  s.ground_truth = GroundTruth{sim.hand_T_camera, sim.base_T_target, std::nullopt};
  nlohmann::ordered_json info = nlohmann::ordered_json::object();
  info["mode"] = a.mode;
  info["seed"] = a.o.seed;
  info["camera_rotation_noise_deg"] = a.o.camera_rotation_noise_deg;
  info["camera_translation_noise"] = a.o.camera_translation_noise;
  if (a.o.camera_depth_noise_factor != 1) info["camera_depth_noise_factor"] = a.o.camera_depth_noise_factor;
  info["robot_rotation_noise_deg"] = a.o.robot_rotation_noise_deg;
  info["robot_translation_noise"] = a.o.robot_translation_noise;
  info["spike_fraction"] = a.o.spike_fraction;
  info["spike_rotation_deg"] = a.o.spike_rotation_deg;
  info["spike_translation"] = a.o.spike_translation;
  if (a.o.mode == SimulationMode::cone) info["cone_half_angle_deg"] = a.o.cone_half_angle_deg;
  info["spike_frames"] = sim.spike_frames;
  s.extra = nlohmann::ordered_json{{"simulation", info}}.dump();
  write_file_atomic(a.output, to_json(s));
  fmt::print(stderr, "hec: wrote {} ({} frames, {} with robot pose spikes, {}, lengths in mm)\n", a.output,
             s.frames.size(), sim.spike_frames.size(), to_string(s.setup));
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  SimulationOptions& o = args->o;
  auto* c = app.add_subcommand("simulate", "Write a simulated session with ground truth (lengths in mm)");
  c->add_option("-o,--output", args->output, "Session file to write")->required();
  c->add_option("--mode", args->mode, "endoscope | cone")
      ->check(CLI::IsMember({"endoscope", "cone"}))
      ->capture_default_str();
  c->add_option("--setup", args->setup, "eye-in-hand | eye-to-hand (cone mode only)")
      ->check(CLI::IsMember({"eye-in-hand", "eye-to-hand"}))
      ->capture_default_str();
  c->add_option("--preset", args->preset,
                "alf1 (55 frames) | alf2 (100 frames): the paper's sequences; other flags are ignored")
      ->check(CLI::IsMember({"alf1", "alf2"}));
  c->add_option("--scenario", args->scenario,
                "free-robot | trocar: the poor start session of a guidance scenario (axes in a narrow cone; 6 frames "
                "unless --frames), to try hec next-pose on")
      ->check(CLI::IsMember({"free-robot", "trocar"}));
  c->add_option("--frames", o.frames, "Number of frames")->check(CLI::Range(2, 100000))->capture_default_str();
  c->add_option("--seed", o.seed, "Random seed")->capture_default_str();
  c->add_option("--camera-rotation-noise", o.camera_rotation_noise_deg, "Camera rotation noise std dev [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--camera-translation-noise", o.camera_translation_noise, "Camera translation noise std dev [mm]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--camera-depth-noise-factor", o.camera_depth_noise_factor,
                "Camera translation noise along the optical axis, as a multiple of the noise across it (1: "
                "isotropic)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--robot-rotation-noise", o.robot_rotation_noise_deg, "Robot rotation noise std dev [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--robot-translation-noise", o.robot_translation_noise, "Robot translation noise std dev [mm]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--spike-fraction", o.spike_fraction, "Fraction of frames with a robot pose spike")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--spike-rotation", o.spike_rotation_deg, "Rotation of a spike [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--spike-translation", o.spike_translation, "Translation of a spike [mm]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--remount", args->remount,
                "The camera re-mounted: the mode's (or scenario's) hand_T_camera turned by ROT_DEG about a random axis "
                "and moved by "
                "LENGTH (mm) in a random direction (from --seed)")
      ->type_name("ROT_DEG,LENGTH");
  c->add_option("--cone-half-angle", o.cone_half_angle_deg, "Cone mode: half-angle of the rotation axes' cone [deg]")
      ->check(CLI::Range(0.0, 90.0))
      ->capture_default_str();
  c->add_option("--waypoints", o.waypoints, "Endoscope mode: path waypoints (0 = frames/8, at least 4)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_flag("--stream", args->stream,
              "A continuous recording: robot stream and camera images with their own rates and clocks");
  c->add_option("--duration", args->so.duration, "--stream: seconds recorded")
      ->check(CLI::Range(1.0, 1e4))
      ->capture_default_str();
  c->add_option("--robot-rate", args->so.robot_rate, "--stream: robot poses per second")
      ->check(CLI::Range(1.0, 1e5))
      ->capture_default_str();
  c->add_option("--camera-rate", args->so.camera_rate, "--stream: images per second")
      ->check(CLI::Range(0.1, 1e4))
      ->capture_default_str();
  c->add_option("--time-offset", args->so.time_offset,
                "--stream: seconds the camera clock is behind (the image stamped t shows the robot at t + offset)")
      ->capture_default_str();
  c->callback([args, c] {
    args->frames_given = c->count("--frames") > 0;
    if (args->stream) {
      if (!args->scenario.empty() || !args->preset.empty() || args->mode != "endoscope")
        throw Failure(exit_usage, "--stream is an endoscope recording: without --scenario, --preset or --mode cone");
      write_stream(*args);
      return;
    }
    run(*args);
  });
}

}  // namespace hec::cli
