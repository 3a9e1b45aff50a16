#include "hw/robot/robot_link.hpp"

#include <array>
#include <fmt/core.h>

namespace hec::hw {

RobotClient::RobotClient(SerialPort& port, LinkOptions options, std::unique_ptr<FrameCodec> codec)
    : port_(port), options_(options), codec_(codec ? std::move(codec) : std::make_unique<AesopCodec>()) {}

Message RobotClient::transact(MessageType request, MessageType reply) {
  std::string last = "no reply";
  for (int attempt = 0; attempt < options_.attempts; ++attempt) {
    if (attempt > 0) ++retries_;
    const std::uint8_t seq = ++seq_;
    codec_->reset();
    port_.write_all(codec_->encode(Message{request, seq, {}}));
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
      const std::size_t n =
          port_.read_some(buf, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now) +
                                   std::chrono::milliseconds(1));
      codec_->feed(std::span(buf.data(), n));
    }
  }
  throw LinkError(fmt::format("{}: no valid {} reply after {} attempts (last: {})", port_.name(), to_string(reply),
                              options_.attempts, last));
}

JointValues RobotClient::read_joints() {
  const Message m = transact(MessageType::read_joints, MessageType::joints);
  return *decode_joints_payload(m.payload);  // length is guaranteed by the codec
}

JointValues RobotClient::read_sim_truth() {
  const Message m = transact(MessageType::sim_truth, MessageType::sim_truth_joints);
  return *decode_joints_payload(m.payload);
}

std::pair<RobotState, RobotError> RobotClient::read_status() {
  const Message m = transact(MessageType::read_status, MessageType::status);
  return {static_cast<RobotState>(m.payload[0]), static_cast<RobotError>(m.payload[1])};
}

Message robot_reply(const Message& request, const std::function<JointValues()>& joints, RobotState state,
                    const std::function<JointValues()>& truth) {
  const auto err = [&](RobotError e) {
    return Message{MessageType::error, request.seq,
                   {static_cast<std::uint8_t>(e), static_cast<std::uint8_t>(request.type)}};
  };
  switch (request.type) {
    case MessageType::ping: return Message{MessageType::pong, request.seq, {}};
    case MessageType::read_joints:
      if (state == RobotState::fault) return err(RobotError::hardware);
      return Message{MessageType::joints, request.seq, encode_joints_payload(joints())};
    case MessageType::read_status:
      return Message{MessageType::status, request.seq,
                     {static_cast<std::uint8_t>(state),
                      static_cast<std::uint8_t>(state == RobotState::fault ? RobotError::hardware : RobotError::none)}};
    case MessageType::sim_truth:
      if (!truth) return err(RobotError::unknown_command);
      return Message{MessageType::sim_truth_joints, request.seq, encode_joints_payload(truth())};
    default: return err(RobotError::unknown_command);
  }
}

}  // namespace hec::hw
