// Byte-level framing of the robot link (docs/aesop-protocol.md): one small, replaceable codec
// behind the FrameCodec interface. Decoding never throws on bad bytes: every malformed frame is
// reported with a reason and the stream resynchronises on the next sync pattern.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace hec::hw {

/// Message types of the link. Requests have bit 7 clear, replies have it set.
enum class MessageType : std::uint8_t {
  ping = 0x01,              ///< request: are you there? (empty payload)
  read_joints = 0x02,       ///< request: the 7 joint values (empty payload)
  read_status = 0x03,       ///< request: status word (empty payload)
  move_joints = 0x04,       ///< request, modelled: move to these joints (7 x int32 like `joints`)
  sim_truth = 0x10,         ///< request, simulator only: noise-free joints now (empty payload)
  sim_world = 0x11,         ///< request, simulator only: where camera and target are (empty payload)
  pong = 0x81,              ///< reply to ping (empty payload)
  joints = 0x82,            ///< reply: 7 x int32 little-endian joint values
  status = 0x83,            ///< reply: state byte, error byte
  move_accepted = 0x84,     ///< reply to move_joints: the motion has started (empty payload)
  sim_truth_joints = 0x90,  ///< reply, simulator only: 7 x int32 like `joints`
  sim_world_data = 0x91,    ///< reply, simulator only: hand_T_camera and base_T_target (56 bytes)
  error = 0xFF,             ///< reply: error code byte, type of the rejected request
};

/// Whether `type` is one of the defined message types.
bool is_known_type(std::uint8_t type);
/// Name of a message type, for messages.
std::string_view to_string(MessageType t);
/// Exact payload length required by a message type.
std::size_t payload_length(MessageType t);

/// One frame's content: type, sequence number (echoed by the reply) and payload.
struct Message {
  MessageType type = MessageType::ping;
  std::uint8_t seq = 0;
  std::vector<std::uint8_t> payload;
  friend bool operator==(const Message&, const Message&) = default;
};

/// Why bytes were rejected by the decoder.
enum class DecodeErrorKind {
  garbage,           ///< bytes before a sync pattern were skipped
  bad_length,        ///< length byte larger than the maximum payload
  unknown_type,      ///< type byte not defined
  payload_mismatch,  ///< payload length does not match the type
  bad_checksum,      ///< CRC-16 mismatch
  truncated,         ///< the input ended inside a frame (only from decode_frame / finish)
  trailing_bytes,    ///< bytes after a complete frame (only from decode_frame)
};
std::string_view to_string(DecodeErrorKind k);

/// A rejected frame or skipped bytes: kind, byte offset in the stream, human-readable reason.
struct DecodeError {
  DecodeErrorKind kind = DecodeErrorKind::garbage;
  std::size_t offset = 0;  ///< position in the fed stream where the bad bytes started
  std::size_t bytes = 0;   ///< how many bytes were dropped
  std::string reason;
};

/// Result of polling a decoder: a frame, an error, or nothing yet.
using DecodeEvent = std::variant<Message, DecodeError>;

/// The replaceable framing layer: message <-> bytes.
class FrameCodec {
 public:
  virtual ~FrameCodec() = default;
  /// The bytes of one frame. Precondition: payload length fits the type (else throws std::invalid_argument).
  virtual std::vector<std::uint8_t> encode(const Message& m) const = 0;
  /// Appends received bytes to the decoder's buffer.
  virtual void feed(std::span<const std::uint8_t> bytes) = 0;
  /// The next decoded frame or decoding error, or empty when more bytes are needed.
  virtual std::optional<DecodeEvent> poll() = 0;
  /// Drops buffered bytes (after a timeout); returns a `truncated` error if some were pending.
  virtual std::optional<DecodeError> reset() = 0;
};

/// The framing the project implements (docs/aesop-protocol.md):
/// 0xA5 0x5A | type | seq | len | payload[len] | crc16 hi | crc16 lo,
/// CRC-16/CCITT-FALSE over type, seq, len and payload.
class AesopCodec final : public FrameCodec {
 public:
  static constexpr std::uint8_t sync0 = 0xA5, sync1 = 0x5A;
  static constexpr std::size_t header_size = 5;  ///< sync0 sync1 type seq len
  static constexpr std::size_t crc_size = 2;
  static constexpr std::size_t max_payload = 64;

  std::vector<std::uint8_t> encode(const Message& m) const override;
  void feed(std::span<const std::uint8_t> bytes) override;
  std::optional<DecodeEvent> poll() override;
  std::optional<DecodeError> reset() override;

 private:
  std::deque<std::uint8_t> buf_;
  std::size_t consumed_ = 0;  ///< stream offset of buf_[0]
  DecodeError drop(std::size_t n, DecodeErrorKind kind, std::string reason);
};

/// CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final xor).
std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes);

/// Decodes exactly one complete frame from `bytes` (no leading garbage, no trailing bytes).
DecodeEvent decode_frame(std::span<const std::uint8_t> bytes);

/// The 7 joint values: q[0] prismatic in mm, q[1..6] revolute in radians.
using JointValues = std::array<double, 7>;

/// Wire units: joint 1 in micrometres, joints 2..7 in micro-degrees, as int32 little-endian.
std::vector<std::uint8_t> encode_joints_payload(const JointValues& q);
/// Joint values from a `joints` payload; empty if the payload is not 28 bytes.
std::optional<JointValues> decode_joints_payload(std::span<const std::uint8_t> payload);

/// The simulator's world: hand_T_camera then base_T_target, each as quaternion w x y z and
/// translation x y z (mm).
using WorldValues = std::array<double, 14>;
/// Wire units: quaternion components times 1e9, translations in micrometres, as int32
/// little-endian (56 bytes). Throws std::invalid_argument for values outside the wire range.
std::vector<std::uint8_t> encode_world_payload(const WorldValues& w);
/// World values from a `sim_world_data` payload; empty if the payload is not 56 bytes.
std::optional<WorldValues> decode_world_payload(std::span<const std::uint8_t> payload);

/// Robot state reported by `status`.
enum class RobotState : std::uint8_t { ready = 0, moving = 1, fault = 2 };
/// Error codes of `error` replies and of the status' error byte.
enum class RobotError : std::uint8_t {
  none = 0,
  unknown_command = 1,
  bad_frame = 2,
  busy = 3,
  joint_limit = 4,
  hardware = 5,
};
std::string_view to_string(RobotError e);

}  // namespace hec::hw
