// Implementation of hec.simulate.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <random>
#include <vector>
module hec.simulate;

import hec.check;
import hec.random;
import hec.dualquat;

namespace hec {
namespace {

constexpr double frame_period = 0.2;  // seconds between frames
// Lever arm (mm per radian) that makes rotation and translation comparable when the direction of
// motion is measured: about the length of the endoscope shaft.
constexpr double motion_lever = 300.0;

Quat rot_x(double a) { return Quat::from_axis_angle(Vector3<double>::UnitX(), a); }
Quat rot_y(double a) { return Quat::from_axis_angle(Vector3<double>::UnitY(), a); }
Quat rot_z(double a) { return Quat::from_axis_angle(Vector3<double>::UnitZ(), a); }
Quat rpy_deg(double roll, double pitch, double yaw) { return Quat::from_euler_rpy(roll * deg, pitch * deg, yaw * deg); }

/// Measurement noise: rotation by an angle ~ N(0, rotation_sigma) (radians) about a uniformly
/// random axis, translation ~ N(0, translation_sigma) per axis. Always draws the same count of
/// numbers, so the streams do not depend on the noise levels.
Pose noise_pose(Random& rng, double rotation_sigma, double translation_sigma) {
  const Vector3<double> axis = rng.unit_vector();
  const double angle = rng.normal() * rotation_sigma;
  const double tx = rng.normal(), ty = rng.normal(), tz = rng.normal();
  return {Quat::from_axis_angle(axis, angle), Vector3<double>(tx, ty, tz) * translation_sigma};
}

// ---------------------------------------------------------------------------------------------
// Endoscope geometry (Schmidt et al. 2003: AESOP 3000 holding an endoscope through a trocar).
// The shaft passes through the fixed fulcrum; the shaft frame has its z axis along the shaft,
// pointing into the body, and its origin at the plug (hand frame origin), outside the body.

const Vector3<double> fulcrum(600.0, 0.0, 300.0);                           // trocar point in the base frame
const Quat base_R_nominal_shaft = rot_z(165.0 * deg) * rot_y(155.0 * deg);  // shaft down, inclined
const Quat shaft_R_hand = rpy_deg(5.0, -8.0, 40.0);                         // flange frame vs. shaft frame
constexpr double nominal_tip_depth = 100.0;                                 // tip below the fulcrum, mm
constexpr double shaft_length = 300.0;                                      // plug to tip, mm

/// The four degrees of freedom of the endoscope.
struct EndoscopeParams {
  double pan = 0, tilt = 0, roll = 0;  // radians
  double depth = 0;                    // insertion beyond the nominal depth, mm
};

Pose endoscope_base_T_hand(const EndoscopeParams& p) {
  const Quat base_R_shaft = base_R_nominal_shaft * rot_x(p.tilt) * rot_y(p.pan) * rot_z(p.roll);
  const Vector3<double> shaft_axis = base_R_shaft.rotate(Vector3<double>::UnitZ());
  const Vector3<double> plug = fulcrum + shaft_axis * (nominal_tip_depth + p.depth - shaft_length);
  return {(base_R_shaft * shaft_R_hand).normalized(), plug};
}

/// A plausible endoscope camera: at the tip, 300 mm along the shaft plus a small lateral offset,
/// viewing direction tilted 30 degrees from the shaft (30-degree optics), rolled.
Pose default_endoscope_hand_T_camera() {
  const Pose hand_T_shaft{shaft_R_hand.conjugate(), Vector3<double>::Zero()};
  const Pose shaft_T_camera{rot_z(15.0 * deg) * rot_x(30.0 * deg) * rot_z(-70.0 * deg),
                            Vector3<double>(2.5, -1.5, shaft_length)};
  return hand_T_shaft * shaft_T_camera;
}

/// Smooth path through random waypoints: frames at the waypoints, smoothstep easing between them
/// (zero velocity at each waypoint, straight in the 4 parameters within a segment).
std::vector<Pose> endoscope_path(int frames, int waypoints, Random& rng) {
  std::vector<EndoscopeParams> w(static_cast<std::size_t>(waypoints));
  for (auto& p : w) {
    p.pan = rng.uniform(-25.0, 25.0) * deg;
    p.tilt = rng.uniform(-25.0, 25.0) * deg;
    p.roll = rng.uniform(-50.0, 50.0) * deg;
    p.depth = rng.uniform(-40.0, 40.0);
  }
  const int segments = waypoints - 1;
  std::vector<int> at(static_cast<std::size_t>(waypoints));  // frame index of each waypoint
  for (int j = 0; j < waypoints; ++j) at[static_cast<std::size_t>(j)] = (j * (frames - 1) + segments / 2) / segments;

  std::vector<Pose> path;
  path.reserve(static_cast<std::size_t>(frames));
  int j = 0;
  for (int i = 0; i < frames; ++i) {
    while (j + 1 < segments && i >= at[static_cast<std::size_t>(j + 1)]) ++j;
    const auto& a = w[static_cast<std::size_t>(j)];
    const auto& b = w[static_cast<std::size_t>(j + 1)];
    const int k0 = at[static_cast<std::size_t>(j)], k1 = at[static_cast<std::size_t>(j + 1)];
    const double s = static_cast<double>(i - k0) / static_cast<double>(k1 - k0);
    const double e = s * s * (3.0 - 2.0 * s);  // smoothstep
    path.push_back(endoscope_base_T_hand({a.pan + (b.pan - a.pan) * e, a.tilt + (b.tilt - a.tilt) * e,
                                          a.roll + (b.roll - a.roll) * e, a.depth + (b.depth - a.depth) * e}));
  }
  return path;
}

// ---------------------------------------------------------------------------------------------
// Cone mode.

const Pose cone_start_base_T_hand{rpy_deg(160.0, 10.0, -30.0), Vector3<double>(500.0, 100.0, 450.0)};
constexpr double cone_workspace_radius = 200.0;  // hand positions stay in this ball around the start

/// A unit vector in the cone of half-angle h around the unit vector c, uniform on the spherical cap.
Vector3<double> in_cone(const Vector3<double>& c, double h, Random& rng) {
  const Vector3<double> helper = std::abs(c.x()) < 0.9 ? Vector3<double>::UnitX() : Vector3<double>::UnitY();
  const Vector3<double> u = c.cross(helper).normalized();
  const Vector3<double> v = c.cross(u);
  const double cos_theta = 1.0 - rng.uniform() * (1.0 - std::cos(h));
  const double sin_theta = std::sqrt(std::max(0.0, 1.0 - cos_theta * cos_theta));
  const double phi = 2.0 * std::numbers::pi * rng.uniform();
  if (h == 0.0) return c;  // exactly parallel (the draws above keep the stream independent of h)
  return (c * cos_theta + (u * std::cos(phi) + v * std::sin(phi)) * sin_theta).normalized();
}

/// Chains motions with rotation angles in [20, 90] degrees about axes in the cone and hand
/// positions spread over a ball of 200 mm radius (relative translations of a few hundred mm).
/// Eye-in-hand: base_T_hand_k+1 = base_T_hand_k * M_k (axis in the hand frame);
/// eye-to-hand: base_T_hand_k+1 = M_k * base_T_hand_k (axis in the base frame).
std::vector<Pose> cone_path(int frames, Setup setup, const Vector3<double>& axis, double half_angle, Random& rng) {
  std::vector<Pose> path{cone_start_base_T_hand};
  const Vector3<double>& start = cone_start_base_T_hand.t;
  for (int i = 1; i < frames; ++i) {
    const Pose& prev = path.back();
    const Quat q = Quat::from_axis_angle(in_cone(axis, half_angle, rng), rng.uniform(20.0, 90.0) * deg);
    const Vector3<double> next_position = start + rng.in_ball(cone_workspace_radius);
    if (setup == Setup::eye_in_hand) {
      path.push_back(prev * Pose{q, prev.q.conjugate().rotate(next_position - prev.t)});
    } else {
      path.push_back(Pose{q, next_position - q.rotate(prev.t)} * prev);
    }
  }
  return path;
}

/// A fixed camera ~1 m from the cone workspace, looking at its centre (generic orientation).
Pose default_base_T_camera() {
  const Vector3<double> centre = cone_start_base_T_hand.t;
  const Vector3<double> position = centre + Vector3<double>(900.0, 350.0, 450.0);
  const Vector3<double> z = (centre - position).normalized();
  const Vector3<double> x = z.cross(Vector3<double>::UnitZ()).normalized();
  const Vector3<double> y = z.cross(x);
  Matrix3<double> base_R_look;
  base_R_look.col(0) = x;
  base_R_look.col(1) = y;
  base_R_look.col(2) = z;
  return {(Quat::from_matrix(base_R_look) * rot_z(20.0 * deg)).normalized(), position};
}

// ---------------------------------------------------------------------------------------------

/// Angle between the motions into and out of frame i, each as the 6-vector
/// (translation, rotation vector * motion_lever) in the base frame.
double direction_change(const std::vector<Pose>& path, std::size_t i) {
  auto motion = [&](std::size_t a, std::size_t b) {
    Eigen::Matrix<double, 6, 1> m;
    m.head<3>() = path[b].t - path[a].t;
    m.tail<3>() = (path[b].q * path[a].q.conjugate()).to_rotation_vector() * motion_lever;
    return m;
  };
  const auto in = motion(i - 1, i), out = motion(i, i + 1);
  const double n = in.norm() * out.norm();
  if (n == 0.0) return 0.0;  // standing still: no direction
  return std::acos(std::clamp(in.dot(out) / n, -1.0, 1.0));
}

/// The `count` frames with the largest change of motion direction (end frames last), sorted.
std::vector<int> choose_spike_frames(const std::vector<Pose>& path, int count) {
  const std::size_t n = path.size();
  std::vector<double> score(n, -1.0);  // end frames have no direction change
  for (std::size_t i = 1; i + 1 < n; ++i) score[i] = direction_change(path, i);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return score[static_cast<std::size_t>(a)] > score[static_cast<std::size_t>(b)];
  });
  order.resize(static_cast<std::size_t>(count));
  std::sort(order.begin(), order.end());
  return order;
}

