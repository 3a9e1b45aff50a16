#include "hw/robot/sim_robot.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

import hec;
import hec.simulate;

namespace hec::hw {

SimRobot::SimRobot(const SimRobotOptions& options) : options_(options), model_(default_aesop_model()), rng_(options.seed) {
  SimulationOptions so;
  so.mode = SimulationMode::endoscope;
  so.setup = Setup::eye_in_hand;
  so.frames = std::max(options.path_frames, 8);
  so.seed = options.seed;
  so.spike_fraction = options.spike_fraction;
  const SimulatedSession sim = simulate(so);
  spikes_ = sim.spike_frames;

  // Mount the robot so that the middle of its joint ranges holds the endoscope at the path's
  // first pose: base_T_robot * FK(q_mid) = path[0]. The recorder's base frame is the robot's.
  JointValues q_mid{};
  for (std::size_t i = 0; i < 7; ++i) q_mid[i] = 0.5 * (model_.joints[i].min + model_.joints[i].max);
  const Eigen::Matrix4d sim_T_robot = sim.true_base_T_hand.front().to_matrix() * model_.forward(q_mid).inverse();
  const Eigen::Matrix4d robot_T_sim = sim_T_robot.inverse();
  JointValues q = q_mid;
  for (const Pose& p : sim.true_base_T_hand) {
    const IkResult r = model_.inverse(robot_T_sim * p.to_matrix(), q, 300);
    q = r.q;
    max_pos_err_ = std::max(max_pos_err_, r.position_error);
    max_rot_err_ = std::max(max_rot_err_, r.rotation_error);
    path_.push_back(q);
  }
  hand_T_camera_ = sim.hand_T_camera.to_matrix();
  Eigen::Matrix4d target_T_board = Eigen::Matrix4d::Identity();
  target_T_board(0, 3) = -options.board_centre_x;
  target_T_board(1, 3) = -options.board_centre_y;
  base_T_target_ = robot_T_sim * sim.base_T_target.to_matrix() * target_T_board;
}

double SimRobot::path_position(double t) const {
  const double n = static_cast<double>(path_.size() - 1);
  double s = std::fmod(std::max(t, 0.0) / options_.period, 2 * n);
  return s <= n ? s : 2 * n - s;  // back and forth
}

JointValues SimRobot::true_joints(double t) const {
  const double s = path_position(t);
  const auto i = static_cast<std::size_t>(std::floor(s));
  if (i + 1 >= path_.size()) return path_.back();
  const double f = s - static_cast<double>(i);
  JointValues q{};
  for (std::size_t j = 0; j < 7; ++j) q[j] = path_[i][j] + (path_[i + 1][j] - path_[i][j]) * f;
  return q;
}

JointValues SimRobot::measured_joints(double t) {
  JointValues q = true_joints(t);
  std::normal_distribution<double> mm(0, options_.joint_noise_mm), dg(0, options_.joint_noise_deg * std::numbers::pi / 180);
  q[0] += mm(rng_);
  for (std::size_t j = 1; j < 7; ++j) q[j] += dg(rng_);
  const double s = path_position(t);
  const int nearest = static_cast<int>(std::lround(s));
  if (std::binary_search(spikes_.begin(), spikes_.end(), nearest) && std::abs(s - nearest) < 0.25) {
    // A spike: the encoders (or the controller's interpolation) jump while the direction changes.
    const double d = options_.spike_deg * std::numbers::pi / 180;
    q[0] += options_.spike_mm;
    q[1] += d;
    q[2] -= d;
    q[3] += d;
  }
  return q;
}

}  // namespace hec::hw
