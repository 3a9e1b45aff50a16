#include "hw/protocol/aesop_codec.hpp"

#include <cmath>
#include <fmt/core.h>
#include <numbers>
#include <stdexcept>

namespace hec::hw {

bool is_known_type(std::uint8_t type) {
  switch (type) {
    case 0x01:
    case 0x02:
    case 0x03:
    case 0x04:
    case 0x10:
    case 0x11:
    case 0x81:
    case 0x82:
    case 0x83:
    case 0x84:
    case 0x90:
    case 0x91:
    case 0xFF:
      return true;
    default:
      return false;
  }
}

std::string_view to_string(MessageType t) {
  switch (t) {
    case MessageType::ping:
      return "ping";
    case MessageType::read_joints:
      return "read_joints";
    case MessageType::read_status:
      return "read_status";
    case MessageType::sim_truth:
      return "sim_truth";
    case MessageType::sim_truth_joints:
      return "sim_truth_joints";
    case MessageType::move_joints:
      return "move_joints";
    case MessageType::move_accepted:
      return "move_accepted";
    case MessageType::sim_world:
      return "sim_world";
    case MessageType::sim_world_data:
      return "sim_world_data";
    case MessageType::pong:
      return "pong";
    case MessageType::joints:
      return "joints";
    case MessageType::status:
      return "status";
    case MessageType::error:
      return "error";
  }
  return "unknown";
}

std::size_t payload_length(MessageType t) {
  switch (t) {
    case MessageType::joints:
      return 28;
    case MessageType::sim_truth_joints:
      return 28;
    case MessageType::move_joints:
      return 28;
    case MessageType::sim_world_data:
      return 56;
    case MessageType::status:
      return 2;
    case MessageType::error:
      return 2;
    default:
      return 0;
  }
}

std::string_view to_string(DecodeErrorKind k) {
  switch (k) {
    case DecodeErrorKind::garbage:
      return "garbage";
    case DecodeErrorKind::bad_length:
      return "bad length";
    case DecodeErrorKind::unknown_type:
      return "unknown type";
    case DecodeErrorKind::payload_mismatch:
      return "payload length mismatch";
    case DecodeErrorKind::bad_checksum:
      return "bad checksum";
    case DecodeErrorKind::truncated:
      return "truncated";
    case DecodeErrorKind::trailing_bytes:
      return "trailing bytes";
  }
  return "unknown";
}

std::string_view to_string(RobotError e) {
  switch (e) {
    case RobotError::none:
      return "none";
    case RobotError::unknown_command:
      return "unknown command";
    case RobotError::bad_frame:
      return "bad frame";
    case RobotError::busy:
      return "busy";
    case RobotError::joint_limit:
      return "joint limit";
    case RobotError::hardware:
      return "hardware fault";
  }
  return "unknown error code";
}

std::uint16_t crc16_ccitt(std::span<const std::uint8_t> bytes) {
  std::uint16_t crc = 0xFFFF;
  for (std::uint8_t b : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (static_cast<unsigned>(b) << 8));
    for (int i = 0; i < 8; ++i) {
      crc = (crc & 0x8000) ? static_cast<std::uint16_t>((crc << 1) ^ 0x1021) : static_cast<std::uint16_t>(crc << 1);
    }
  }
  return crc;
}

std::vector<std::uint8_t> AesopCodec::encode(const Message& m) const {
  if (m.payload.size() != payload_length(m.type)) {
    throw std::invalid_argument(fmt::format("message {} needs a payload of {} bytes, got {}", to_string(m.type),
                                            payload_length(m.type), m.payload.size()));
  }
  std::vector<std::uint8_t> out = {sync0, sync1, static_cast<std::uint8_t>(m.type), m.seq,
                                   static_cast<std::uint8_t>(m.payload.size())};
  out.insert(out.end(), m.payload.begin(), m.payload.end());
  const std::uint16_t crc = crc16_ccitt(std::span(out).subspan(2));
  out.push_back(static_cast<std::uint8_t>(crc >> 8));
  out.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  return out;
}

void AesopCodec::feed(std::span<const std::uint8_t> bytes) { buf_.insert(buf_.end(), bytes.begin(), bytes.end()); }

DecodeError AesopCodec::drop(std::size_t n, DecodeErrorKind kind, std::string reason) {
  DecodeError e{kind, consumed_, n, std::move(reason)};
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(n));
  consumed_ += n;
  return e;
}

