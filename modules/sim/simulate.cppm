// hec.simulate: synthetic calibration sessions with known ground truth.
//
// Two kinds of motion:
// - endoscope: an AESOP-like robot holding an endoscope through a trocar (Schmidt, Vogt &
//   Niemann 2003, section 5): pan/tilt about the fulcrum, roll about the shaft and insertion
//   depth, moved smoothly through random waypoints, so that neighbouring frames have nearly
//   parallel rotation axes (what makes calibration from consecutive frames ill-conditioned);
// - cone: relative motions whose rotation axes lie in a cone of a given half-angle around a
//   fixed axis (half-angle 0 = all axes parallel, the degenerate case of Daniilidis 1999).
// Robot pose spikes (the failure mode the paper's RANSAC removes) can be added at the frames
// where the direction of motion changes most.
//
// Deterministic for a seed on every platform's standard library: all random numbers come from
// raw std::mt19937_64 output through the module's own uniform and normal sampling (the standard
// distributions are implementation-defined and differ between libstdc++ and libc++).
module;
#include <cstdint>
#include <optional>
#include <vector>
export module hec.simulate;

export import hec.observation;
export import hec.stream;

export namespace hec {

/// How the robot moves.
enum class SimulationMode {
  endoscope,  ///< AESOP-like endoscope through a trocar, smooth path through waypoints
  cone,       ///< chained motions with rotation axes in a cone (axis-parallelism demo)
};

/// Everything that defines a simulated session. Lengths in millimetres, angles in degrees.
/// Rotation noise: a rotation by an angle ~ N(0, sigma) about a uniformly random axis;
/// translation noise: N(0, sigma) independently on each axis. Both right-multiplied:
/// measured = true * noise.
struct SimulationOptions {
  SimulationMode mode = SimulationMode::endoscope;
  Setup setup = Setup::eye_in_hand;         ///< cone mode supports both; endoscope is eye-in-hand
  int frames = 100;                         ///< number of frames, at least 2
  std::uint64_t seed = 1;                   ///< same seed and options, same session
  double camera_rotation_noise_deg = 0.03;  ///< std dev of the rotation noise on camera_T_target
  double camera_translation_noise = 0.1;    ///< per-axis std dev of its translation noise
  /// The camera's translation noise along its optical axis, as a multiple of the noise across it
  /// (PnP's depth is the least certain: 3 to 5 is typical). 1: isotropic in the target frame, as
  /// the noise has always been drawn; otherwise drawn in the camera frame.
  double camera_depth_noise_factor = 1;
  double robot_rotation_noise_deg = 0.02;  ///< std dev of the rotation noise on base_T_hand
  double robot_translation_noise = 0.1;    ///< per-axis std dev of its translation noise
  /// Fraction of frames whose robot pose gets a spike, in [0, 1]; the spikes go to the frames
  /// with the largest change of motion direction (waypoints, reversals).
  double spike_fraction = 0.0;
  double spike_rotation_deg = 2.0;  ///< rotation of a spike (about a random axis)
  double spike_translation = 5.0;   ///< length of a spike's translation (random direction)
  /// Cone mode: half-angle of the cone of relative rotation axes, in [0, 90] (0 = parallel).
  double cone_half_angle_deg = 30.0;
  int waypoints = 0;  ///< endoscope: number of path waypoints, 0 = max(4, frames / 8)
  /// Truth X: hand_T_camera (eye-in-hand) or base_T_camera (eye-to-hand); default: a
  /// plausible endoscope with 30-degree optics (eye-in-hand) or a fixed camera ~1 m away.
  std::optional<Pose> hand_T_camera;
  /// The target placed anew: Y (base_T_target, or hand_T_target for eye-to-hand) right-multiplied
  /// by this (a session recorded after the target was moved).
  std::optional<Pose> target_moved;
};

/// X after a re-mount of the camera (the paper's setting: the camera head is mounted anew before
/// every operation): rotated by `rotation_deg` about a random axis and shifted by `translation`
/// in a random direction, both in X's parent frame (as X perturbed by (exp([r]x) R, t + d)); the
/// directions drawn from `seed`.
Pose remounted(const Pose& X, double rotation_deg, double translation, std::uint64_t seed);

/// A simulated session with its ground truth.
struct SimulatedSession {
  std::vector<Observation> frames;  ///< index 0..n-1; base_T_hand noisy (+spikes), camera_T_target noisy
  std::vector<double> times;        ///< seconds, 0.2 s apart
  Setup setup = Setup::eye_in_hand;
  Pose hand_T_camera;                  ///< truth X: hand_T_camera (eye-in-hand) or base_T_camera (eye-to-hand)
  Pose base_T_target;                  ///< truth Y: base_T_target (eye-in-hand) or hand_T_target (eye-to-hand)
  std::vector<int> spike_frames;       ///< indices that got a spike, sorted
  std::vector<Pose> true_base_T_hand;  ///< noise-free robot poses (for the hardware simulator)
  /// Cone mode: the unit cone axis, in the hand frame for eye-in-hand (axes of
  /// inverse(base_T_hand_k) * base_T_hand_k+1), in the base frame for eye-to-hand (axes of
  /// base_T_hand_k+1 * inverse(base_T_hand_k)). Zero in endoscope mode.
  Vector3<double> cone_axis = Vector3<double>::Zero();

