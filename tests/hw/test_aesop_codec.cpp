// The AESOP link codec: round trips, a known CRC value, and every class of malformed frame.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "hw/protocol/aesop_codec.hpp"

using namespace hec::hw;
using Bytes = std::vector<std::uint8_t>;

namespace {
std::vector<DecodeEvent> decode_all(const Bytes& bytes, bool one_at_a_time = false) {
  AesopCodec c;
  std::vector<DecodeEvent> out;
  if (one_at_a_time) {
    for (std::uint8_t b : bytes) {
      c.feed(std::span(&b, 1));
      while (auto e = c.poll()) out.push_back(*e);
    }
  } else {
    c.feed(bytes);
    while (auto e = c.poll()) out.push_back(*e);
  }
  return out;
}
const Message* as_message(const DecodeEvent& e) { return std::get_if<Message>(&e); }
const DecodeError* as_error(const DecodeEvent& e) { return std::get_if<DecodeError>(&e); }

Message sample_joints(std::uint8_t seq) {
  return {MessageType::joints, seq, encode_joints_payload({123.456, 0.5, -1.0, 0.25, -2.0, 1.5, 3.0})};
}
}  // namespace

TEST_CASE("CRC-16/CCITT-FALSE check value") {
  const std::string s = "123456789";
  const Bytes b(s.begin(), s.end());
  CHECK(crc16_ccitt(b) == 0x29B1);  // the catalogued check value of CRC-16/CCITT-FALSE
}

TEST_CASE("frame layout of a read_joints request") {
  AesopCodec c;
  const Bytes f = c.encode({MessageType::read_joints, 7, {}});
  REQUIRE(f.size() == 7);
  CHECK(f[0] == 0xA5);
  CHECK(f[1] == 0x5A);
  CHECK(f[2] == 0x02);
  CHECK(f[3] == 7);
  CHECK(f[4] == 0);
  const std::uint16_t crc = crc16_ccitt(Bytes{0x02, 7, 0});
  CHECK(f[5] == (crc >> 8));
  CHECK(f[6] == (crc & 0xFF));
}

TEST_CASE("round trip of every message type, whole and byte by byte") {
  AesopCodec c;
  std::vector<Message> msgs = {
      {MessageType::ping, 0, {}},
      {MessageType::read_joints, 1, {}},
      {MessageType::read_status, 255, {}},
      {MessageType::pong, 3, {}},
      sample_joints(4),
      {MessageType::status, 5, {1, 0}},
      {MessageType::error, 6, {3, 0x02}},
      {MessageType::move_joints, 7, encode_joints_payload({10, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6})},
      {MessageType::move_accepted, 8, {}},
      {MessageType::sim_world, 9, {}},
      {MessageType::sim_world_data, 10, encode_world_payload({1, 0, 0, 0, 1, 2, 3, 0.5, 0.5, 0.5, 0.5, -4, 5, -6})},
  };
  Bytes stream;
  for (const auto& m : msgs) {
    const Bytes f = c.encode(m);
    const DecodeEvent e = decode_frame(f);
    REQUIRE(as_message(e) != nullptr);
    CHECK(*as_message(e) == m);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  for (bool bytewise : {false, true}) {
    const auto events = decode_all(stream, bytewise);
    REQUIRE(events.size() == msgs.size());
    for (std::size_t i = 0; i < msgs.size(); ++i) {
      REQUIRE(as_message(events[i]) != nullptr);
      CHECK(*as_message(events[i]) == msgs[i]);
    }
  }
}

TEST_CASE("joint payload round trip within the wire resolution") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> mm(0, 381), rad(-3.14, 3.14);
  for (int k = 0; k < 200; ++k) {
    JointValues q{mm(rng), rad(rng), rad(rng), rad(rng), rad(rng), rad(rng), rad(rng)};
    const auto back = decode_joints_payload(encode_joints_payload(q));
    REQUIRE(back);
    CHECK(std::abs((*back)[0] - q[0]) <= 0.5e-3 + 1e-12);  // 1 um steps
    for (std::size_t i = 1; i < 7; ++i) CHECK(std::abs((*back)[i] - q[i]) <= 0.5e-6 * 3.14159265 / 180 + 1e-15);
  }
  CHECK_FALSE(decode_joints_payload(Bytes(27, 0)));
  CHECK_FALSE(decode_joints_payload(Bytes(29, 0)));
  CHECK_THROWS_AS(encode_joints_payload({1e12, 0, 0, 0, 0, 0, 0}), std::invalid_argument);
}

