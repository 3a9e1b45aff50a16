// Calibrates from arrays of poses, as a program that holds robot and camera poses calls hec:
// 4x4 matrices in, the hand-eye transform, its uncertainty, the rejected frames and the
// verdict out. The poses here are made up from a known transform (with a little noise and one
// robot pose spike) so that the program can check its answer; exit 0 when hec finds it.
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

import hec;

int main() {
  // The unknowns: hand_T_camera (X) and base_T_target (Y).
  const hec::Pose X{hec::Quat::from_axis_angle({0.3, -0.5, 0.8}, 0.7), {0.02, -0.01, 0.05}};
  const hec::Pose Y{hec::Quat::from_axis_angle({0, 0, 1}, 0.2), {0.6, 0.1, 0.0}};
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0, 1e-4);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Eigen::Matrix4d> base_T_hand, camera_T_target;
  for (int i = 0; i < 20; ++i) {
    const hec::Pose hand{hec::Quat::from_axis_angle({u(rng), u(rng), 1 + u(rng)}, 0.8 * u(rng)),
                         {0.4 + 0.1 * u(rng), 0.1 * u(rng), 0.3 + 0.1 * u(rng)}};
    // Eye-in-hand: base_T_hand * hand_T_camera * camera_T_target = base_T_target.
    hec::Pose camera = (hand * X).inverse() * Y;
    camera.t += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    hec::Pose robot = hand;
    if (i == 7) robot.t.x() += 0.01;  // a pose spike of 1 cm
    base_T_hand.push_back(robot.to_matrix());
    camera_T_target.push_back(camera.to_matrix());
  }

  try {
    const hec::CalibrationResult r = hec::calibrate(base_T_hand, camera_T_target, hec::Setup::eye_in_hand);
    const Eigen::Matrix4d hand_T_camera = r.X.to_matrix();
    std::printf("hand_T_camera:\n");
    for (int row = 0; row < 4; ++row)
      std::printf("  % .6f % .6f % .6f % .6f\n", hand_T_camera(row, 0), hand_T_camera(row, 1), hand_T_camera(row, 2),
                  hand_T_camera(row, 3));
    if (r.uncertainty)
      std::printf("uncertainty: %.4f deg, %.6f (1 sigma)\n", r.uncertainty->rotation_deg, r.uncertainty->translation);
    std::printf("rejected frames:");
    for (int f : r.frames_rejected) std::printf(" %d", f);
    std::printf("\nverdict: %s\n", std::string(hec::to_string(r.quality.verdict)).c_str());
    for (const auto& reason : r.quality.reasons()) std::printf("  %s\n", reason.c_str());
    // The check against the transform the poses were made from.
    const double rotation_error = hec::angle_between(r.X.q, X.q) / hec::deg;
    const double translation_error = (r.X.t - X.t).norm();
    std::printf("error against the truth: %.4f deg, %.6f\n", rotation_error, translation_error);
    const bool found = rotation_error < 0.05 && translation_error < 1e-3 && r.frames_rejected == std::vector<int>{7};
    return found ? 0 : 1;
  } catch (const hec::CalibrationError& e) {
    std::fprintf(stderr, "calibration failed: %s\n", e.what());
    return 2;
  }
}
