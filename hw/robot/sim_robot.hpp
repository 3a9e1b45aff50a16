// A simulated AESOP robot: the core's endoscope simulator (hec.simulate) gives a smooth path
// through a trocar; the path is turned into joint values by the inverse kinematics of the DH
// model, and the robot moves along it in time. Readings get joint noise and the paper's pose
// spikes where the direction of motion changes. It also takes motion commands (modelled; see
// docs/aesop-protocol.md): from the first command on it leaves the path and moves in joint space
// at limited joint speeds to each commanded target, then holds it.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "hw/kinematics/dh_model.hpp"
#include "hw/protocol/aesop_codec.hpp"

namespace hec::hw {

/// Parameters of the simulated robot.
struct SimRobotOptions {
  std::uint64_t seed = 1;
  int path_frames = 100;           ///< poses along the simulated path
  double period = 0.2;             ///< seconds per path pose (the robot's speed)
  double joint_noise_mm = 0.02;    ///< std dev of joint 1 readings
  double joint_noise_deg = 0.005;  ///< std dev of joints 2..7 readings
  double spike_fraction = 0.1;     ///< fraction of path poses (direction changes) with a spike
  double spike_deg = 1.0;          ///< joint offset of a spike on joints 2..4
  double spike_mm = 3.0;           ///< joint-1 offset of a spike
  /// Where the simulator's target point lies in the board frame (first inner corner = origin):
  /// the board's centre, so that the camera sees the whole board (default: 9 x 6, 10 mm squares).
  double board_centre_x = 40.0, board_centre_y = 25.0;
  double joint_speed_deg = 30;  ///< commanded motion: speed of the revolute joints [deg/s]
  double slide_speed_mm = 30;   ///< commanded motion: speed of joint 1 [mm/s]
  /// The camera head re-mounted: hand_T_camera turned by remount_deg about a random axis and
  /// moved by remount_mm in a random direction (hec::remounted, from the seed); 0, 0: as is.
  double remount_deg = 0, remount_mm = 0;
};

/// Deterministic for a given seed: the recorder's synthetic camera builds the same robot to know
/// the ground truth (hand_T_camera, base_T_target) without a side channel.
class SimRobot {
 public:
  explicit SimRobot(const SimRobotOptions& options);
  /// Noise-free joints at time t (seconds since start; the path runs back and forth, or the
  /// commanded motion once there was a command).
  JointValues true_joints(double t) const;
  /// What the encoders report at time t: true joints + noise (+ a spike near spike poses; after a
  /// commanded move, with probability spike_fraction, a spike for as long as the robot holds it).
  JointValues measured_joints(double t);
  /// A motion command at time t to joints q (the simulator's answer to move_joints): joint_limit
  /// when q is outside the ranges, else the robot starts moving.
  RobotError command(const JointValues& q, double t);
  /// moving while a commanded motion runs, else ready.
  RobotState state(double t) const;
  /// hand_T_camera and base_T_target as sent over the link.
  WorldValues world() const;
  /// The kinematic model a recorder uses (the shipped default; base = the robot's base).
  const DhModel& model() const { return model_; }
  /// Truth: the endoscope camera on the hand, and the target in the model's base frame.
  const Eigen::Matrix4d& hand_T_camera() const { return hand_T_camera_; }
  const Eigen::Matrix4d& base_T_target() const { return base_T_target_; }
  /// Largest IK position / rotation residual along the path (mm, radians): how well the robot
  /// follows the simulator's poses. The truth always is the forward kinematics of true_joints().
  double max_ik_position_error() const { return max_pos_err_; }
  double max_ik_rotation_error() const { return max_rot_err_; }
  /// Path poses out of the robot's reach (it waits at the previous pose instead).
  int unreachable_poses() const { return unreachable_; }
  const std::vector<int>& spike_poses() const { return spikes_; }
  double period() const { return options_.period; }

 private:
  double path_position(double t) const;  ///< fractional path index at time t
  SimRobotOptions options_;
  DhModel model_;
  std::vector<JointValues> path_;
  std::vector<int> spikes_;
  Eigen::Matrix4d hand_T_camera_ = Eigen::Matrix4d::Identity(), base_T_target_ = Eigen::Matrix4d::Identity();
  double max_pos_err_ = 0, max_rot_err_ = 0;
  int unreachable_ = 0;
  std::mt19937_64 rng_;
  // Commanded motion: from `from_` at t0_ to `to_` at t1_.
  bool commanded_ = false, spiked_ = false;
  JointValues from_{}, to_{};
  double t0_ = 0, t1_ = 0;
};

}  // namespace hec::hw
