// A minimal synthetic hand-eye data generator for the core's unit tests (independent of the
// session simulator): random robot poses, a known hand_T_camera / base_T_target, optional noise.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

import hec;

namespace hec::testing {

inline Pose random_pose(std::mt19937& rng, double max_angle, double max_t) {
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u(-1, 1);
  const Eigen::Vector3d axis(n01(rng), n01(rng), n01(rng));
  const double angle = max_angle * std::abs(u(rng));
  return {Quat::from_axis_angle(axis, angle), Eigen::Vector3d(u(rng), u(rng), u(rng)) * max_t};
}

inline Pose small_noise(std::mt19937& rng, double sigma_rad, double sigma_t) {
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d rv(n(rng) * sigma_rad, n(rng) * sigma_rad, n(rng) * sigma_rad);
  return {Quat::from_rotation_vector(rv), Eigen::Vector3d(n(rng), n(rng), n(rng)) * sigma_t};
}

struct Synthetic {
  std::vector<Observation> frames;
  Pose X, Y;
};

/// Eye-in-hand frames: base_T_hand random, camera_T_target = (base_T_hand X)^-1 Y, plus noise.
/// Eye-to-hand: X = base_T_camera, Y = hand_T_target, camera_T_target = X^-1 base_T_hand Y.
inline Synthetic make_synthetic(int n, unsigned seed, Setup setup = Setup::eye_in_hand, double cam_rot = 0,
                                double cam_t = 0, double rob_rot = 0, double rob_t = 0, double max_robot_angle = 2.5) {
  std::mt19937 rng(seed);
  Synthetic s;
  s.X = random_pose(rng, 1.5, 0.2);
  s.Y = random_pose(rng, 1.5, 1.0);
  for (int i = 0; i < n; ++i) {
    const Pose H = random_pose(rng, max_robot_angle, 1.0);
    Pose C = setup == Setup::eye_in_hand ? (H * s.X).inverse() * s.Y : s.X.inverse() * H * s.Y;
    C = C * small_noise(rng, cam_rot, cam_t);
    const Pose Hn = H * small_noise(rng, rob_rot, rob_t);
    s.frames.push_back({i, Hn, C});
  }
  return s;
}

/// The frames of a guidance scenario's start session, as recorded (with noise).
inline std::vector<Observation> start_frames(const GuidanceScenario& g) {
  std::vector<Observation> out;
  for (std::size_t i = 0; i < g.start.size(); ++i) out.push_back(observe(g, g.start[i], static_cast<int>(i)));
  return out;
}

/// Calibration options for sessions in millimetres, with the tool's default tolerance.
inline CalibrationOptions mm_options() {
  CalibrationOptions o;
  o.tolerance = {0.1, 1.0, "mm", {}};
  return o;
}

inline double rotation_error_deg(const Pose& a, const Pose& b) {
  return angle_between(a.q, b.q) * 180 / std::numbers::pi;
}
inline double translation_error(const Pose& a, const Pose& b) { return (a.t - b.t).norm(); }

}  // namespace hec::testing