TEST_CASE("world payload round trip within the wire resolution, and its range") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1, 1), mm(-2000, 2000);
  for (int k = 0; k < 100; ++k) {
    WorldValues w{};
    for (std::size_t pose = 0; pose < 2; ++pose) {
      for (std::size_t i = 0; i < 4; ++i) w[7 * pose + i] = unit(rng);
      for (std::size_t i = 4; i < 7; ++i) w[7 * pose + i] = mm(rng);
    }
    const auto back = decode_world_payload(encode_world_payload(w));
    REQUIRE(back);
    for (std::size_t i = 0; i < 14; ++i) CHECK(std::abs((*back)[i] - w[i]) <= (i % 7 < 4 ? 0.5e-9 : 0.5e-3) + 1e-12);
  }
  CHECK_FALSE(decode_world_payload(Bytes(55, 0)));
  WorldValues far{};
  far[4] = 3e6;  // 3 km: beyond the int32 micrometres
  CHECK_THROWS_AS(encode_world_payload(far), std::invalid_argument);
}

TEST_CASE("encode rejects a payload that does not fit the type") {
  AesopCodec c;
  CHECK_THROWS_AS(c.encode({MessageType::read_joints, 0, {1}}), std::invalid_argument);
  CHECK_THROWS_AS(c.encode({MessageType::joints, 0, Bytes(27, 0)}), std::invalid_argument);
}

TEST_CASE("malformed frames: each class is rejected with its reason") {
  AesopCodec c;
  const Bytes good = c.encode(sample_joints(9));

  SUBCASE("garbage before a frame is skipped, then the frame decodes") {
    Bytes b = {0x00, 0xA5, 0x11, 0x5A, 0xFF};
    b.insert(b.end(), good.begin(), good.end());
    const auto ev = decode_all(b);
    REQUIRE(ev.size() == 2);
    REQUIRE(as_error(ev[0]));
    CHECK(as_error(ev[0])->kind == DecodeErrorKind::garbage);
    CHECK(as_error(ev[0])->offset == 0);
    CHECK(as_error(ev[0])->bytes == 5);
    CHECK_FALSE(as_error(ev[0])->reason.empty());
    REQUIRE(as_message(ev[1]));
    CHECK(*as_message(ev[1]) == sample_joints(9));
    CHECK(as_error(decode_frame(b))->kind == DecodeErrorKind::garbage);
  }
  SUBCASE("length byte beyond the maximum") {
    Bytes b = good;
    b[4] = 200;
    const auto e = decode_frame(b);
    REQUIRE(as_error(e));
    CHECK(as_error(e)->kind == DecodeErrorKind::bad_length);
    CHECK(as_error(e)->reason.find("200") != std::string::npos);
  }
  SUBCASE("unknown type") {
    Bytes b = good;
    b[2] = 0x42;
    const auto e = decode_frame(b);
    REQUIRE(as_error(e));
    CHECK(as_error(e)->kind == DecodeErrorKind::unknown_type);
    CHECK(as_error(e)->reason.find("0x42") != std::string::npos);
  }
  SUBCASE("payload length does not match the type") {
    Bytes b = good;
    b[4] = 27;
    const auto e = decode_frame(b);
    REQUIRE(as_error(e));
    CHECK(as_error(e)->kind == DecodeErrorKind::payload_mismatch);
  }
  SUBCASE("checksum: every single-bit flip of the body or CRC is caught") {
    for (std::size_t i = 2; i < good.size(); ++i) {
      for (int bit = 0; bit < 8; ++bit) {
        Bytes b = good;
        b[i] = static_cast<std::uint8_t>(b[i] ^ (1u << bit));
        const auto e = decode_frame(b);
        REQUIRE_MESSAGE(as_error(e), "byte " << i << " bit " << bit);
      }
    }
    Bytes b = good;
    b[10] ^= 0x01;  // inside the payload: only the checksum can notice
    CHECK(as_error(decode_frame(b))->kind == DecodeErrorKind::bad_checksum);
  }
  SUBCASE("truncated: every proper prefix") {
    for (std::size_t n = 0; n < good.size(); ++n) {
      const auto e = decode_frame(std::span(good.data(), n));
      REQUIRE(as_error(e));
      CHECK(as_error(e)->kind == DecodeErrorKind::truncated);
    }
    AesopCodec s;
    s.feed(std::span(good.data(), 10));
    CHECK_FALSE(s.poll());
    const auto r = s.reset();
    REQUIRE(r);
    CHECK(r->kind == DecodeErrorKind::truncated);
    CHECK(r->bytes == 10);
    s.feed(good);
    const auto m = s.poll();
    REQUIRE((m && as_message(*m)));
  }
  SUBCASE("trailing bytes after a complete frame") {
    Bytes b = good;
    b.push_back(0);
    const auto e = decode_frame(b);
    REQUIRE(as_error(e));
    CHECK(as_error(e)->kind == DecodeErrorKind::trailing_bytes);
    CHECK(as_error(e)->offset == good.size());
  }
}

