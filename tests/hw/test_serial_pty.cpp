// The POSIX serial port on a pseudo-terminal pair, and the robot client's timeouts, retries and
// resynchronisation against a scripted robot on the master side.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <thread>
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

/// A robot on the pty master that misbehaves on purpose: `mode` picks the fault for the first request.
void scripted_robot(SerialPort& master, std::atomic<bool>& stop, int mode) {
  AesopCodec codec;
  int requests = 0;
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
    while (auto ev = codec.poll()) {
      const auto* m = std::get_if<Message>(&*ev);
      if (!m) continue;
      ++requests;
      Bytes reply = codec.encode(robot_reply(*m, [] { return joints; }));
      if (requests == 1 && mode == 1) continue;                          // no reply: timeout
      if (requests == 1 && mode == 2) reply[8] ^= 0x10;                  // checksum failure
      if (requests == 1 && mode == 3) reply.insert(reply.begin(), {0x00, 0x13, 0xA5, 0x37});  // garbage first
      if (mode == 4) continue;                                           // never answers
      master.write_all(reply);
    }
  }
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
    RobotClient client(slave, LinkOptions{100ms, 4});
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
  RobotClient client(slave, LinkOptions{50ms, 3});
  CHECK_THROWS_AS((void)client.read_joints(), LinkError);
  CHECK(client.retries() == 2);
  stop = true;
  robot.join();
}