  /// The true unknown X (hand_T_camera or base_T_camera).
  const Pose& truth_X() const { return hand_T_camera; }
  /// The true by-product Y (base_T_target or hand_T_target).
  const Pose& truth_Y() const { return base_T_target; }
};

/// Simulates a session. Preconditions (hec::ensure): frames >= 2, noise and spike magnitudes
/// >= 0, spike_fraction in [0, 1], cone_half_angle_deg in [0, 90], waypoints 0 or in
/// [2, frames], endoscope mode only eye-in-hand, hand_T_camera (if given) with a unit quaternion.
SimulatedSession simulate(const SimulationOptions& options);

/// Worlds for the next-pose guidance: a setup with known truth and a poor start session whose
/// camera rotation axes all lie in a narrow cone (the case the guidance must repair).
enum class GuidanceScenarioKind {
  free_robot,  ///< eye-in-hand camera on an arm, looking down at a board; free 6-DOF motion
  trocar,      ///< the endoscope of the endoscope mode, every pose through the trocar point
};

struct GuidanceScenario {
  GuidanceScenarioKind kind = GuidanceScenarioKind::free_robot;
  Setup setup = Setup::eye_in_hand;
  Pose hand_T_camera;                                      ///< truth X
  Pose base_T_target;                                      ///< truth Y
  std::optional<Vector3<double>> fulcrum;                  ///< trocar point (base frame), trocar scenario only
  Vector3<double> target_point = Vector3<double>::Zero();  ///< board centre, target frame
  std::vector<Pose> start;                                 ///< true base_T_hand of the poor start session
  std::uint64_t seed = 1;
  double camera_rotation_noise_deg = 0.03, camera_translation_noise = 0.1;  ///< as SimulationOptions
  double robot_rotation_noise_deg = 0.02, robot_translation_noise = 0.1;
};

/// A scenario: `start_frames` poses that turn the camera about axes within `cone_half_angle_deg`
/// of one direction (free robot: pivoting about the board centre; trocar: tilting the
/// endoscope in one plane about the trocar point), lengths in mm. Preconditions: start_frames in
/// [3, 1000], cone_half_angle_deg in [0, 45].
GuidanceScenario guidance_scenario(GuidanceScenarioKind kind, std::uint64_t seed, int start_frames = 6,
                                   double cone_half_angle_deg = 3);

/// The frame recorded at a true hand pose: camera_T_target from the truth with camera noise,
/// base_T_hand with robot noise (as simulate() draws them), the noise drawn from (seed, index).
Observation observe(const GuidanceScenario& scenario, const Pose& true_base_T_hand, int index);

/// The shaft of a trocar scenario, a line fixed in the hand: a point of it and its unit direction
/// (hand frame). Precondition: a trocar scenario.
struct HandLine {
  Vector3<double> point = Vector3<double>::Zero(), direction = Vector3<double>::UnitZ();
};
HandLine true_shaft(const GuidanceScenario& scenario);

/// How far the shaft passes from the true trocar point at a true hand pose.
double trocar_offset(const GuidanceScenario& scenario, const Pose& true_base_T_hand);

/// How the camera sees the target point at a true hand pose: its distance, its angle off the
/// optical axis and the board's tilt to the line of sight (radians).
struct TargetView {
  double distance = 0, off_axis = 0, tilt = 0;
};
TargetView true_view(const GuidanceScenario& scenario, const Pose& true_base_T_hand);

/// A random pivot about the TRUE trocar point from the true hand pose `from`, the strongest
/// control for guidance at a trocar: 10-40 degrees about a random axis, the insertion changed by
/// up to 5 mm, the target point in view within the viewing distances, off-axis and tilt angles of
/// the start poses widened by the margins (as next-pose widens them). Draw `draw` of the seed's.
Pose random_trocar_pivot(const GuidanceScenario& scenario, const Pose& from, std::uint64_t draw,
                         double distance_margin = 0.15, double angle_margin_deg = 5);

/// A continuous recording: the endoscope of the endoscope mode moving smoothly through random
/// waypoints (at rest at each), the robot reporting its pose at `robot_rate`, the camera taking
/// images at `camera_rate` stamped by a clock that is `time_offset` behind the robot's: the
/// image stamped t shows the hand at robot time t + time_offset. Noise as in SimulationOptions,
/// drawn per robot sample and per image; spikes on a fraction of the robot samples. Lengths in
/// mm, times in seconds.
struct StreamSimulationOptions {
  std::uint64_t seed = 1;
  double duration = 30;        ///< seconds of robot stream
  double robot_rate = 100;     ///< Hz
  double camera_rate = 25;     ///< Hz
  double time_offset = 0;      ///< seconds
  double segment_seconds = 3;  ///< time between two waypoints of the path
  double camera_rotation_noise_deg = 0.03, camera_translation_noise = 0.1;
  double robot_rotation_noise_deg = 0.02, robot_translation_noise = 0.1;
  double spike_fraction = 0;  ///< of the robot samples, in [0, 1]
  double spike_rotation_deg = 2.0, spike_translation = 5.0;
  bool still = false;  ///< the robot does not move (for the refusal of still streams)
};

struct SimulatedStream {
  std::vector<StreamSample> robot_stream;  ///< noisy (+spikes), robot clock
  std::vector<TimedFrame> frames;          ///< noisy camera_T_target, camera clock
  Pose hand_T_camera, base_T_target;       ///< truth
  double time_offset = 0;                  ///< truth
  std::vector<int> spike_samples;          ///< indices into robot_stream, sorted
  /// The true hand pose at robot time t (within [0, duration]).
  std::vector<Pose> truth_path;  ///< at 1 kHz
  Pose true_base_T_hand(double t) const;
};

/// Simulates a continuous recording. Preconditions (hec::ensure): duration, rates and
/// segment_seconds positive and finite, at most 10^6 robot samples, the offset finite and
/// shorter than the duration, noise and spike magnitudes >= 0, spike_fraction in [0, 1].
SimulatedStream simulate_stream(const StreamSimulationOptions& options);

/// Presets like the paper's sequences: ALF1-like (55 frames) and ALF2-like (100 frames).
SimulationOptions alf_like_options(int frames, std::uint64_t seed);

}  // namespace hec
