// Fault injection on the serial line: `hec record --robot <pty> --camera sim` against a fake
// AESOP robot on a pseudo-terminal that misbehaves on purpose (garbage bytes, wrong checksums,
// truncated frames, stalls, a device that vanishes, a robot that answers too slowly). Transient
// faults are absorbed by the client's retries; persistent ones stop the recorder after a bounded
// number of attempts with a message naming the device and reason and exit 4 (docs/cli.md), and
// every finished frame stays in a valid session file that a resumed recording completes.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fmt/core.h>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "hw/process.hpp"
#include "hw/protocol/aesop_codec.hpp"
#include "hw/robot/robot_link.hpp"
#include "hw/robot/sim_robot.hpp"
#include "hw/serial/serial_port.hpp"
#include "support/files.hpp"
import hec.session;

namespace fs = std::filesystem;
namespace hw = hec::hw;

namespace {
const std::string hec_bin = std::string(HEC_BINARY_DIR) + "/bin/hec";
constexpr std::uint64_t seed = 3;
constexpr int attempts = 3;
constexpr int timeout_ms = 60;
constexpr int requests_per_frame = 3;  // read_joints, read_sim_truth (camera), read_joints
constexpr int startup_requests = 1;    // sim_world: the synthetic camera's world
// The fake robot's time per request: a frame (three requests) spans 1.25 path poses of 0.04 s.
constexpr double seconds_per_request = 0.05 / requests_per_frame;

/// What the fake robot does wrong, starting with request number `from` (0-based).
enum class Fault {
  none,
  garbage,          ///< random bytes (with stray sync bytes) around every reply
  flaky_checksum,   ///< every second reply has a wrong CRC
  flaky_truncated,  ///< every third reply stops half-way
  bad_checksum,     ///< every reply has a wrong CRC
  stall,            ///< reads requests, never answers again
  vanish,           ///< closes the device
  slow,             ///< answers every request, but after 3 reply timeouts
  slightly_slow,    ///< answers every request after a quarter of a reply timeout
};

class FakeRobot {
 public:
  /// `clock_start`: the robot's time at start, seconds along its path (a robot that takes over a
  /// recording carries on from elsewhere on the path instead of repeating the first poses).
  FakeRobot(Fault fault, int from, double clock_start = 1.0)
      : fault_(fault), from_(from), clock_start_(clock_start), pty_(hw::open_pty()), robot_(options()) {
    thread_ = std::thread([this] { serve(); });
  }
  ~FakeRobot() {
    stop_ = true;
    thread_.join();
  }
  FakeRobot(const FakeRobot&) = delete;
  FakeRobot& operator=(const FakeRobot&) = delete;

  const std::string& path() const { return pty_.slave_path; }
  int requests() const { return requests_; }
  static hw::SimRobotOptions options() {
    hw::SimRobotOptions o;
    o.seed = seed;
    o.period = 0.04;  // fast enough that a few frames recorded back to back span real rotations
    // No pose spikes: the link's faults are the subject here, and with spikes whether a session
    // of a few frames calibrates would hinge on which frames they hit.
    o.spike_fraction = 0;
    return o;
  }

