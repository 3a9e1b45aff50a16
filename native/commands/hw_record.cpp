// `hec record`: records a calibration session from the robot and a camera (or the simulator):
// joints read before and after each image and averaged, base_T_hand by the DH model, image
// saved as PNG, pattern detected, session rewritten atomically after every frame (resumable).
#include <opencv2/imgcodecs.hpp>
#include <nlohmann/json.hpp>
#include <Eigen/LU>
#include <atomic>
#include <chrono>
#include <fcntl.h>
#include <filesystem>
#include <fmt/core.h>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <unistd.h>

#include "commands.hpp"
#include "hw/capture/frame_source.hpp"
#include "hw/robot/robot_link.hpp"
#include "hw/robot/sim_server.hpp"
#include "hw_support.hpp"

namespace hec::cli {
namespace {

namespace fs = std::filesystem;

struct RecordArgs {
  std::string robot, camera = "sim", output, dh;
  bool simulate = false;
  int frames = 20, baud = 9600;
  double interval = 0.2;
  int cols = 9, rows = 6;
  double square = 10.0;
  hw::SimRobotOptions sim;
  int timeout_ms = 200, attempts = 5;
};

/// Writes the PNG to a temporary name, fsyncs it and renames it into place.
void save_png_atomic(const fs::path& path, const cv::Mat& img) {
  const fs::path tmp = path.parent_path() / ("." + path.filename().string() + ".tmp.png");
  if (!cv::imwrite(tmp.string(), img)) throw Failure(exit_io, fmt::format("{}: cannot write the image", tmp.string()));
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw Failure(exit_io, fmt::format("{}: cannot rename the image into place: {}", path.string(), ec.message()));
}

hw::JointValues average(const hw::JointValues& a, const hw::JointValues& b) {
  hw::JointValues q{};
  for (std::size_t i = 0; i < 7; ++i) q[i] = 0.5 * (a[i] + b[i]);
  return q;
}

void run(const RecordArgs& a) {
  if (a.simulate == !a.robot.empty()) throw Failure(exit_usage, "give exactly one of --robot PATH and --simulate");
  const fs::path dir = a.output;
  const fs::path session_path = dir / "session.json";
  std::error_code ec;
  fs::create_directories(dir / "frames", ec);
  if (ec) throw Failure(exit_io, fmt::format("{}: cannot create the folder: {}", (dir / "frames").string(), ec.message()));

  const bool sim_camera = a.simulate || a.camera == "sim";
  const hw::DhModel model = a.dh.empty() ? hw::default_aesop_model() : hw::load_dh_model(a.dh);

  // The session: resumed if it exists.
  Session s;
  double time_offset = 0;
  int next_index = 0;
  if (fs::exists(session_path, ec)) {
    s = load_session(session_path.string());
    for (const auto& f : s.frames) {
      next_index = std::max(next_index, f.index + 1);
      if (f.time) time_offset = std::max(time_offset, *f.time + a.interval);
    }
    fmt::print(stderr, "hec record: resuming {} with {} frames\n", session_path.string(), s.frames.size());
  } else {
    s.length_unit = "mm";
    s.setup = Setup::eye_in_hand;
    s.robot_model = a.simulate || sim_camera ? "AESOP 3000 (simulated)" : model.robot;
    s.target = TargetInfo{"chessboard", a.cols, a.rows, a.square};
    s.extra = nlohmann::ordered_json{{"joints_unit", "joint 1 mm, joints 2-7 rad"}}.dump();
  }
  if (static_cast<int>(s.frames.size()) >= a.frames) {
    fmt::print(stderr, "hec record: {} already holds {} frames\n", session_path.string(), s.frames.size());
    return;
  }
  const hw::ChessboardSpec spec = chessboard_of(s);
  hw::SimRobotOptions sim_options = a.sim;
  sim_options.board_centre_x = 0.5 * (spec.cols - 1) * spec.square;
  sim_options.board_centre_y = 0.5 * (spec.rows - 1) * spec.square;

  // The robot: a serial device, or the simulator on its own pseudo-terminal in this process.
  std::unique_ptr<hw::SimRobot> sim_robot;
  std::optional<hw::PtyPair> pty;
  std::atomic<bool> stop_server{false};
  std::thread server;
  std::string robot_path = a.robot;
  if (a.simulate) {
    sim_robot = std::make_unique<hw::SimRobot>(sim_options);
    pty = hw::open_pty();
    robot_path = pty->slave_path;
    server = std::thread([&] { hw::serve_sim_robot(pty->master, *sim_robot, stop_server, std::chrono::steady_clock::now()); });
  }
  struct StopServer {
    std::atomic<bool>& stop;
    std::thread& t;
    ~StopServer() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } stop_guard{stop_server, server};

  hw::SerialPort port;
  try {
    port = hw::SerialPort::open(robot_path, a.baud);
  } catch (const hw::SerialError& e) {
    throw Failure(exit_io, e.what());
  }
  hw::RobotClient client(port, hw::LinkOptions{std::chrono::milliseconds(a.timeout_ms), a.attempts});

  // The camera.
  std::unique_ptr<hw::FrameSource> source;
  Eigen::Matrix4d truth_X = Eigen::Matrix4d::Identity(), truth_Y = Eigen::Matrix4d::Identity();
  if (sim_camera) {
    // Same seed and path, same robot: the truth without a side channel (docs/aesop-protocol.md).
    const hw::SimRobot truth(sim_options);
    truth_X = truth.hand_T_camera();
    truth_Y = truth.base_T_target();
    hw::SyntheticCamera cam(hw::default_sim_intrinsics(), spec, hw::RenderOptions{}, a.sim.seed + 1000u * s.frames.size());
    source = hw::make_sim_source(std::move(cam), [&client, &model, truth_X, truth_Y] {
      const hw::JointValues q = client.read_sim_truth();
      return Eigen::Matrix4d((model.forward(q) * truth_X).inverse() * truth_Y);
    });
    s.camera = camera_info_of(*source->intrinsics());
    s.ground_truth = GroundTruth{pose_of(truth_X), pose_of(truth_Y)};
  } else {
    try {
      source = hw::open_frame_source(a.camera);
    } catch (const hw::CaptureError& e) {
      throw Failure(exit_io, e.what());
    }
  }

  const bool have_intrinsics = s.camera.has_value();
  const auto start = std::chrono::steady_clock::now();
  const int todo = a.frames - static_cast<int>(s.frames.size());
  for (int k = 0; k < todo; ++k) {
    const auto frame_start = std::chrono::steady_clock::now();
    hw::JointValues before{}, after{};
    std::optional<cv::Mat> img;
    try {
      before = client.read_joints();
      const bool exposed = source->trigger();
      after = client.read_joints();
      if (exposed) img = source->retrieve();
    } catch (const hw::LinkError& e) {
      throw Failure(exit_io, fmt::format("robot link: {} ({} frames are saved in {})", e.what(), s.frames.size(),
                                         session_path.string()));
    } catch (const hw::SerialError& e) {
      throw Failure(exit_io, fmt::format("robot link: {} ({} frames are saved in {})", e.what(), s.frames.size(),
                                         session_path.string()));
    } catch (const hw::CaptureError& e) {
      throw Failure(exit_io, fmt::format("camera: {} ({} frames are saved)", e.what(), s.frames.size()));
    }
    if (!img) {
      fmt::print(stderr, "hec record: the camera source ended after {} frames\n", s.frames.size());
      break;
    }
    const hw::JointValues q = average(before, after);
    SessionFrame f;
    f.index = next_index++;
    f.time = time_offset + std::chrono::duration<double>(frame_start - start).count();
    f.base_T_hand = pose_of(model.forward(q));
    f.joints = std::vector<double>(q.begin(), q.end());
    const std::string rel = fmt::format("frames/{:06d}.png", f.index);
    save_png_atomic(dir / rel, *img);
    f.image = rel;
    FrameDetectionInfo info;
    if (const std::string lim = model.check_limits(q); !lim.empty()) {
      fmt::print(stderr, "hec record: frame {}: warning: {}\n", f.index, lim);
    }
    if (s.camera) {
      const auto corners = hw::detect_chessboard(*img, spec);
      if (corners.found()) {
        const auto p = hw::solve_target_pose(corners.corners, spec, intrinsics_of(*s.camera));
        if (p.camera_T_target) {
          f.camera_T_target = pose_of(*p.camera_T_target);
          info.found = true;
          info.reprojection_rms_px = p.reprojection_rms_px;
        } else {
          info.reason = p.reason;
        }
      } else {
        info.reason = corners.reason;
      }
    } else {
      info.reason = "no intrinsics yet (estimated when the recording ends)";
    }
    set_detection_extra(f, info);
    s.frames.push_back(f);
    write_file_atomic(session_path.string(), to_json(s));
    fmt::print(stderr, "hec record: frame {} ({}/{}): {}\n", f.index, s.frames.size(), a.frames,
               info.found ? fmt::format("pattern found, {:.2f} px", info.reprojection_rms_px) : info.reason);
    const auto next = frame_start + std::chrono::duration<double>(a.interval);
    std::this_thread::sleep_until(next);
  }
  // Final pass: intrinsics if missing (then detection over all frames), and one corner order for
  // the whole session, checked against the robot motions.
  std::size_t found = 0;
  if (!have_intrinsics) {
    for (const auto& r : detect_session(s, dir, false, true)) found += r.found ? 1 : 0;
  } else {
    std::vector<std::optional<Eigen::Matrix4d>> cams;
    std::vector<Eigen::Matrix4d> hands;
    for (const auto& f : s.frames) {
      cams.push_back(f.camera_T_target ? std::optional<Eigen::Matrix4d>(matrix_of(*f.camera_T_target)) : std::nullopt);
      hands.push_back(matrix_of(f.base_T_hand));
    }
    for (std::size_t i : hw::orient_by_motion(cams, hands, s.setup == Setup::eye_in_hand, spec)) {
      s.frames[i].camera_T_target = pose_of(*cams[i]);
      fmt::print(stderr, "hec record: frame {}: corner order turned by 180 degrees to match the robot motion\n",
                 s.frames[i].index);
    }
    for (const auto& f : s.frames) found += f.camera_T_target ? 1 : 0;
  }
  write_file_atomic(session_path.string(), to_json(s));
  fmt::print(stderr, "hec record: wrote {} ({} frames, pattern in {}; link retries {}, rejected frames {})\n",
             session_path.string(), s.frames.size(), found, client.retries(), client.rejected_frames());
}

}  // namespace

void add_record_command(CLI::App& app) {
  auto args = std::make_shared<RecordArgs>();
  auto* c = app.add_subcommand("record", "Record a session from the robot and a camera (crash-safe, resumable)");
  c->add_option("--robot", args->robot, "Serial device of the robot (e.g. /dev/ttyUSB0 or a sim-robot link)");
  c->add_flag("--simulate", args->simulate, "Simulated robot on its own pseudo-terminal and the synthetic camera");
  c->add_option("--camera", args->camera, "sim | camera index | /dev/videoN | video file | folder of images")->capture_default_str();
  c->add_option("--frames", args->frames, "Frames to record in all (a resumed session counts its frames)")
      ->check(CLI::Range(1, 1000000))->capture_default_str();
  c->add_option("-o,--output", args->output, "Output folder (session.json and frames/)")->required();
  c->add_option("--interval", args->interval, "Seconds between frames")->check(CLI::Range(0.0, 3600.0))->capture_default_str();
  c->add_option("--dh", args->dh, "DH configuration file (default: the shipped AESOP 3000 model)");
  c->add_option("--baud", args->baud, "Baud rate")->capture_default_str();
  c->add_option("--timeout-ms", args->timeout_ms, "Reply timeout per attempt [ms]")->check(CLI::Range(1, 60000))->capture_default_str();
  c->add_option("--attempts", args->attempts, "Attempts per request")->check(CLI::Range(1, 100))->capture_default_str();
  c->add_option("--cols", args->cols, "Chessboard inner corners per row")->check(CLI::Range(2, 100))->capture_default_str();
  c->add_option("--rows", args->rows, "Chessboard inner corners per column")->check(CLI::Range(2, 100))->capture_default_str();
  c->add_option("--square", args->square, "Chessboard square [mm]")->check(CLI::PositiveNumber)->capture_default_str();
  c->add_option("--seed", args->sim.seed, "Simulator seed (--simulate, or --camera sim: the sim-robot's seed)")->capture_default_str();
  c->add_option("--path-frames", args->sim.path_frames, "Simulator path poses (must match the sim-robot's)")
      ->check(CLI::Range(8, 100000))->capture_default_str();
  c->add_option("--period", args->sim.period, "Simulator seconds per path pose (--simulate)")->check(CLI::Range(0.001, 100.0))->capture_default_str();
  c->add_option("--spike-fraction", args->sim.spike_fraction, "Simulator spike fraction (--simulate)")->check(CLI::Range(0.0, 1.0))->capture_default_str();
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
