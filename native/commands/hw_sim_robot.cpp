// `hec sim-robot --link PATH`: a simulated AESOP 3000 answering the robot protocol
// (docs/aesop-protocol.md) on a pseudo-terminal, PATH being a symlink to its slave side.
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fmt/core.h>
#include <memory>
#include <string>

#include "commands.hpp"
#include "hw/robot/sim_server.hpp"
#include "sim_remount.hpp"

namespace hec::cli {
namespace {

namespace fs = std::filesystem;
std::atomic<bool> stop_requested{false};
extern "C" void on_stop_signal(int) { stop_requested.store(true); }

struct SimRobotArgs {
  std::string link;
  hw::SimRobotOptions o;
  std::string remount;  ///< ROT_DEG,LENGTH
  int cols = 9, rows = 6;
  double square = 10;
};

void run(const SimRobotArgs& a) {
  std::error_code ec;
  if (fs::is_symlink(a.link, ec)) {
    fs::remove(a.link, ec);
  } else if (fs::exists(a.link, ec)) {
    throw Failure(exit_usage, fmt::format("--link {}: exists and is not a symlink; not replacing it", a.link));
  }
  hw::SimRobotOptions o = a.o;
  apply_remount(a.remount, o);
  // The target point the simulated endoscope looks at: the board's centre.
  o.board_centre_x = 0.5 * (a.cols - 1) * a.square;
  o.board_centre_y = 0.5 * (a.rows - 1) * a.square;
  hw::SimRobot robot(o);
  hw::PtyPair pty = hw::open_pty();
  // Keep the slave open ourselves, so that clients may come and go without a hang-up.
  hw::SerialPort keep = hw::SerialPort::open(pty.slave_path);
  fs::create_symlink(pty.slave_path, a.link, ec);
  if (ec) throw Failure(exit_io, fmt::format("--link {}: cannot create the symlink: {}", a.link, ec.message()));
  struct sigaction sa{};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  fmt::print(stderr, "hec sim-robot: {} -> {} (seed {}, {} path poses, {} s each, {} out of reach)\n", a.link,
             pty.slave_path, a.o.seed, a.o.path_frames, a.o.period, robot.unreachable_poses());
  hw::serve_sim_robot(pty.master, robot, stop_requested, std::chrono::steady_clock::now());
  fs::remove(a.link, ec);
  fmt::print(stderr, "hec sim-robot: stopped\n");
}

}  // namespace

void add_sim_robot_command(CLI::App& app) {
  auto args = std::make_shared<SimRobotArgs>();
  hw::SimRobotOptions& o = args->o;
  auto* c = app.add_subcommand("sim-robot", "Simulated AESOP robot on a pseudo-terminal (ends on SIGINT/SIGTERM)");
  c->add_option("--link", args->link, "Symlink to create to the robot's serial device")->required();
  c->add_option("--seed", o.seed, "Random seed of the path and the noise")->capture_default_str();
  c->add_option("--path-frames", o.path_frames, "Poses along the simulated path")
      ->check(CLI::Range(8, 100000))
      ->capture_default_str();
  c->add_option("--period", o.period, "Seconds per path pose")->check(CLI::Range(0.001, 100.0))->capture_default_str();
  c->add_option("--joint-noise-mm", o.joint_noise_mm, "Std dev of joint 1 [mm]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--joint-noise-deg", o.joint_noise_deg, "Std dev of joints 2-7 [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--spike-fraction", o.spike_fraction, "Fraction of path poses with a spike")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--spike-deg", o.spike_deg, "Spike on joints 2-4 [deg]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--spike-mm", o.spike_mm, "Spike on joint 1 [mm]")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--joint-speed", o.joint_speed_deg, "Speed of commanded motions, revolute joints [deg/s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--slide-speed", o.slide_speed_mm, "Speed of commanded motions, joint 1 [mm/s]")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--remount", args->remount,
                "The camera head re-mounted: hand_T_camera turned by ROT_DEG about a random axis and moved by LENGTH "
                "(mm) in a random direction (from --seed)")
      ->type_name("ROT_DEG,LENGTH");
  c->add_option("--cols", args->cols, "Board the simulated camera looks at: inner corners per row")
      ->check(CLI::Range(2, 100))
      ->capture_default_str();
  c->add_option("--rows", args->rows, "... inner corners per column")->check(CLI::Range(2, 100))->capture_default_str();
  c->add_option("--square", args->square, "... square [mm]")->check(CLI::PositiveNumber)->capture_default_str();
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
