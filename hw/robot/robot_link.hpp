// Client and server ends of the robot protocol (docs/aesop-protocol.md) over a SerialPort.
#pragma once
#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "hw/protocol/aesop_codec.hpp"
#include "hw/serial/serial_port.hpp"

namespace hec::hw {

/// The robot did not answer correctly within the retries; the message names the last reason.
class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Timeouts and retries of the client.
struct LinkOptions {
  std::chrono::milliseconds reply_timeout{200};  ///< per attempt
  int attempts = 5;                              ///< requests sent before giving up
};

/// Asks the robot for joints and status with timeouts, retries and resynchronisation.
class RobotClient {
 public:
  RobotClient(SerialPort& port, LinkOptions options = {}, std::unique_ptr<FrameCodec> codec = nullptr);
  /// The 7 joint values. Throws LinkError after `attempts` failed tries, SerialError if the device vanished.
  JointValues read_joints();
  /// Simulator only: the noise-free joints at this moment (LinkError from a real robot).
  JointValues read_sim_truth();
  /// (state, error) of the robot.
  std::pair<RobotState, RobotError> read_status();
  /// Counters for diagnostics.
  int retries() const { return retries_; }
  int rejected_frames() const { return rejected_; }

 private:
  Message transact(MessageType request, MessageType reply);
  SerialPort& port_;
  LinkOptions options_;
  std::unique_ptr<FrameCodec> codec_;
  std::uint8_t seq_ = 0;
  int retries_ = 0, rejected_ = 0;
};

/// The reply of a robot to one request, given the current joints (the protocol's server side).
/// `truth` answers sim_truth (a simulator); without it sim_truth is an unknown command.
Message robot_reply(const Message& request, const std::function<JointValues()>& joints,
                    RobotState state = RobotState::ready, const std::function<JointValues()>& truth = {});

}  // namespace hec::hw
