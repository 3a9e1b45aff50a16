// The POSIX serial port on a pseudo-terminal pair, and the robot client's timeouts, retries and
// resynchronisation against a scripted robot on the master side.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "hw/robot/robot_link.hpp"
#include "hw/serial/serial_port.hpp"

using namespace hec::hw;
using namespace std::chrono_literals;
using Bytes = std::vector<std::uint8_t>;

namespace {
Bytes read_exactly(SerialPort& p, std::size_t n, std::chrono::milliseconds timeout = 1000ms) {
  Bytes out;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    std::uint8_t buf[64];
    const std::size_t k = p.read_some(std::span(buf, std::min<std::size_t>(sizeof buf, n - out.size())), 50ms);
    out.insert(out.end(), buf, buf + k);
  }
  return out;
}

const JointValues joints = {100.0, 0.1, -0.2, 0.3, -0.4, 0.5, -0.6};

/// Decodes the requests arriving on `master` and hands each to `on_request` until `stop`.
void serve_requests(SerialPort& master, std::atomic<bool>& stop,
                    const std::function<void(const Message&)>& on_request) {
  AesopCodec codec;
  while (!stop) {
    std::uint8_t buf[256];
    std::size_t n = 0;
    try {
      n = master.read_some(buf, 20ms);
    } catch (const SerialError&) {
      std::this_thread::sleep_for(5ms);  // slave not opened yet or closed: keep waiting
      continue;
    }
    codec.feed(std::span(buf, n));
    while (auto ev = codec.poll())
      if (const auto* m = std::get_if<Message>(&*ev)) on_request(*m);
  }
}

/// A robot on the pty master that misbehaves on purpose: `mode` picks the fault for the first request.
void scripted_robot(SerialPort& master, std::atomic<bool>& stop, int mode) {
  AesopCodec codec;
  int requests = 0;
  serve_requests(master, stop, [&](const Message& m) {
    ++requests;
    Bytes reply = codec.encode(robot_reply(m, RobotBackend{[] { return joints; }, {}, {}, {}, {}}));
    if (requests == 1 && mode == 1) return;                                                 // no reply: timeout
    if (requests == 1 && mode == 2) reply[8] ^= 0x10;                                       // checksum failure
    if (requests == 1 && mode == 3) reply.insert(reply.begin(), {0x00, 0x13, 0xA5, 0x37});  // garbage first
    if (mode == 4) return;                                                                  // never answers
    master.write_all(reply);
  });
}
}  // namespace

TEST_CASE("pty pair: bytes both ways, read timeout, flush") {
  PtyPair pty = open_pty();
  SerialPort slave = SerialPort::open(pty.slave_path, 115200);
  CHECK(slave.is_open());
  const Bytes hello = {0x00, 0x0A, 0x0D, 0x11, 0x13, 0xA5, 0x5A, 0xFF, 0x7F, 0x03, 0x04};  // raw: no translation
  slave.write_all(hello);
  CHECK(read_exactly(pty.master, hello.size()) == hello);
  pty.master.write_all(hello);
  CHECK(read_exactly(slave, hello.size()) == hello);
  std::uint8_t b[4];
  const auto t0 = std::chrono::steady_clock::now();
  CHECK(slave.read_some(b, 50ms) == 0);  // nothing to read: returns after the timeout
  CHECK(std::chrono::steady_clock::now() - t0 >= 40ms);
  pty.master.write_all(hello);
  std::this_thread::sleep_for(20ms);
  slave.flush();
  CHECK(slave.read_some(b, 20ms) == 0);
}

TEST_CASE("serial port errors name the device") {
  try {
    (void)SerialPort::open("/dev/does-not-exist-hec");
    FAIL("expected a SerialError");
  } catch (const SerialError& e) {
    CHECK(std::string(e.what()).find("/dev/does-not-exist-hec") != std::string::npos);
  }
  CHECK_THROWS_AS((void)SerialPort::open("/dev/null", 12345), std::invalid_argument);
}

TEST_CASE("a vanished device is an error, not a hang") {
  PtyPair pty = open_pty();
  SerialPort slave = SerialPort::open(pty.slave_path);
  pty.master.close();
  std::uint8_t b[4];
  CHECK_THROWS_AS((void)slave.read_some(b, 200ms), SerialError);
}

TEST_CASE("robot client: joints through timeouts, checksum failures and garbage") {
  for (int mode : {0, 1, 2, 3}) {
    CAPTURE(mode);
    PtyPair pty = open_pty();
    SerialPort slave = SerialPort::open(pty.slave_path);
    std::atomic<bool> stop = false;
    std::thread robot(scripted_robot, std::ref(pty.master), std::ref(stop), mode);
    AesopLink client(slave, LinkOptions{100ms, 4});
    const JointValues q = client.read_joints();
    for (std::size_t i = 0; i < 7; ++i) CHECK(q[i] == doctest::Approx(joints[i]).epsilon(1e-6));
    if (mode == 1 || mode == 2) CHECK(client.retries() >= 1);
    if (mode == 2 || mode == 3) CHECK(client.rejected_frames() >= 1);
    const auto [state, err] = client.read_status();
    CHECK(state == RobotState::ready);
    CHECK(err == RobotError::none);
    stop = true;
    robot.join();
  }
}

TEST_CASE("robot client: a silent robot gives a LinkError after the retries") {
  PtyPair pty = open_pty();
  SerialPort slave = SerialPort::open(pty.slave_path);
  std::atomic<bool> stop = false;
  std::thread robot(scripted_robot, std::ref(pty.master), std::ref(stop), 4);
  AesopLink client(slave, LinkOptions{50ms, 3});
  CHECK_THROWS_AS((void)client.read_joints(), LinkError);
  CHECK(client.retries() == 2);
  stop = true;
  robot.join();
}