 private:
  void serve() {
    hw::AesopCodec codec;
    std::mt19937 rng(7);
    while (!stop_) {
      std::array<std::uint8_t, 256> buf{};
      std::size_t n = 0;
      try {
        n = pty_.master.read_some(buf, std::chrono::milliseconds(20));
      } catch (const hw::SerialError&) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));  // no client yet, or it left
        continue;
      }
      codec.feed(std::span(buf.data(), n));
      while (auto ev = codec.poll()) {
        const auto* m = std::get_if<hw::Message>(&*ev);
        if (!m) continue;
        const int k = requests_++;
        // The robot's clock advances per request, not with the wall clock: which poses a session
        // holds, and so whether it calibrates, must not depend on how fast this machine runs.
        const double t = clock_start_ + k * seconds_per_request;
        hw::RobotBackend backend;
        backend.joints = [&] { return robot_.measured_joints(t); };
        backend.truth = [&] { return robot_.true_joints(t); };
        backend.world = [&] { return std::optional<hw::WorldValues>(robot_.world()); };
        const hw::Message reply = hw::robot_reply(*m, backend);
        std::vector<std::uint8_t> bytes = codec.encode(reply);
        const bool faulty = k >= from_;
        if (faulty) {
          switch (fault_) {
            case Fault::none:
              break;
            case Fault::garbage: {
              std::vector<std::uint8_t> noisy;
              for (int i = 0; i < 9; ++i) noisy.push_back(static_cast<std::uint8_t>(rng()));
              noisy.push_back(hw::AesopCodec::sync0);  // a stray, unfinished sync pattern
              noisy.insert(noisy.end(), bytes.begin(), bytes.end());
              for (int i = 0; i < 5; ++i) noisy.push_back(static_cast<std::uint8_t>(rng()));
              noisy.push_back(hw::AesopCodec::sync0);
              noisy.push_back(hw::AesopCodec::sync1);  // a header that never completes
              bytes = noisy;
              break;
            }
            case Fault::flaky_checksum:
              if (k % 2 == 0) bytes.back() ^= 0x5A;
              break;
            case Fault::flaky_truncated:
              if (k % 3 == 0) bytes.resize(bytes.size() / 2);
              break;
            case Fault::bad_checksum:
              bytes.back() ^= 0x01;
              break;
            case Fault::stall:
              continue;
            case Fault::vanish:
              pty_.master.close();
              stop_ = true;
              return;
            case Fault::slow:
              std::this_thread::sleep_for(std::chrono::milliseconds(3 * timeout_ms));
              break;
            case Fault::slightly_slow:
              // A quarter, not half: on a loaded 2-core machine the scheduler alone can add tens
              // of milliseconds, and a reply that then misses the timeout is rightly retried.
              std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms / 4));
              break;
          }
        }
        try {
          pty_.master.write_all(bytes);
        } catch (const hw::SerialError&) {
          break;
        }
      }
    }
  }

  Fault fault_;
  int from_;
  double clock_start_;
  hw::PtyPair pty_;
  hw::SimRobot robot_;
  std::atomic<bool> stop_{false};
  std::atomic<int> requests_{0};
  std::thread thread_;
};

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(HEC_BINARY_DIR) / "test-reliability" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

using hec::testing::slurp;

struct Recording {
  int status = -1;
  std::string log;
};

/// Runs `hec record` against `robot` until the session holds `frames` frames (or it fails);
/// without the advice after every frame, which these faults do not touch (the guided case below
/// keeps it).
Recording record(const FakeRobot& robot, const fs::path& dir, int frames, const std::string& log_name) {
  const std::vector<std::string> cmd = {hec_bin,        "record",
                                        "--robot",      robot.path(),
                                        "--camera",     "sim",
                                        "--frames",     std::to_string(frames),
                                        "--interval",   "0",
                                        "--timeout-ms", std::to_string(timeout_ms),
                                        "--attempts",   std::to_string(attempts),
                                        "--seed",       std::to_string(seed),
                                        "--no-advice",  "-o",
                                        dir.string()};
  const fs::path log = dir / log_name;
  Recording r;
  r.status = hec::testing::wait_for(hec::testing::spawn(cmd, log.string()), std::chrono::seconds(600));
  r.log = slurp(log);
  return r;
}

/// The session file of `dir`, parsed by the library's reader (fails the test when invalid).
hec::Session session_in(const fs::path& dir) {
  const std::string text = slurp(dir / "session.json");
  try {
    return hec::parse_session(text);
  } catch (const hec::SessionError& e) {
    FAIL("session.json is not valid: ", e.what());
  }
  return {};
}

