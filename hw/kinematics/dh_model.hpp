// Denavit-Hartenberg forward kinematics from the 7 joint values to base_T_hand, and a damped
// least-squares inverse. Poses are 4x4 homogeneous matrices (p_base = base_T_hand * p_hand).
#pragma once
#include <Eigen/Core>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hw/protocol/aesop_codec.hpp"

namespace hec::hw {

/// A DH configuration file is malformed; the message names the file and the field.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One joint, standard DH: A_i = Rz(theta + q) Tz(d) Tx(a) Rx(alpha) for a revolute joint,
/// Rz(theta) Tz(d + q) Tx(a) Rx(alpha) for a prismatic one. Lengths mm, angles radians.
struct DhJoint {
  std::string name;
  bool prismatic = false;
  double a = 0, alpha = 0, d = 0, theta = 0;
  double min = 0, max = 0;  ///< joint range (mm or radians)
};

/// Result of the inverse kinematics.
struct IkResult {
  JointValues q{};
  double position_error = 0;  ///< mm
  double rotation_error = 0;  ///< radians
  int iterations = 0;
  bool converged = false;
};

/// A serial chain of 7 DH joints plus fixed base and tool transforms.
class DhModel {
 public:
  std::string robot;
  std::vector<DhJoint> joints;  ///< exactly 7
  Eigen::Matrix4d base_T_joint0 = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d flange_T_hand = Eigen::Matrix4d::Identity();  ///< last DH frame to the endoscope plug

  /// The DH link transform A_i for joint value q (Precondition: i < 7).
  Eigen::Matrix4d link(std::size_t i, double q) const;
  /// base_T_hand = base_T_joint0 * A_1(q1) ... A_7(q7) * flange_T_hand.
  Eigen::Matrix4d forward(const JointValues& q) const;
  /// Empty if every joint is within its range, else a message naming the joint.
  std::string check_limits(const JointValues& q) const;
  /// Clamps q into the joint ranges.
  JointValues clamp(const JointValues& q) const;
  /// Damped least squares from `start` towards base_T_hand `target`, staying within the ranges.
  IkResult inverse(const Eigen::Matrix4d& target, const JointValues& start, int max_iterations = 200) const;
};

/// Parses a DH configuration (JSON, see hw/config/aesop3000_dh.json); `source` names it in errors.
DhModel parse_dh_model(std::string_view json_text, std::string_view source);
/// Reads and parses a DH configuration file.
DhModel load_dh_model(const std::string& path);
/// The shipped default AESOP 3000 model (approximate, from the public DH model).
DhModel default_aesop_model();
/// Path of the shipped default configuration file.
std::string default_dh_config_path();

}  // namespace hec::hw