bool non_negative(double x) { return std::isfinite(x) && x >= 0.0; }

void check_options(const SimulationOptions& o) {
  ensure(o.frames >= 2, "simulation needs at least 2 frames");
  ensure(std::isfinite(o.camera_depth_noise_factor) && o.camera_depth_noise_factor > 0,
         "camera_depth_noise_factor must be positive");
  ensure(non_negative(o.camera_rotation_noise_deg) && non_negative(o.camera_translation_noise) &&
             non_negative(o.robot_rotation_noise_deg) && non_negative(o.robot_translation_noise),
         "noise standard deviations must be finite and >= 0");
  ensure(std::isfinite(o.spike_fraction) && o.spike_fraction >= 0.0 && o.spike_fraction <= 1.0,
         "spike_fraction must be in [0, 1]");
  ensure(non_negative(o.spike_rotation_deg) && non_negative(o.spike_translation),
         "spike magnitudes must be finite and >= 0");
  ensure(std::isfinite(o.cone_half_angle_deg) && o.cone_half_angle_deg >= 0.0 && o.cone_half_angle_deg <= 90.0,
         "cone_half_angle_deg must be in [0, 90]");
  ensure(o.waypoints == 0 || (o.waypoints >= 2 && o.waypoints <= o.frames),
         "waypoints must be 0 (automatic) or in [2, frames]");
  ensure(o.mode == SimulationMode::cone || o.setup == Setup::eye_in_hand, "endoscope simulation is eye-in-hand only");
  if (o.hand_T_camera) {
    ensure(o.hand_T_camera->q.is_unit(1e-6) && o.hand_T_camera->t.allFinite(),
           "hand_T_camera must have a unit quaternion and a finite translation");
  }
}

}  // namespace