namespace {
/// A codec that checks nothing: whatever follows the sync pair and a type byte is a message,
/// however long. What a careless codec for another robot might do.
class PermissiveCodec final : public FrameCodec {
 public:
  std::vector<std::uint8_t> encode(const Message& m) const override { return AesopCodec().encode(m); }
  void feed(std::span<const std::uint8_t> bytes) override { buf_.insert(buf_.end(), bytes.begin(), bytes.end()); }
  std::optional<DecodeEvent> poll() override {
    // "Decode" frames of [type, seq, n, n bytes], no sync, no CRC.
    if (buf_.size() < 3 || buf_.size() < 3 + std::size_t(buf_[2])) return std::nullopt;
    Message m{static_cast<MessageType>(buf_[0]), buf_[1], Bytes(buf_.begin() + 3, buf_.begin() + 3 + buf_[2])};
    buf_.erase(buf_.begin(), buf_.begin() + 3 + buf_[2]);
    return m;
  }
  std::optional<DecodeError> reset() override {
    buf_.clear();
    return std::nullopt;
  }

 private:
  Bytes buf_;
};

/// Answers every request on `master` with `reply(seq)` in the permissive framing.
void raw_robot(SerialPort& master, std::atomic<bool>& stop, std::function<Bytes(std::uint8_t seq)> reply) {
  serve_requests(master, stop, [&](const Message& m) { master.write_all(reply(m.seq)); });
}
}  // namespace

TEST_CASE("the AESOP link checks every reply itself: a codec that checks less cannot pass a bad one through") {
  // Replies of the right type with the wrong payload length, an error without a code, a status
  // with an unknown state: each is refused (LinkError after the retries), never read past its end.
  const std::vector<std::pair<std::string, std::function<Bytes(std::uint8_t)>>> bad = {
      {"short joints", [](std::uint8_t seq) { return Bytes{0x82, seq, 3, 1, 2, 3}; }},
      {"error without code", [](std::uint8_t seq) { return Bytes{0xFF, seq, 0}; }},
      {"empty status", [](std::uint8_t seq) { return Bytes{0x83, seq, 0}; }},
      {"unknown state", [](std::uint8_t seq) { return Bytes{0x83, seq, 2, 9, 0}; }},
      {"short world", [](std::uint8_t seq) { return Bytes{0x91, seq, 1, 0}; }},
  };
  for (const auto& [name, reply] : bad) {
    CAPTURE(name);
    PtyPair pty = open_pty();
    SerialPort slave = SerialPort::open(pty.slave_path);
    std::atomic<bool> stop = false;
    std::thread robot(raw_robot, std::ref(pty.master), std::ref(stop), reply);
    AesopLink link(slave, LinkOptions{40ms, 2}, std::make_unique<PermissiveCodec>());
    if (name == "short world") {
      CHECK_THROWS_AS((void)link.read_sim_world(), LinkError);
    } else if (name == "short joints" || name == "error without code") {
      CHECK_THROWS_AS((void)link.read_joints(), LinkError);
    } else {
      CHECK_THROWS_AS((void)link.read_status(), LinkError);
    }
    stop = true;
    robot.join();
  }
}

TEST_CASE("motion commands and the simulator's world over the link; a robot without them refuses") {
  PtyPair pty = open_pty();
  SerialPort slave = SerialPort::open(pty.slave_path);
  std::atomic<bool> stop = false;
  JointValues commanded{};
  const WorldValues world{1, 0, 0, 0, 1, 2, 300, 0, 1, 0, 0, 500, -20, 10};
  auto serve = [&](bool simulator) {
    AesopCodec codec;
    serve_requests(pty.master, stop, [&](const Message& m) {
      RobotBackend b{[] { return joints; }, {}, {}, {}, {}};
      if (simulator) {
        b.world = [&] { return std::optional<WorldValues>(world); };
        b.move = [&](const JointValues& q) {
          if (q[0] > 381) return RobotError::joint_limit;
          commanded = q;
          return RobotError::none;
        };
      }
      pty.master.write_all(codec.encode(robot_reply(m, b)));
    });
  };
  for (bool simulator : {true, false}) {
    CAPTURE(simulator);
    stop = false;
    std::thread robot(serve, simulator);
    AesopLink link(slave, LinkOptions{100ms, 3});
    const JointValues target{50, 0.1, -0.1, 0.2, 0, 0.3, 0};
    if (simulator) {
      link.move_to(target);
      for (std::size_t i = 0; i < 7; ++i) CHECK(commanded[i] == doctest::Approx(target[i]).epsilon(1e-6));
      JointValues too_far = target;
      too_far[0] = 500;
      CHECK_THROWS_WITH_AS(link.move_to(too_far), doctest::Contains("joint limit"), LinkError);
      const SimWorld w = link.read_sim_world();
      CHECK(w.hand_T_camera(2, 3) == doctest::Approx(300));
      CHECK(w.base_T_target(0, 0) == doctest::Approx(1));
      CHECK(w.base_T_target(1, 1) == doctest::Approx(-1));  // 180 deg about x
      CHECK(w.base_T_target(0, 3) == doctest::Approx(500));
    } else {
      CHECK_THROWS_WITH_AS(link.move_to(target), doctest::Contains("unknown command"), LinkError);
      CHECK_THROWS_WITH_AS((void)link.read_sim_world(), doctest::Contains("unknown command"), LinkError);
    }
    stop = true;
    robot.join();
  }
}
