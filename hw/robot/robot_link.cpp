#include "hw/robot/robot_link.hpp"

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <fmt/core.h>
#include <thread>

namespace hec::hw {

AesopLink::AesopLink(SerialPort& port, LinkOptions options, std::unique_ptr<FrameCodec> codec)
    : port_(port), options_(options), codec_(codec ? std::move(codec) : std::make_unique<AesopCodec>()) {}

Message AesopLink::transact(MessageType request, MessageType reply, std::vector<std::uint8_t> payload) {
  std::string last = "no reply";
  for (int attempt = 0; attempt < options_.attempts; ++attempt) {
    if (attempt > 0) ++retries_;
    const std::uint8_t seq = ++seq_;
    codec_->reset();
    port_.write_all(codec_->encode(Message{request, seq, payload}));
    const auto deadline = std::chrono::steady_clock::now() + options_.reply_timeout;
    bool retry = false;
    std::string rejected;  // the first thing the decoder threw away during this attempt
    while (!retry) {
      while (auto ev = codec_->poll()) {
        if (auto* e = std::get_if<DecodeError>(&*ev)) {
          ++rejected_;
          last = fmt::format("rejected bytes at offset {}: {}", e->offset, e->reason);
          if (rejected.empty()) rejected = last;  // the first error is the cause; resynchronising follows
          continue;
        }
        const auto& m = std::get<Message>(*ev);
        if (m.seq != seq) {
          last = fmt::format("reply with sequence {} instead of {}", m.seq, seq);
          continue;  // a late reply to an earlier attempt
        }
        if (m.type == MessageType::error) {
          if (m.payload.empty()) {
            ++rejected_;
            last = "error reply without an error code";
            continue;
          }
          const auto code = static_cast<RobotError>(m.payload[0]);
          if (code == RobotError::busy || code == RobotError::bad_frame) {
            last = fmt::format("robot replied '{}'", to_string(code));
            retry = true;
            break;
          }
          throw LinkError(fmt::format("{}: robot refused {}: {}", port_.name(), to_string(request), to_string(code)));
        }
        if (m.type != reply) {
          last = fmt::format("unexpected reply {} to {}", to_string(m.type), to_string(request));
          continue;
        }
        if (m.payload.size() != payload_length(reply)) {
          // Only a codec that checks less than AesopCodec lets this through.
          ++rejected_;
          last = fmt::format("{} reply with {} payload bytes instead of {}", to_string(reply), m.payload.size(),
                             payload_length(reply));
          continue;
        }
        return m;
      }
      if (retry) break;
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) {
        last = fmt::format("timeout after {} ms", options_.reply_timeout.count());
        if (!rejected.empty()) last += ", after " + rejected;
        break;
      }
      std::array<std::uint8_t, 256> buf{};
      const std::size_t n = port_.read_some(
          buf, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now) + std::chrono::milliseconds(1));
      codec_->feed(std::span(buf.data(), n));
    }
  }
  throw LinkError(fmt::format("{}: no valid {} reply after {} attempts (last: {})", port_.name(), to_string(reply),
                              options_.attempts, last));
}

namespace {
JointValues joints_of(const Message& m, const std::string& device) {
  const auto q = decode_joints_payload(m.payload);
  if (!q) throw LinkError(fmt::format("{}: {} reply of {} bytes", device, to_string(m.type), m.payload.size()));
  return *q;
}
}  // namespace

JointValues AesopLink::read_joints() {
  return joints_of(transact(MessageType::read_joints, MessageType::joints), name());
}

JointValues AesopLink::read_sim_truth() {
  return joints_of(transact(MessageType::sim_truth, MessageType::sim_truth_joints), name());
}