/// A persistent fault after `kept` frames: bounded retries, exit 4 with `reason`, the finished
/// frames in a valid session, and a resumed recording on a healthy robot completes it.
void check_persistent_fault(Fault fault, const std::string& name, const std::string& reason, bool counts_attempts,
                            bool counts_requests) {
  const int kept = 3, total = 7;
  const fs::path dir = fresh_dir(name);
  int requests = 0;
  Recording r;
  {
    FakeRobot robot(fault, startup_requests + kept * requests_per_frame);
    r = record(robot, dir, total, "first.log");
    requests = robot.requests();
  }
  INFO(r.log);
  CHECK(r.status == 4);
  CHECK(r.log.find("hec: robot link: ") != std::string::npos);
  CHECK(r.log.find(reason) != std::string::npos);
  CHECK(r.log.find(fmt::format("({} frames are saved in ", kept)) != std::string::npos);
  if (counts_attempts) {
    // The failed request was sent exactly `attempts` times, then the recorder gave up.
    CHECK(r.log.find(fmt::format("after {} attempts", attempts)) != std::string::npos);
    // A robot that is slow to answer may not have read the last attempt when the recorder quits.
    if (counts_requests) CHECK(requests == startup_requests + kept * requests_per_frame + attempts);
  }
  const hec::Session s = session_in(dir);
  REQUIRE(s.frames.size() == static_cast<std::size_t>(kept));
  for (const auto& f : s.frames) {
    CHECK(f.joints);
    REQUIRE(f.image);
    CHECK(fs::exists(dir / *f.image));
  }

  // Resume on a healthy robot: the first frames are untouched, the session completes, calibrates.
  Recording again;
  {
    FakeRobot healthy(Fault::none, 0, 1.5);  // (0.5 s on: new poses, the board still in view)
    again = record(healthy, dir, total, "second.log");
  }
  INFO(again.log);
  REQUIRE(again.status == 0);
  CHECK(again.log.find("resuming") != std::string::npos);
  const hec::Session done = session_in(dir);
  REQUIRE(done.frames.size() == static_cast<std::size_t>(total));
  for (int i = 0; i < kept; ++i) {
    CHECK(done.frames[i].index == s.frames[i].index);
    CHECK((done.frames[i].base_T_hand->t - s.frames[i].base_T_hand->t).norm() < 1e-9);
  }
  const std::string cmd = fmt::format("'{}' calibrate '{}' > '{}' 2>&1", hec_bin, (dir / "session.json").string(),
                                      (dir / "calibrate.log").string());
  CHECK_MESSAGE(std::system(cmd.c_str()) == 0, slurp(dir / "calibrate.log"));
}

/// A transient fault from the first request on: the recording completes, with retries if `retries`.
void check_transient_fault(Fault fault, const std::string& name, bool retries) {
  const int total = 5;
  const fs::path dir = fresh_dir(name);
  Recording r;
  {
    FakeRobot robot(fault, 0);
    r = record(robot, dir, total, "record.log");
  }
  INFO(r.log);
  REQUIRE(r.status == 0);
  CHECK(session_in(dir).frames.size() == static_cast<std::size_t>(total));
  CHECK((r.log.find("link retries 0,") == std::string::npos) == retries);
}
}  // namespace

TEST_CASE("garbage bytes around every reply are skipped without retries") {
  check_transient_fault(Fault::garbage, "garbage", false);
}

TEST_CASE("a wrong checksum on every second reply is retried and the recording completes") {
  check_transient_fault(Fault::flaky_checksum, "flaky-checksum", true);
}

TEST_CASE("a truncated frame on every third reply is retried and the recording completes") {
  check_transient_fault(Fault::flaky_truncated, "flaky-truncated", true);
}

TEST_CASE("a robot that answers within the timeout, if slowly, is recorded") {
  check_transient_fault(Fault::slightly_slow, "slightly-slow", false);
}

TEST_CASE("wrong checksums from then on: bounded retries, exit 4, frames kept, resumable") {
  check_persistent_fault(Fault::bad_checksum, "bad-checksum", "does not match the computed", true, true);
}

TEST_CASE("a robot that stops answering: bounded retries, exit 4, frames kept, resumable") {
  check_persistent_fault(Fault::stall, "stall", "timeout after 60 ms", true, true);
}

TEST_CASE("a robot that answers too slowly: bounded retries, exit 4, frames kept, resumable") {
  check_persistent_fault(Fault::slow, "slow", "no valid joints reply after 3 attempts", true, false);
}

TEST_CASE("the device vanishes mid-session: exit 4 at once, frames kept, resumable") {
  check_persistent_fault(Fault::vanish, "vanish", "vanished", false, false);
}

TEST_CASE("--guided against a robot that takes no motion commands: exit 4 naming the refusal, frames kept") {
  const fs::path dir = fresh_dir("no-motion");
  FakeRobot robot(Fault::none, 0);
  const std::vector<std::string> cmd = {hec_bin,    "record",    "--robot", robot.path(), "--camera",
                                        "sim",      "--frames",  "25",      "--interval", "0.05",
                                        "--guided", "--fulcrum", "none",    "-o",         dir.string()};
  const int status =
      hec::testing::wait_for(hec::testing::spawn(cmd, (dir / "record.log").string()), std::chrono::seconds(600));
  const std::string log = slurp(dir / "record.log");
  INFO(log);
  CHECK(status == 4);
  CHECK(log.find("robot refused move_joints: unknown command") != std::string::npos);
  const hec::Session s = session_in(dir);
  CHECK(s.frames.size() >= 3);
  CHECK(log.find(fmt::format("({} frames are saved in ", s.frames.size())) != std::string::npos);
}