SimulatedSession simulate(const SimulationOptions& options) {
  check_options(options);
  const int n = options.frames;
  Random path_rng(stream_seed(options.seed, 1));
  Random robot_noise_rng(stream_seed(options.seed, 2));
  Random camera_noise_rng(stream_seed(options.seed, 3));
  Random spike_rng(stream_seed(options.seed, 4));

  SimulatedSession s;
  s.setup = options.setup;
  if (options.mode == SimulationMode::endoscope) {
    const int w = options.waypoints > 0 ? options.waypoints : std::max(4, n / 8);
    s.hand_T_camera = options.hand_T_camera.value_or(default_endoscope_hand_T_camera());
    // The chessboard lies inside the body, 130 mm in front of the camera at the nominal
    // configuration, roughly facing it.
    const Pose camera_T_target_nominal{rpy_deg(8.0, -12.0, 25.0), Vector3<double>(-6.0, 4.0, 130.0)};
    s.base_T_target = endoscope_base_T_hand({}) * s.hand_T_camera * camera_T_target_nominal;
    s.true_base_T_hand = endoscope_path(n, std::min(w, n), path_rng);
  } else if (options.setup == Setup::eye_in_hand) {
    s.cone_axis = Vector3<double>(0.27, -0.45, 0.85).normalized();
    s.hand_T_camera = options.hand_T_camera.value_or(default_endoscope_hand_T_camera());
    const Pose camera_T_target_start{rpy_deg(5.0, -5.0, 10.0), Vector3<double>(10.0, -20.0, 500.0)};
    s.base_T_target = cone_start_base_T_hand * s.hand_T_camera * camera_T_target_start;
    s.true_base_T_hand = cone_path(n, s.setup, s.cone_axis, options.cone_half_angle_deg * deg, path_rng);
  } else {
    s.cone_axis = Vector3<double>(-0.3, 0.5, 0.81).normalized();
    s.hand_T_camera = options.hand_T_camera.value_or(default_base_T_camera());              // base_T_camera
    s.base_T_target = Pose{rpy_deg(70.0, 68.0, 71.0), Vector3<double>(22.0, -5.0, -56.0)};  // hand_T_target
    s.true_base_T_hand = cone_path(n, s.setup, s.cone_axis, options.cone_half_angle_deg * deg, path_rng);
  }

  if (options.target_moved) s.base_T_target = s.base_T_target * *options.target_moved;

  const int spike_count = static_cast<int>(std::lround(options.spike_fraction * n));
  s.spike_frames = choose_spike_frames(s.true_base_T_hand, spike_count);
  std::vector<std::optional<Pose>> spike(static_cast<std::size_t>(n));
  for (int i : s.spike_frames) {
    const Vector3<double> axis = spike_rng.unit_vector();
    const Vector3<double> direction = spike_rng.unit_vector();
    spike[static_cast<std::size_t>(i)] =
        Pose{Quat::from_axis_angle(axis, options.spike_rotation_deg * deg), direction * options.spike_translation};
  }

  const Pose X_inverse = s.hand_T_camera.inverse();
  s.frames.reserve(static_cast<std::size_t>(n));
  s.times.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const Pose& base_T_hand = s.true_base_T_hand[u];
    // Eye-in-hand: camera_T_target = inverse(hand_T_camera) * inverse(base_T_hand) * base_T_target;
    // eye-to-hand: camera_T_target = inverse(base_T_camera) * base_T_hand * hand_T_target.
    const Pose camera_T_target = s.setup == Setup::eye_in_hand ? X_inverse * base_T_hand.inverse() * s.base_T_target
                                                               : X_inverse * base_T_hand * s.base_T_target;
    Pose measured_base_T_hand = base_T_hand;
    if (spike[u]) measured_base_T_hand = measured_base_T_hand * *spike[u];
    measured_base_T_hand = measured_base_T_hand * noise_pose(robot_noise_rng, options.robot_rotation_noise_deg * deg,
                                                             options.robot_translation_noise);
    Pose measured_camera_T_target =
        camera_T_target *
        noise_pose(camera_noise_rng, options.camera_rotation_noise_deg * deg, options.camera_translation_noise);
    if (options.camera_depth_noise_factor != 1) {
      // The translation noise in the camera frame instead, larger along the optical axis.
      const double tx = camera_noise_rng.normal(), ty = camera_noise_rng.normal(), tz = camera_noise_rng.normal();
      measured_camera_T_target.t = camera_T_target.t + Vector3<double>(tx, ty, tz * options.camera_depth_noise_factor) *
                                                           options.camera_translation_noise;
    }
    s.frames.push_back({i, measured_base_T_hand, measured_camera_T_target});
    s.times.push_back(frame_period * static_cast<double>(i));
  }
  return s;
}