std::optional<DecodeEvent> AesopCodec::poll() {
  if (buf_.empty()) return std::nullopt;
  // Resynchronise: the frame must start with the sync pair.
  const bool sync_ok = buf_[0] == sync0 && (buf_.size() < 2 || buf_[1] == sync1);
  if (!sync_ok) {
    std::size_t i = 1;
    while (i < buf_.size() && !(buf_[i] == sync0 && (i + 1 >= buf_.size() || buf_[i + 1] == sync1))) ++i;
    return drop(i, DecodeErrorKind::garbage, fmt::format("skipped {} byte(s) before a sync pattern", i));
  }
  if (buf_.size() < header_size) return std::nullopt;
  const std::uint8_t type = buf_[2];
  const std::size_t len = buf_[4];
  // A rejected header drops only the sync pair, so a real frame inside the bad bytes is found.
  if (len > max_payload) {
    return drop(2, DecodeErrorKind::bad_length, fmt::format("length {} exceeds the maximum {}", len, max_payload));
  }
  if (!is_known_type(type)) {
    return drop(2, DecodeErrorKind::unknown_type, fmt::format("unknown message type 0x{:02X}", type));
  }
  const auto mt = static_cast<MessageType>(type);
  if (len != payload_length(mt)) {
    return drop(2, DecodeErrorKind::payload_mismatch,
                fmt::format("{} needs {} payload bytes, length byte says {}", to_string(mt), payload_length(mt), len));
  }
  const std::size_t total = header_size + len + crc_size;
  if (buf_.size() < total) return std::nullopt;
  std::vector<std::uint8_t> body(buf_.begin() + 2, buf_.begin() + static_cast<std::ptrdiff_t>(header_size + len));
  const std::uint16_t want = crc16_ccitt(body);
  const auto got = static_cast<std::uint16_t>((buf_[header_size + len] << 8) | buf_[header_size + len + 1]);
  if (want != got) {
    return drop(2, DecodeErrorKind::bad_checksum,
                fmt::format("checksum 0x{:04X} does not match the computed 0x{:04X}", got, want));
  }
  Message m{mt, buf_[3], std::vector<std::uint8_t>(body.begin() + 3, body.end())};
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(total));
  consumed_ += total;
  return m;
}

std::optional<DecodeError> AesopCodec::reset() {
  if (buf_.empty()) return std::nullopt;
  const std::size_t n = buf_.size();
  return drop(n, DecodeErrorKind::truncated, fmt::format("{} byte(s) of an incomplete frame dropped", n));
}

DecodeEvent decode_frame(std::span<const std::uint8_t> bytes) {
  AesopCodec codec;
  codec.feed(bytes);
  auto ev = codec.poll();
  if (!ev) {
    return DecodeError{DecodeErrorKind::truncated, 0, bytes.size(),
                       fmt::format("input of {} byte(s) ends inside a frame", bytes.size())};
  }
  if (std::holds_alternative<DecodeError>(*ev)) return *ev;
  const std::size_t used = AesopCodec::header_size + std::get<Message>(*ev).payload.size() + AesopCodec::crc_size;
  if (used != bytes.size()) {
    return DecodeError{DecodeErrorKind::trailing_bytes, used, bytes.size() - used,
                       fmt::format("{} byte(s) after the end of the frame", bytes.size() - used)};
  }
  return *ev;
}

namespace {
constexpr double um_per_mm = 1000.0;
constexpr double udeg_per_rad = 1e6 * 180.0 / std::numbers::pi;

void put_i32(std::vector<std::uint8_t>& out, std::int32_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>((u >> (8 * i)) & 0xFF));
}
std::int32_t get_i32(std::span<const std::uint8_t> p) {
  std::uint32_t u = 0;
  for (int i = 0; i < 4; ++i) u |= static_cast<std::uint32_t>(p[static_cast<std::size_t>(i)]) << (8 * i);
  return static_cast<std::int32_t>(u);
}
std::int32_t to_wire(double v) {
  const double r = std::round(v);
  if (!(r >= -2147483648.0 && r <= 2147483647.0)) throw std::invalid_argument("value out of the wire range");
  return static_cast<std::int32_t>(r);
}
constexpr double quat_scale = 1e9;
}  // namespace

std::vector<std::uint8_t> encode_world_payload(const WorldValues& w) {
  std::vector<std::uint8_t> out;
  out.reserve(56);
  for (std::size_t pose = 0; pose < 2; ++pose) {
    for (std::size_t i = 0; i < 4; ++i) put_i32(out, to_wire(w[7 * pose + i] * quat_scale));
    for (std::size_t i = 4; i < 7; ++i) put_i32(out, to_wire(w[7 * pose + i] * um_per_mm));
  }
  return out;
}

std::optional<WorldValues> decode_world_payload(std::span<const std::uint8_t> payload) {
  if (payload.size() != 56) return std::nullopt;
  WorldValues w{};
  for (std::size_t pose = 0; pose < 2; ++pose) {
    for (std::size_t i = 0; i < 4; ++i) w[7 * pose + i] = get_i32(payload.subspan(4 * (7 * pose + i), 4)) / quat_scale;
    for (std::size_t i = 4; i < 7; ++i) w[7 * pose + i] = get_i32(payload.subspan(4 * (7 * pose + i), 4)) / um_per_mm;
  }
  return w;
}

std::vector<std::uint8_t> encode_joints_payload(const JointValues& q) {
  std::vector<std::uint8_t> out;
  out.reserve(28);
  put_i32(out, to_wire(q[0] * um_per_mm));
  for (std::size_t i = 1; i < 7; ++i) put_i32(out, to_wire(q[i] * udeg_per_rad));
  return out;
}

std::optional<JointValues> decode_joints_payload(std::span<const std::uint8_t> payload) {
  if (payload.size() != 28) return std::nullopt;
  JointValues q{};
  q[0] = get_i32(payload.subspan(0, 4)) / um_per_mm;
  for (std::size_t i = 1; i < 7; ++i) q[i] = get_i32(payload.subspan(4 * i, 4)) / udeg_per_rad;
  return q;
}

}  // namespace hec::hw
