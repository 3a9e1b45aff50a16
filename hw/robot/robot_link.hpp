// The robot as the recorder sees it (RobotLink: read joints, status, move, and the simulator's
// extras), its implementation over the AESOP protocol (docs/aesop-protocol.md) on a SerialPort,
// and the protocol's server side that the simulator and the tests answer with.
#pragma once
#include <Eigen/Core>
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "hw/protocol/aesop_codec.hpp"
#include "hw/serial/serial_port.hpp"

namespace hec::hw {

/// The robot did not answer correctly within the retries, or refused a request; the message
/// names the device and the last reason.
class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where the simulator's camera and target are (mm): what its synthetic camera needs to render
/// what the simulated endoscope sees.
struct SimWorld {
  Eigen::Matrix4d hand_T_camera = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d base_T_target = Eigen::Matrix4d::Identity();
};

/// What the recorder needs of a robot. Another robot's protocol is one more implementation.
class RobotLink {
 public:
  virtual ~RobotLink() = default;
  /// The device, for messages.
  virtual std::string name() const = 0;
  /// The 7 joint values. Throws LinkError after failed retries, SerialError if the device vanished.
  virtual JointValues read_joints() = 0;
  /// (state, error) of the robot.
  virtual std::pair<RobotState, RobotError> read_status() = 0;
  /// Starts a motion to `q` and returns when the robot has accepted it (read_status says when
  /// it arrives). Throws LinkError when the robot refuses: it takes no motion commands, or `q`
  /// is outside its joint ranges.
  virtual void move_to(const JointValues& q) = 0;
  /// Simulator only: the noise-free joints now. Throws LinkError from a real robot.
  virtual JointValues read_sim_truth() = 0;
  /// Simulator only: its world. Throws LinkError from a real robot.
  virtual SimWorld read_sim_world() = 0;
  /// Counters for diagnostics.
  virtual int retries() const = 0;
  virtual int rejected_frames() const = 0;
};

/// Timeouts and retries of the client.
struct LinkOptions {
  std::chrono::milliseconds reply_timeout{200};  ///< per attempt
  int attempts = 5;                              ///< requests sent before giving up
};

/// The AESOP protocol over a serial port: requests with timeouts, retries and resynchronisation.
/// Every reply is checked here (type, length, enum values) whatever the codec validated, so a
/// codec that checks less cannot make a malformed reply reach the caller.
class AesopLink final : public RobotLink {
 public:
  AesopLink(SerialPort& port, LinkOptions options = {}, std::unique_ptr<FrameCodec> codec = nullptr);
  std::string name() const override { return port_.name(); }
  JointValues read_joints() override;
  std::pair<RobotState, RobotError> read_status() override;
  void move_to(const JointValues& q) override;
  JointValues read_sim_truth() override;
  SimWorld read_sim_world() override;
  int retries() const override { return retries_; }
  int rejected_frames() const override { return rejected_; }

 private:
  Message transact(MessageType request, MessageType reply, std::vector<std::uint8_t> payload = {});
  SerialPort& port_;
  LinkOptions options_;
  std::unique_ptr<FrameCodec> codec_;
  std::uint8_t seq_ = 0;
  int retries_ = 0, rejected_ = 0;
};

/// What a robot answers with: the protocol's server side. Empty functions mean the robot does
/// not have that feature (a real robot has no truth or world; one without `move` takes no
/// motion commands) and answer `error` / unknown command.
struct RobotBackend {
  std::function<JointValues()> joints;                 ///< what the encoders read now
  std::function<RobotState()> state;                   ///< empty: always ready
  std::function<JointValues()> truth;                  ///< simulator: noise-free joints now
  std::function<std::optional<WorldValues>()> world;   ///< simulator: its world
  std::function<RobotError(const JointValues&)> move;  ///< starts a motion; error::none when accepted
};

/// The reply of a robot to one request.
Message robot_reply(const Message& request, const RobotBackend& robot);

/// Waits until the robot reports `ready` (polling its status), at most `timeout`. Throws
/// LinkError when it reports a fault or does not arrive in time.
void wait_until_ready(RobotLink& robot, std::chrono::milliseconds timeout);

/// A pose as 4x4 matrix from world values (quaternion w x y z, translation), and back.
Eigen::Matrix4d matrix_from_wire(const double* qt);
void matrix_to_wire(const Eigen::Matrix4d& m, double* qt);

}  // namespace hec::hw