GuidanceScenario guidance_scenario(GuidanceScenarioKind kind, std::uint64_t seed, int start_frames,
                                   double cone_half_angle_deg) {
  ensure(start_frames >= 3 && start_frames <= 1000, "start_frames must be in [3, 1000]");
  ensure(std::isfinite(cone_half_angle_deg) && cone_half_angle_deg >= 0 && cone_half_angle_deg <= 45,
         "cone_half_angle_deg must be in [0, 45]");
  Random rng(stream_seed(seed, 11));
  GuidanceScenario g;
  g.kind = kind;
  g.seed = seed;
  const double h = cone_half_angle_deg * deg;
  if (kind == GuidanceScenarioKind::trocar) {
    // The endoscope of the endoscope mode; the start session pans it in one plane (pan about the
    // shaft frame's y axis) with small wobbles of tilt and roll, at slightly varying depth.
    g.hand_T_camera = default_endoscope_hand_T_camera();
    const Pose camera_T_target_nominal{rpy_deg(8.0, -12.0, 25.0), Vector3<double>(-6.0, 4.0, 130.0)};
    g.base_T_target = endoscope_base_T_hand({}) * g.hand_T_camera * camera_T_target_nominal;
    g.fulcrum = fulcrum;
    for (int i = 0; i < start_frames; ++i) {
      const double s = start_frames > 1 ? double(i) / (start_frames - 1) : 0.0;
      EndoscopeParams p;
      p.pan = (-25.0 + 50.0 * s) * deg;
      p.tilt = rng.uniform(-1.0, 1.0) * h / 3;
      p.roll = rng.uniform(-1.0, 1.0) * h / 3;
      p.depth = rng.uniform(-5.0, 5.0);
      g.start.push_back(endoscope_base_T_hand(p));
    }
  } else {
    // A camera 80 mm off the flange, looking along the hand's z axis; a 9 x 6 board of 25 mm
    // squares on the table. The start session swings the camera about the board centre about
    // axes within the cone around the base's x axis (a sweep in one vertical plane), its
    // position wandering by up to 20 mm.
    g.hand_T_camera = Pose{rpy_deg(2.0, -3.0, 90.0), Vector3<double>(30.0, -20.0, 80.0)};
    g.target_point = Vector3<double>(100.0, 62.5, 0.0);
    g.base_T_target = Pose{rpy_deg(0.0, 0.0, 15.0), Vector3<double>(550.0, -60.0, 0.0)};
    const Vector3<double> centre = g.base_T_target * g.target_point;
    // Looking straight down at the centre from 450 mm: camera z = -base z.
    const Pose base_T_camera0{rot_x(std::numbers::pi) * rot_z(20.0 * deg), centre + Vector3<double>(0, 0, 450.0)};
    const Pose base_T_hand0 = base_T_camera0 * g.hand_T_camera.inverse();
    for (int i = 0; i < start_frames; ++i) {
      const double s = start_frames > 1 ? double(i) / (start_frames - 1) : 0.0;
      const Vector3<double> axis = in_cone(Vector3<double>::UnitX(), h, rng);
      const Quat R = Quat::from_axis_angle(axis, (-35.0 + 70.0 * s) * deg);
      // Held by hand, not on a fixture: the camera's position wanders by some 20 mm.
      g.start.push_back(
          {(R * base_T_hand0.q).normalized(), R.rotate(base_T_hand0.t - centre) + centre + rng.in_ball(20.0)});
    }
  }
  return g;
}