TEST_CASE("resynchronisation: a good frame right after a corrupted one is found") {
  AesopCodec c;
  const Bytes a = c.encode(sample_joints(1));
  const Bytes b = c.encode({MessageType::status, 2, {0, 0}});
  Bytes s = a;
  s[12] ^= 0x80;  // corrupt the first frame's payload
  s.insert(s.end(), b.begin(), b.end());
  for (bool bytewise : {false, true}) {
    const auto ev = decode_all(s, bytewise);
    REQUIRE(ev.size() >= 2);
    CHECK(as_error(ev.front())->kind == DecodeErrorKind::bad_checksum);
    REQUIRE(as_message(ev.back()));
    CHECK(*as_message(ev.back()) == Message{MessageType::status, 2, {0, 0}});
    for (std::size_t i = 0; i + 1 < ev.size(); ++i) CHECK(as_error(ev[i]));
  }
}

TEST_CASE("fuzz: random bytes and corrupted streams never crash nor forge a frame") {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> byte(0, 255), len(0, 200);
  AesopCodec enc;
  for (int k = 0; k < 3000; ++k) {
    Bytes b(static_cast<std::size_t>(len(rng)));
    for (auto& x : b) x = static_cast<std::uint8_t>(byte(rng));
    if (k % 3 == 0 && b.size() > 2) {
      b[0] = 0xA5;
      b[1] = 0x5A;
    }
    std::size_t accounted = 0;
    AesopCodec c;
    c.feed(b);
    while (auto e = c.poll()) {
      if (auto* m = as_message(*e)) {
        // Anything decoded must re-encode to exactly the bytes it came from.
        const Bytes f = enc.encode(*m);
        REQUIRE(std::search(b.begin(), b.end(), f.begin(), f.end()) != b.end());
        accounted += f.size();
      } else {
        accounted += as_error(*e)->bytes;
      }
    }
    if (auto r = c.reset()) accounted += r->bytes;
    CHECK(accounted == b.size());  // every byte is either in a frame or reported
    (void)decode_frame(b);
  }
  // A stream of valid frames with one bit flipped somewhere: only original frames come out.
  Bytes stream;
  std::vector<Message> sent;
  for (std::uint8_t i = 0; i < 20; ++i) {
    sent.push_back(sample_joints(i));
    const Bytes f = enc.encode(sent.back());
    stream.insert(stream.end(), f.begin(), f.end());
  }
  std::uniform_int_distribution<std::size_t> pos(0, stream.size() - 1);
  for (int k = 0; k < 500; ++k) {
    Bytes s = stream;
    s[pos(rng)] ^= static_cast<std::uint8_t>(1u << (k % 8));
    int good = 0;
    for (const auto& e : decode_all(s, k % 2 == 0)) {
      if (auto* m = as_message(e)) {
        REQUIRE(m->seq < sent.size());
        CHECK(*m == sent[m->seq]);
        ++good;
      }
    }
    CHECK(good >= 19);
  }
}
