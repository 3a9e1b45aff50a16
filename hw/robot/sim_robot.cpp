#include "hw/robot/sim_robot.hpp"

#include "hw/robot/robot_link.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>

import hec;
import hec.simulate;

namespace hec::hw {

SimRobot::SimRobot(const SimRobotOptions& options)
    : options_(options), model_(default_aesop_model()), rng_(options.seed) {
  SimulationOptions so;
  so.mode = SimulationMode::endoscope;
  so.setup = Setup::eye_in_hand;
  so.frames = std::max(options.path_frames, 8);
  so.seed = options.seed;
  so.spike_fraction = options.spike_fraction;
  const SimulatedSession sim = simulate(so);
  spikes_ = sim.spike_frames;

  // Mount the robot so that a central configuration of its joint ranges holds the endoscope at
  // the path's mean pose, the centre of what it must reach; of a few such configurations (the
  // middle of the ranges, and the wrist joints a quarter range off it) the one that reaches the
  // most poses of the path. A pose out of reach: the robot waits at the last one it reached, so
  // that every pose of its path passes the endoscope through the trocar. The recorder's base
  // frame is the robot's.
  JointValues q_mid{};
  for (std::size_t i = 0; i < 7; ++i) q_mid[i] = 0.5 * (model_.joints[i].min + model_.joints[i].max);
  std::vector<JointValues> centres{q_mid};
  for (std::size_t j = 3; j < 6; ++j)
    for (double sign : {-1.0, 1.0}) {
      JointValues c = q_mid;
      c[j] += sign * 0.25 * (model_.joints[j].max - model_.joints[j].min);
      centres.push_back(c);
    }
  const Pose centre_pose = mean_pose(sim.true_base_T_hand);
  Eigen::Matrix4d robot_T_sim = Eigen::Matrix4d::Identity();
  int best = -1;
  for (const JointValues& c : centres) {
    const Eigen::Matrix4d r_T_s = (centre_pose.to_matrix() * model_.forward(c).inverse()).inverse();
    std::vector<JointValues> path;
    int unreachable = 0;
    double pos_err = 0, rot_err = 0;
    JointValues q = model_.inverse(r_T_s * sim.true_base_T_hand.front().to_matrix(), c, 1000).q;
    for (const Pose& p : sim.true_base_T_hand) {
      const IkResult r = model_.inverse(r_T_s * p.to_matrix(), q, 300);
      if (r.position_error < 0.1 && r.rotation_error < 1e-4) {
        q = r.q;
        pos_err = std::max(pos_err, r.position_error);
        rot_err = std::max(rot_err, r.rotation_error);
      } else {
        ++unreachable;
      }
      path.push_back(q);
    }
    if (best < 0 || unreachable < best) {
      best = unreachable;
      robot_T_sim = r_T_s;
      path_ = std::move(path);
      unreachable_ = unreachable;
      max_pos_err_ = pos_err;
      max_rot_err_ = rot_err;
    }
    if (best == 0) break;
  }
  hand_T_camera_ = (options.remount_deg > 0 || options.remount_mm > 0
                        ? remounted(sim.hand_T_camera, options.remount_deg, options.remount_mm, options.seed + 7919)
                        : sim.hand_T_camera)
                       .to_matrix();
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
  if (commanded_) {
    if (t >= t1_) return to_;
    const double f = (t - t0_) / (t1_ - t0_);
    JointValues q{};
    for (std::size_t j = 0; j < 7; ++j) q[j] = from_[j] + (to_[j] - from_[j]) * std::clamp(f, 0.0, 1.0);
    return q;
  }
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
  std::normal_distribution<double> mm(0, options_.joint_noise_mm),
      dg(0, options_.joint_noise_deg * std::numbers::pi / 180);
  q[0] += mm(rng_);
  for (std::size_t j = 1; j < 7; ++j) q[j] += dg(rng_);
  const double s = path_position(t);
  const int nearest = static_cast<int>(std::lround(s));
  const bool spike = commanded_
                         ? spiked_ && t >= t1_
                         : std::binary_search(spikes_.begin(), spikes_.end(), nearest) && std::abs(s - nearest) < 0.25;
  if (spike) {
    // A spike: the encoders (or the controller's interpolation) jump while the direction changes.
    const double d = options_.spike_deg * std::numbers::pi / 180;
    q[0] += options_.spike_mm;
    q[1] += d;
    q[2] -= d;
    q[3] += d;
  }
  return q;
}

RobotError SimRobot::command(const JointValues& q, double t) {
  if (!model_.check_limits(q).empty()) return RobotError::joint_limit;
  from_ = true_joints(t);
  to_ = q;
  double duration = std::abs(q[0] - from_[0]) / options_.slide_speed_mm;
  for (std::size_t j = 1; j < 7; ++j)
    duration = std::max(duration, std::abs(q[j] - from_[j]) * 180 / std::numbers::pi / options_.joint_speed_deg);
  t0_ = t;
  t1_ = t + std::max(duration, 1e-3);
  commanded_ = true;
  // A commanded pose reads with a spike as often as the path's direction changes do.
  spiked_ = std::uniform_real_distribution<double>(0, 1)(rng_) < options_.spike_fraction;
  return RobotError::none;
}

RobotState SimRobot::state(double t) const { return commanded_ && t < t1_ ? RobotState::moving : RobotState::ready; }

WorldValues SimRobot::world() const {
  WorldValues w{};
  matrix_to_wire(hand_T_camera_, w.data());
  matrix_to_wire(base_T_target_, w.data() + 7);
  return w;
}

}  // namespace hec::hw