Pose remounted(const Pose& X, double rotation_deg, double translation, std::uint64_t seed) {
  Random rng(stream_seed(seed, 23));
  const Quat turn = Quat::from_axis_angle(rng.unit_vector(), rotation_deg * deg);
  return {(turn * X.q).normalized(), X.t + rng.unit_vector() * translation};
}

Observation observe(const GuidanceScenario& g, const Pose& true_base_T_hand, int index) {
  Random rng(stream_seed(g.seed ^ 0xA5A5A5A5ULL, 1000 + static_cast<std::uint64_t>(index)));
  const Pose camera_T_target = (true_base_T_hand * g.hand_T_camera).inverse() * g.base_T_target;
  const Pose robot_noise = noise_pose(rng, g.robot_rotation_noise_deg * deg, g.robot_translation_noise);
  const Pose camera_noise = noise_pose(rng, g.camera_rotation_noise_deg * deg, g.camera_translation_noise);
  return {index, true_base_T_hand * robot_noise, camera_T_target * camera_noise};
}

HandLine true_shaft(const GuidanceScenario& g) {
  ensure(g.fulcrum.has_value() && g.start.size() >= 2, "true_shaft: a trocar scenario is needed");
  // Every start pose passes the trocar point exactly: seen from the hand, the point lies on the
  // shaft in each of them.
  const Vector3<double> a = g.start.front().inverse() * *g.fulcrum, b = g.start.back().inverse() * *g.fulcrum;
  return {a, (b - a).normalized()};
}