std::pair<RobotState, RobotError> AesopLink::read_status() {
  const Message m = transact(MessageType::read_status, MessageType::status);
  const std::uint8_t state = m.payload.at(0), error = m.payload.at(1);
  if (state > static_cast<std::uint8_t>(RobotState::fault) || error > static_cast<std::uint8_t>(RobotError::hardware))
    throw LinkError(fmt::format("{}: status reply with unknown state {} or error code {}", name(), state, error));
  return {static_cast<RobotState>(state), static_cast<RobotError>(error)};
}

void AesopLink::move_to(const JointValues& q) {
  (void)transact(MessageType::move_joints, MessageType::move_accepted, encode_joints_payload(q));
}

SimWorld AesopLink::read_sim_world() {
  const Message m = transact(MessageType::sim_world, MessageType::sim_world_data);
  const auto w = decode_world_payload(m.payload);
  if (!w) throw LinkError(fmt::format("{}: sim_world_data reply of {} bytes", name(), m.payload.size()));
  return {matrix_from_wire(w->data()), matrix_from_wire(w->data() + 7)};
}

Message robot_reply(const Message& request, const RobotBackend& robot) {
  const auto err = [&](RobotError e) {
    return Message{
        MessageType::error, request.seq, {static_cast<std::uint8_t>(e), static_cast<std::uint8_t>(request.type)}};
  };
  const RobotState state = robot.state ? robot.state() : RobotState::ready;
  switch (request.type) {
    case MessageType::ping:
      return Message{MessageType::pong, request.seq, {}};
    case MessageType::read_joints:
      if (state == RobotState::fault) return err(RobotError::hardware);
      return Message{MessageType::joints, request.seq, encode_joints_payload(robot.joints())};
    case MessageType::read_status:
      return Message{MessageType::status,
                     request.seq,
                     {static_cast<std::uint8_t>(state),
                      static_cast<std::uint8_t>(state == RobotState::fault ? RobotError::hardware : RobotError::none)}};
    case MessageType::move_joints: {
      if (!robot.move) return err(RobotError::unknown_command);
      const auto q = decode_joints_payload(request.payload);
      if (!q) return err(RobotError::bad_frame);
      if (state == RobotState::fault) return err(RobotError::hardware);
      const RobotError e = robot.move(*q);
      if (e != RobotError::none) return err(e);
      return Message{MessageType::move_accepted, request.seq, {}};
    }
    case MessageType::sim_truth:
      if (!robot.truth) return err(RobotError::unknown_command);
      return Message{MessageType::sim_truth_joints, request.seq, encode_joints_payload(robot.truth())};
    case MessageType::sim_world: {
      const auto w = robot.world ? robot.world() : std::nullopt;
      if (!w) return err(RobotError::unknown_command);
      return Message{MessageType::sim_world_data, request.seq, encode_world_payload(*w)};
    }
    default:
      return err(RobotError::unknown_command);
  }
}

void wait_until_ready(RobotLink& robot, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    const auto [state, error] = robot.read_status();
    if (state == RobotState::ready) return;
    if (state == RobotState::fault)
      throw LinkError(fmt::format("{}: robot fault while moving: {}", robot.name(), to_string(error)));
    if (std::chrono::steady_clock::now() > deadline)
      throw LinkError(fmt::format("{}: the robot did not arrive within {} ms", robot.name(), timeout.count()));
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

Eigen::Matrix4d matrix_from_wire(const double* qt) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = Eigen::Quaterniond(qt[0], qt[1], qt[2], qt[3]).normalized().toRotationMatrix();
  m.topRightCorner<3, 1>() = Eigen::Vector3d(qt[4], qt[5], qt[6]);
  return m;
}

void matrix_to_wire(const Eigen::Matrix4d& m, double* qt) {
  Eigen::Quaterniond q(Eigen::Matrix3d(m.topLeftCorner<3, 3>()));
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1;
  qt[0] = q.w();
  qt[1] = q.x();
  qt[2] = q.y();
  qt[3] = q.z();
  for (int i = 0; i < 3; ++i) qt[4 + i] = m(i, 3);
}

}  // namespace hec::hw