double trocar_offset(const GuidanceScenario& g, const Pose& H) {
  const HandLine shaft = true_shaft(g);
  const Vector3<double> u = H.q.rotate(shaft.direction), v = *g.fulcrum - H * shaft.point;
  return (v - u * u.dot(v)).norm();
}

TargetView true_view(const GuidanceScenario& g, const Pose& H) {
  const Pose C = (H * g.hand_T_camera).inverse() * g.base_T_target;
  const Vector3<double> p = C * g.target_point;
  const Vector3<double> n = C.q.rotate(Vector3<double>::UnitZ());
  const double d = p.norm();
  return {d, std::acos(std::clamp(p.z() / d, -1.0, 1.0)), std::acos(std::clamp(std::abs(n.dot(p / d)), 0.0, 1.0))};
}

Pose random_trocar_pivot(const GuidanceScenario& g, const Pose& from, std::uint64_t draw, double distance_margin,
                         double angle_margin_deg) {
  const HandLine shaft = true_shaft(g);
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0, off = 0, tilt = 0;
  for (const auto& H : g.start) {
    const TargetView v = true_view(g, H);
    dmin = std::min(dmin, v.distance);
    dmax = std::max(dmax, v.distance);
    off = std::max(off, v.off_axis);
    tilt = std::max(tilt, v.tilt);
  }
  Random rng(stream_seed(g.seed ^ 0x5A5A5A5AULL, draw));
  for (int attempt = 0; attempt < 1000000; ++attempt) {
    const Quat R = Quat::from_axis_angle(rng.unit_vector(), rng.uniform(10.0, 40.0) * deg);
    Pose H{(R * from.q).normalized(), R.rotate(from.t - *g.fulcrum) + *g.fulcrum};
    H.t += H.q.rotate(shaft.direction) * rng.uniform(-5.0, 5.0);
    const TargetView v = true_view(g, H);
    if (v.distance >= dmin / (1 + distance_margin) && v.distance <= dmax * (1 + distance_margin) &&
        v.off_axis <= off + angle_margin_deg * deg && v.tilt <= std::min(80 * deg, tilt + angle_margin_deg * deg))
      return H;
  }
  ensure(false, "random_trocar_pivot: no pivot keeps the target in view");
  return from;
}

Pose SimulatedStream::true_base_T_hand(double t) const {
  const double u = std::clamp(t, 0.0, double(truth_path.size() - 1) / 1000.0) * 1000.0;
  const std::size_t i = std::min(static_cast<std::size_t>(u), truth_path.size() - 1);
  if (i + 1 >= truth_path.size()) return truth_path.back();
  return sclerp(DualQuat::from_transform(truth_path[i]), DualQuat::from_transform(truth_path[i + 1]), u - double(i))
      .to_transform();
}

SimulatedStream simulate_stream(const StreamSimulationOptions& o) {
  auto finite_positive = [](double x) { return std::isfinite(x) && x > 0; };
  ensure(finite_positive(o.duration) && finite_positive(o.robot_rate) && finite_positive(o.camera_rate) &&
             finite_positive(o.segment_seconds),
         "simulate_stream: duration, rates and segment time must be positive");
  ensure(o.duration * o.robot_rate <= 1e6 && o.duration * 1000 <= 1e7 && o.duration * o.camera_rate <= 1e6,
         "simulate_stream: at most 10^6 robot samples and camera frames");
  ensure(std::isfinite(o.time_offset) && std::abs(o.time_offset) < o.duration,
         "simulate_stream: the time offset must be shorter than the duration");
  ensure(non_negative(o.camera_rotation_noise_deg) && non_negative(o.camera_translation_noise) &&
             non_negative(o.robot_rotation_noise_deg) && non_negative(o.robot_translation_noise) &&
             non_negative(o.spike_rotation_deg) && non_negative(o.spike_translation),
         "simulate_stream: noise and spike magnitudes must be >= 0");
  ensure(o.spike_fraction >= 0 && o.spike_fraction <= 1, "simulate_stream: spike_fraction must be in [0, 1]");
  Random path_rng(stream_seed(o.seed, 11));
  Random robot_noise_rng(stream_seed(o.seed, 12));
  Random camera_noise_rng(stream_seed(o.seed, 13));
  Random spike_rng(stream_seed(o.seed, 14));

  SimulatedStream s;
  s.time_offset = o.time_offset;
  s.hand_T_camera = default_endoscope_hand_T_camera();
  const Pose camera_T_target_nominal{rpy_deg(8.0, -12.0, 25.0), Vector3<double>(-6.0, 4.0, 130.0)};
  s.base_T_target = endoscope_base_T_hand({}) * s.hand_T_camera * camera_T_target_nominal;
  // The truth at 1 kHz: the endoscope path with a waypoint every segment_seconds.
  const int truth_samples = static_cast<int>(std::lround(o.duration * 1000)) + 1;
  const int waypoints = std::max(2, static_cast<int>(std::ceil(o.duration / o.segment_seconds)) + 1);
  s.truth_path = o.still ? std::vector<Pose>(static_cast<std::size_t>(truth_samples), endoscope_base_T_hand({}))
                         : endoscope_path(truth_samples, std::min(waypoints, truth_samples), path_rng);

  const int samples = static_cast<int>(std::floor(o.duration * o.robot_rate + 1e-9)) + 1;
  const int spikes = static_cast<int>(std::lround(o.spike_fraction * samples));
  std::vector<char> spiked(static_cast<std::size_t>(samples), 0);
  for (int k = 0; k < spikes; ++k) {
    int j = static_cast<int>(spike_rng.uniform(0.0, double(samples)));
    j = std::clamp(j, 0, samples - 1);
    if (spiked[static_cast<std::size_t>(j)]) continue;
    spiked[static_cast<std::size_t>(j)] = 1;
    s.spike_samples.push_back(j);
  }
  std::sort(s.spike_samples.begin(), s.spike_samples.end());
  s.robot_stream.reserve(static_cast<std::size_t>(samples));
  for (int j = 0; j < samples; ++j) {
    const double t = j / o.robot_rate;
    Pose H = s.true_base_T_hand(t);
    if (spiked[static_cast<std::size_t>(j)]) {
      const Vector3<double> axis = spike_rng.unit_vector(), direction = spike_rng.unit_vector();
      H = H * Pose{Quat::from_axis_angle(axis, o.spike_rotation_deg * deg), direction * o.spike_translation};
    }
    H = H * noise_pose(robot_noise_rng, o.robot_rotation_noise_deg * deg, o.robot_translation_noise);
    s.robot_stream.push_back({t, H, {}});
  }
  // Images stamped t on the camera clock, taken at robot time t + offset within the stream.
  // The first image comes at a random moment between two robot samples (the two clocks tick
  // independently), not in step with them.
  const double phase = Random(stream_seed(o.seed, 15)).uniform(0.0, 1.0) / o.robot_rate;
  const double first = std::max(0.0, -o.time_offset) + phase, last = o.duration - std::max(0.0, o.time_offset);
  const Pose X_inverse = s.hand_T_camera.inverse();
  for (int k = 0;; ++k) {
    const double t = first + k / o.camera_rate;
    if (t > last) break;
    const Pose C = X_inverse * s.true_base_T_hand(t + o.time_offset).inverse() * s.base_T_target;
    s.frames.push_back(
        {k, t, C * noise_pose(camera_noise_rng, o.camera_rotation_noise_deg * deg, o.camera_translation_noise)});
  }
  return s;
}

SimulationOptions alf_like_options(int frames, std::uint64_t seed) {
  SimulationOptions o;
  o.mode = SimulationMode::endoscope;
  o.setup = Setup::eye_in_hand;
  o.frames = frames;
  o.seed = seed;
  o.spike_fraction = 0.1;  // a few robot pose spikes, as in the paper's recorded sequences
  // One sweep through six waypoints whatever the length: longer sequences sample the same
  // movement more densely, so consecutive frames move less (as ALF2 vs ALF1).
  o.waypoints = 6;
  return o;
}

}  // namespace hec
