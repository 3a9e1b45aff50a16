// `hec record`: records a calibration session from the robot and a camera (or the simulator):
// joints read before and after each image and averaged (the image taken again when that bracket
// was held up), base_T_hand by the DH model, image saved as PNG, pattern detected, session
// rewritten atomically after every frame (resumable).
// After every frame it calibrates what it has and prints the verdict, the one-sigma uncertainty
// and the next pose to record (hec.guidance); --guided drives a robot that takes motion
// commands to that pose, --until stops once the uncertainty is small enough. --stream records
// continuously instead: the robot stream at the link's rate, images with their capture times.
#include <opencv2/imgcodecs.hpp>
#include <nlohmann/json.hpp>
#include <Eigen/LU>
#include <atomic>
#include <algorithm>
#include <chrono>
#include <fcntl.h>
#include <filesystem>
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "commands.hpp"
#include "hw/capture/exposure.hpp"
#include "hw/capture/frame_source.hpp"
#include "hw/robot/robot_link.hpp"
#include "hw/robot/sim_server.hpp"
#include "hw_support.hpp"
#include "sim_remount.hpp"
#include "../importers.hpp"
#include "../request_options.hpp"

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
  bool board_given = false;  // --cols, --rows or --square on the command line
  std::string target;        // --target JSON|@FILE (mm)
  std::string camera_info;   // --camera-info FILE
  hw::SimRobotOptions sim;
  int timeout_ms = 200, attempts = 5;
  // Guidance.
  bool guided = false, no_advice = false;
  std::string until, fulcrum = "auto";
  RequestArguments request;  // the verdict's tolerance, working points and a prior (hec.session's request)
  std::string sim_remount;   // --remount ROT_DEG,LENGTH of the simulated robot
  double settle = 0.05, move_timeout = 60;
  // Continuous recording.
  bool stream = false;
  double camera_latency_ms = 0, robot_period = 0.005;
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
  if (ec)
    throw Failure(exit_io, fmt::format("{}: cannot rename the image into place: {}", path.string(), ec.message()));
}

/// The joints that put the hand at `base_T_hand` (solved from `start`), when the robot reaches
/// it: within 0.2 mm and 0.02 deg, and inside the joint limits.
std::optional<hw::JointValues> reach(const hw::DhModel& model, const Pose& base_T_hand, const hw::JointValues& start) {
  const hw::IkResult ik = model.inverse(matrix_of(base_T_hand), start, 300);
  if (ik.position_error < 0.2 && ik.rotation_error < 0.02 * deg && model.check_limits(ik.q).empty()) return ik.q;
  return std::nullopt;
}

hw::JointValues average(const hw::JointValues& a, const hw::JointValues& b) {
  hw::JointValues q{};
  for (std::size_t i = 0; i < 7; ++i) q[i] = 0.5 * (a[i] + b[i]);
  return q;
}

/// Runs a robot-link step; link failures become exit 4 naming how many frames are safe.
template <class F>
auto on_link(const Session& s, const fs::path& session_path, F&& step) {
  try {
    return step();
  } catch (const hw::LinkError& e) {
    throw Failure(exit_io, fmt::format("robot link: {} ({} frames are saved in {})", e.what(), s.frames.size(),
                                       session_path.string()));
  } catch (const hw::SerialError& e) {
    throw Failure(exit_io, fmt::format("robot link: {} ({} frames are saved in {})", e.what(), s.frames.size(),
                                       session_path.string()));
  }
}

/// The pattern in a recorded image: camera_T_target into the frame when found, and the
/// detection extra (found, reprojection RMS or the reason) either way. Without intrinsics
/// nothing is detected yet: the final pass (detect_session) estimates them from the saved images
/// and then detects every frame.
FrameDetectionInfo detect_into(SessionFrame& f, const cv::Mat& img, const Session& s, const PatternSpec& pattern,
                               const std::string& without_intrinsics) {
  FrameDetectionInfo info;
  f.corners.clear();
  f.corner_ids.clear();
  if (!s.camera) {
    info.reason = without_intrinsics;
    set_detection_extra(f, info);
    return info;
  }
  const hw::Intrinsics intr = intrinsics_of(*s.camera);
  const PatternDetection d = detect_pattern(img, pattern, &intr);
  store_points(f, d, false);
  if (d.found()) {
    const auto p = pose_of_pattern(d, pattern, intr);
    if (p.camera_T_target) {
      f.camera_T_target = pose_of(*p.camera_T_target);
      info.found = true;
      info.reprojection_rms_px = p.reprojection_rms_px;
    } else {
      info.reason = p.reason;
    }
  } else {
    info.reason = d.reason;
  }
  set_detection_extra(f, info);
  return info;
}

/// One corner order of the chessboard for all frames, checked against the robot motions (the
/// board looks the same turned by 180 degrees about its centre; hw::orient_by_motion).
void orient_frames(Session& s, const PatternSpec& pattern) {
  if (!pattern.ambiguous()) return;  // a coded target's ids, a marked origin fix its frame
  const hw::ChessboardSpec& spec = pattern.board;
  std::vector<std::optional<Eigen::Matrix4d>> cams;
  std::vector<Eigen::Matrix4d> hands;
  for (const auto& f : s.frames) {
    cams.push_back(f.camera_T_target ? std::optional<Eigen::Matrix4d>(matrix_of(*f.camera_T_target)) : std::nullopt);
    hands.push_back(matrix_of(f.base_T_hand.value_or(Pose::identity())));  // the recorder writes every one
  }
  for (std::size_t i : hw::orient_by_motion(cams, hands, s.setup == Setup::eye_in_hand, spec)) {
    s.frames[i].camera_T_target = pose_of(*cams[i]);
    // The image points follow the target frame (hw::flipped_corners reverses their order).
    std::reverse(s.frames[i].corners.begin(), s.frames[i].corners.end());
    fmt::print(stderr, "hec record: frame {}: corner order turned by 180 degrees to match the robot motion\n",
               s.frames[i].index);
  }
}

/// The advice after a frame: the calibration of what is recorded and the pose to record next.
struct Advice {
  std::optional<NextPose> next;
  std::string failure;  ///< why there is no advice
};

Advice advise(const Session& s, const CalibrationOptions& cal, const GuidanceOptions& g) {
  Advice a;
  try {
    a.next = suggest_next_pose(observations(s), s.setup, cal, g);
  } catch (const CalibrationError& e) {
    a.failure = e.what();
  }
  return a;
}

/// The one-sigma length --until compares: at the working points (--point) the largest sigma
/// there, else that of X's translation.
double until_length(const CalibrationResult& r) {
  double worst = 0;
  for (const auto& p : r.point_uncertainty) worst = std::max(worst, p.sigma);
  return r.point_uncertainty.empty() ? r.uncertainty->translation : worst;
}

/// --until is reached when the frames so far give X within both limits, and there are enough
/// of them for that uncertainty itself to be known (no too_few_frames finding).
bool within_until(const NextPose& next, const RotationLength& until) {
  if (!next.current || !next.current->uncertainty) return false;
  const auto& findings = next.current->quality.findings;
  const bool too_few =
      std::any_of(findings.begin(), findings.end(), [](const QualityFinding& f) { return f.code == "too_few_frames"; });
  return !too_few && next.current->uncertainty->rotation_deg <= until.rotation_deg &&
         until_length(*next.current) <= until.length;
}

void print_advice(const Advice& a, const std::string& unit) {
  if (!a.next) {
    fmt::print(stderr, "hec record:   no advice yet: {}\n", a.failure);
    return;
  }
  const NextPose& n = *a.next;
  if (n.current && n.current->uncertainty) {
    const auto& q = n.current->quality;
    const auto reasons = q.reasons();
    std::vector<std::string> notes;
    if (!n.current->point_uncertainty.empty())
      notes.push_back(fmt::format("{:.4f} {} at the working point{}", until_length(*n.current), unit,
                                  n.current->point_uncertainty.size() > 1 ? "s, at worst" : ""));
    if (n.current->prior) notes.push_back(n.current->prior->used ? "with the prior" : "the prior not used");
    fmt::print(stderr, "hec record:   verdict {}, 1 sigma {:.4f} deg, {:.4f} {}{}{}\n", to_string(q.verdict),
               n.current->uncertainty->rotation_deg, n.current->uncertainty->translation, unit,
               notes.empty() ? "" : fmt::format(" ({})", fmt::join(notes, "; ")),
               reasons.empty()
                   ? ""
                   : fmt::format(": {}{}", reasons.front(),
                                 reasons.size() > 1 ? fmt::format(" (and {} more)", reasons.size() - 1) : ""));
  } else {
    fmt::print(stderr, "hec record:   no estimate yet ({})\n", n.generic_reason);
  }
  if (!n.suggestions.empty()) {
    const auto& best = n.suggestions.front();
    fmt::print(stderr, "hec record:   next: {}{}\n", best.instruction,
               best.predicted ? fmt::format(" Predicted 1 sigma after it: {:.4f} deg, {:.4f} {}.",
                                            best.predicted->rotation_deg, best.predicted->translation, unit)
                              : "");
  }
}

/// --stream: a thread reads the joints as fast as the link answers (at most every
/// --robot-period) into the session's robot stream; the main loop takes an image every
/// --interval, stamped with its capture time (plus --camera-latency-ms for the synthetic
/// camera, whose image then shows the robot that much earlier), and detects the pattern. The
/// session is rewritten atomically every second and at the end; a resumed recording continues
/// the stream and the frames one second after their last time stamps (never interpolated across).
void record_stream(const RecordArgs& a, Session& s, const fs::path& session_path, hw::RobotLink& link,
                   std::mutex& link_mutex, hw::FrameSource& source, const hw::DhModel& model,
                   const PatternSpec& pattern,
                   const std::optional<std::chrono::steady_clock::time_point>* sim_exposure) {
  const bool sim_camera = sim_exposure != nullptr;
  if (!s.frames.empty() && s.robot_stream.empty())
    throw Failure(exit_usage, fmt::format("{} holds frames recorded one by one; record a stream into a new folder",
                                          session_path.string()));
  double base = 0;
  int next_index = 0;
  if (!s.robot_stream.empty()) base = s.robot_stream.back().time + 1.0;
  for (const auto& f : s.frames) {
    next_index = std::max(next_index, f.index + 1);
    if (f.time) base = std::max(base, *f.time + 1.0);
  }
  const double latency = a.camera_latency_ms * 1e-3;
  if (sim_camera && s.ground_truth) s.ground_truth->time_offset = -latency;
  const auto start = std::chrono::steady_clock::now();
  auto clock = [&] { return base + std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };

  std::mutex samples_mutex;
  std::vector<StreamSample> fresh;
  std::atomic<bool> stop{false};
  std::string link_error;
  std::atomic<std::size_t> slow_readings{0};
  std::thread robot([&] {
    hw::RoundTripJudge judge;
    try {
      while (!stop) {
        const auto t0 = std::chrono::steady_clock::now();
        hw::JointValues q;
        double t = 0;
        bool usual = true;
        {
          std::lock_guard lock(link_mutex);
          const double before = clock();
          q = link.read_joints();
          const double after = clock();
          t = 0.5 * (before + after);  // the middle of the request
          usual = judge.usual(after - before);
        }
        if (usual) {
          StreamSample sample{t, pose_of(model.forward(q)), std::vector<double>(q.begin(), q.end())};
          std::lock_guard lock(samples_mutex);
          fresh.push_back(std::move(sample));
        } else {
          ++slow_readings;  // its time stamp is uncertain: left out
        }
        std::this_thread::sleep_until(t0 + std::chrono::duration<double>(a.robot_period));
      }
    } catch (const std::exception& e) {
      std::lock_guard lock(samples_mutex);
      link_error = e.what();
      stop = true;
    }
  });
  struct Join {
    std::atomic<bool>& stop;
    std::thread& t;
    ~Join() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } join{stop, robot};

  auto flush = [&] {
    std::lock_guard lock(samples_mutex);
    for (auto& x : fresh) s.robot_stream.push_back(std::move(x));
    fresh.clear();
  };
  auto write = [&] {
    flush();
    if (s.robot_stream.size() >= 2) write_file_atomic(session_path.string(), to_json(s));
  };
  const int todo = a.frames - static_cast<int>(s.frames.size());
  std::size_t found = 0;
  auto last_write = std::chrono::steady_clock::now();
  for (int k = 0; k < todo && !stop; ++k) {
    const auto frame_start = std::chrono::steady_clock::now();
    std::optional<cv::Mat> img;
    double exposed_at = 0;
    try {
      exposed_at = clock();
      if (source.trigger()) img = source.retrieve();
      // The synthetic camera knows when its image was taken: the middle of its truth request
      // (after waiting for the link, which the robot stream shares).
      if (sim_exposure && *sim_exposure)
        exposed_at = base + std::chrono::duration<double>(**sim_exposure - start).count();
    } catch (const hw::CaptureError& e) {
      throw Failure(exit_io, fmt::format("camera: {} ({} frames are saved)", e.what(), s.frames.size()));
    }
    if (!img) {
      fmt::print(stderr, "hec record: the camera source ended after {} frames\n", s.frames.size());
      break;
    }
    SessionFrame f;
    f.index = next_index++;
    f.time = exposed_at + latency;
    const std::string rel = fmt::format("frames/{:06d}.png", f.index);
    save_png_atomic(session_path.parent_path() / rel, *img);
    f.image = rel;
    const FrameDetectionInfo info =
        detect_into(f, *img, s, pattern, "no intrinsics (give a camera with them, or run hec detect on the recording)");
    found += info.found ? 1 : 0;
    s.frames.push_back(std::move(f));
    if (std::chrono::steady_clock::now() - last_write > std::chrono::seconds(1)) {
      write();
      last_write = std::chrono::steady_clock::now();
    }
    std::this_thread::sleep_until(frame_start + std::chrono::duration<double>(a.interval));
  }
  stop = true;
  if (robot.joinable()) robot.join();
  write();
  if (!link_error.empty())
    throw Failure(exit_io, fmt::format("robot link: {} ({} frames and {} robot poses are saved in {})", link_error,
                                       s.frames.size(), s.robot_stream.size(), session_path.string()));
  const double span = s.robot_stream.size() >= 2 ? s.robot_stream.back().time - s.robot_stream.front().time : 0;
  fmt::print(
      stderr,
      "hec record: wrote {} ({} frames, pattern in {}; a robot stream of {} poses over {:.1f} s, {:.0f} per second, "
      "{} readings left out for a slow round trip; link retries {}){}\n",
      session_path.string(), s.frames.size(), found, s.robot_stream.size(), span,
      span > 0 ? double(s.robot_stream.size() - 1) / span : 0.0, slow_readings.load(), link.retries(),
      latency != 0 ? fmt::format("; simulated camera latency {:g} ms", a.camera_latency_ms) : "");
}

void run(const RecordArgs& a) {
  if (a.simulate == !a.robot.empty()) throw Failure(exit_usage, "give exactly one of --robot PATH and --simulate");
  if (a.board_given && !a.target.empty())
    throw Failure(exit_usage,
                  "give the target by --target or as a chessboard by --cols, --rows and --square, not both");
  if (a.no_advice && (a.guided || !a.until.empty()))
    throw Failure(exit_usage, "--no-advice leaves nothing to guide by: drop it, or --guided and --until");
  if (a.stream && (a.guided || !a.until.empty()))
    throw Failure(exit_usage, "--stream records continuously; --guided and --until work frame by frame: drop one");
  if (!a.sim_remount.empty() && !a.simulate)
    throw Failure(exit_usage, "--remount re-mounts the simulated robot's camera: with --simulate");
  if (a.camera_latency_ms != 0 && !(a.simulate || a.camera == "sim"))
    throw Failure(exit_usage,
                  "--camera-latency-ms simulates a latency of the synthetic camera: with --simulate or --camera sim");
  const fs::path dir = a.output;
  const fs::path session_path = dir / "session.json";
  std::error_code ec;
  fs::create_directories(dir / "frames", ec);
  if (ec)
    throw Failure(exit_io, fmt::format("{}: cannot create the folder: {}", (dir / "frames").string(), ec.message()));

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
    s.target = a.target.empty() ? chessboard_target(a.cols, a.rows, a.square) : target_description(a.target, "mm");
    if (!a.camera_info.empty()) s.camera = read_camera_info(a.camera_info);
    s.extra = nlohmann::ordered_json{{"joints_unit", "joint 1 mm, joints 2-7 rad"}}.dump();
  }
  if (!s.frames.empty() && !a.target.empty()) {
    const TargetInfo given = target_description(a.target, s.length_unit);
    if (!s.target || given.type != s.target->type || target_points(given) != target_points(*s.target))
      throw Failure(exit_usage, fmt::format("--target: {} was recorded with another target (type \"{}\"); record "
                                            "this one into a new folder",
                                            session_path.string(), s.target ? s.target->type : ""));
  }
  if (static_cast<int>(s.frames.size()) >= a.frames) {
    fmt::print(stderr, "hec record: {} already holds {} frames\n", session_path.string(), s.frames.size());
    return;
  }
  const PatternSpec pattern = pattern_of(s);
  if (pattern.apriltag && !sim_camera && !s.camera)
    throw Failure(exit_usage,
                  "a single AprilTag is posed with the camera's intrinsics: give --camera-info FILE (a "
                  "board's or a grid's are estimated from the recording)");
  if (sim_camera && pattern.apriltag)
    throw Failure(exit_usage,
                  "the synthetic camera renders chessboards, circle grids, ChArUco boards and AprilGrids, "
                  "not a single AprilTag");

  // Guidance settings (all lengths of the recorder are in mm).
  CalibrationOptions cal;
  try {
    cal = resolved_options(s, request_from_arguments(a.request, session_path.string()));
  } catch (const RequestError& e) {
    throw request_failure(e, session_path.string());
  }
  std::optional<RotationLength> until;
  if (!a.until.empty()) until = parse_rotation_length(a.until, "--until", s.length_unit);

  // The robot: a serial device, or the simulator on its own pseudo-terminal in this process.
  hw::SimRobotOptions sim_options = a.sim;
  apply_remount(a.sim_remount, sim_options);
  // The simulated camera looks at the target's centre.
  const Eigen::Vector3d centre = target_centre(*s.target);
  sim_options.board_centre_x = centre.x();
  sim_options.board_centre_y = centre.y();
  std::unique_ptr<hw::SimRobot> sim_robot;
  std::optional<hw::PtyPair> pty;
  std::atomic<bool> stop_server{false};
  std::thread server;
  std::string robot_path = a.robot;
  if (a.simulate) {
    sim_robot = std::make_unique<hw::SimRobot>(sim_options);
    pty = hw::open_pty();
    robot_path = pty->slave_path;
    server = std::thread(
        [&] { hw::serve_sim_robot(pty->master, *sim_robot, stop_server, std::chrono::steady_clock::now()); });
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
  hw::AesopLink aesop(port, hw::LinkOptions{std::chrono::milliseconds(a.timeout_ms), a.attempts});
  hw::RobotLink& link = aesop;
  std::mutex link_mutex;  // --stream: the robot stream and the synthetic camera share the link
  std::optional<std::chrono::steady_clock::time_point> sim_exposure;  // of the synthetic camera's last image

  // The camera. The synthetic one renders the simulator's world, which the simulator sends.
  std::unique_ptr<hw::FrameSource> source;
  if (sim_camera) {
    hw::SimWorld world;
    try {
      world = link.read_sim_world();
    } catch (const hw::LinkError& e) {
      throw Failure(exit_usage, fmt::format("--camera sim needs a simulated robot that sends its world ({}); "
                                            "with a real robot give a camera",
                                            e.what()));
    } catch (const hw::SerialError& e) {
      throw Failure(exit_io, fmt::format("robot link: {}", e.what()));
    }
    const std::uint64_t seed = a.sim.seed + 1000u * s.frames.size();
    hw::SyntheticCamera cam =
        pattern.charuco     ? hw::SyntheticCamera(hw::default_sim_intrinsics(), hw::charuco_texture(pattern.coded),
                                                  hw::RenderOptions{}, seed)
        : pattern.aprilgrid ? hw::SyntheticCamera(hw::default_sim_intrinsics(), hw::aprilgrid_texture(pattern.tags),
                                                  hw::RenderOptions{}, seed)
        : pattern.circles   ? hw::SyntheticCamera(hw::default_sim_intrinsics(), hw::circle_grid_texture(pattern.grid),
                                                  hw::RenderOptions{}, seed)
                          : hw::SyntheticCamera(hw::default_sim_intrinsics(), pattern.board, hw::RenderOptions{}, seed);
    auto judge = std::make_shared<hw::RoundTripJudge>();
    // The simulated board faces the camera along its frame's +z (a chessboard's and OpenCV's
    // boards' frames); an AprilGrid's frame (Kalibr's) has z out of its printed face: that frame
    // is the simulator's turned by 180 degrees about the line x = centre's through its centre.
    Eigen::Matrix4d target_frame = Eigen::Matrix4d::Identity();
    if (pattern.aprilgrid) {
      target_frame.topLeftCorner<3, 3>() = Eigen::Vector3d(1, -1, -1).asDiagonal();
      target_frame(1, 3) = 2 * centre.y();
    }
    source = hw::make_sim_source(std::move(cam), [&link, &link_mutex, &sim_exposure, &model, world, judge,
                                                  target_frame] {
      const hw::JointValues q = [&] {
        std::lock_guard lock(link_mutex);
        hw::JointValues truth{};
        for (int attempt = 0; attempt < 5; ++attempt) {  // asked again while the request was held up
          const auto before = std::chrono::steady_clock::now();
          truth = link.read_sim_truth();
          const auto after = std::chrono::steady_clock::now();
          sim_exposure = before + (after - before) / 2;  // the image shows this moment
          if (judge->usual(std::chrono::duration<double>(after - before).count())) break;
        }
        return truth;
      }();
      return Eigen::Matrix4d((model.forward(q) * world.hand_T_camera).inverse() * world.base_T_target * target_frame);
    });
    s.camera = camera_info_of(*source->intrinsics());
    s.ground_truth =
        GroundTruth{pose_of(world.hand_T_camera), pose_of(world.base_T_target * target_frame), std::nullopt};
  } else {
    try {
      source = hw::open_frame_source(a.camera);
    } catch (const hw::CaptureError& e) {
      throw Failure(exit_io, e.what());
    }
  }

  const bool have_intrinsics = s.camera.has_value();
  if (a.stream) {
    record_stream(a, s, session_path, link, link_mutex, *source, model, pattern, sim_camera ? &sim_exposure : nullptr);
    return;
  }
  // (After the camera: with intrinsics the guidance keeps the whole board in the image.)
  GuidanceOptions guidance = guidance_options_for(s, a.fulcrum, "", 2.0);
  guidance.alternatives = 8;
  const auto start = std::chrono::steady_clock::now();
  const int todo = a.frames - static_cast<int>(s.frames.size());
  std::optional<hw::JointValues> target;  // where --guided sends the robot before the next frame
  std::optional<PoseSuggestion> target_suggestion;
  bool reached = false, driving = false;
  int frames_before_driving = 0;           // frames recorded before --guided first sent the robot
  std::optional<Fulcrum> trocar;           // the last trocar point found in the frames
  StepLimit last_step;                     // of the suggestion the robot was last sent to
  std::optional<StepLimit> retreat_step;   // after a frame without the target: smaller steps
  int retreats = 0;                        // in a row
  hw::RoundTripJudge bracket_judge(0.25);  // a camera's next frame takes varying time
  int retakes = 0;
  for (int k = 0; k < todo; ++k) {
    if (target) {
      on_link(s, session_path, [&] {
        link.move_to(*target);
        hw::wait_until_ready(link, std::chrono::milliseconds(static_cast<long>(a.move_timeout * 1000)));
      });
      std::this_thread::sleep_for(std::chrono::duration<double>(a.settle));
    }
    const auto frame_start = std::chrono::steady_clock::now();
    hw::Exposure exposure;
    std::optional<cv::Mat> img;
    try {
      on_link(s, session_path, [&] {
        exposure = hw::expose_bracketed(link, *source, bracket_judge, retakes);
        if (exposure.exposed) img = source->retrieve();
      });
    } catch (const hw::CaptureError& e) {
      throw Failure(exit_io, fmt::format("camera: {} ({} frames are saved)", e.what(), s.frames.size()));
    }
    if (!img) {
      fmt::print(stderr, "hec record: the camera source ended after {} frames\n", s.frames.size());
      break;
    }
    const hw::JointValues q = average(exposure.before, exposure.after);
    SessionFrame f;
    f.index = next_index++;
    f.time = time_offset + std::chrono::duration<double>(frame_start - start).count();
    f.base_T_hand = pose_of(model.forward(q));
    f.joints = std::vector<double>(q.begin(), q.end());
    const std::string rel = fmt::format("frames/{:06d}.png", f.index);
    save_png_atomic(dir / rel, *img);
    f.image = rel;
    if (const std::string lim = model.check_limits(q); !lim.empty()) {
      fmt::print(stderr, "hec record: frame {}: warning: {}\n", f.index, lim);
    }
    const FrameDetectionInfo info =
        detect_into(f, *img, s, pattern, "no intrinsics yet (estimated when the recording ends)");
    if (target_suggestion) {
      // Recorded at a suggestion: what next-pose predicted, to compare with what it gave.
      nlohmann::ordered_json gj = {{"suggested_by", "hec next-pose"}};
      if (target_suggestion->predicted)
        gj["predicted_uncertainty"] = {{"rotation_deg", target_suggestion->predicted->rotation_deg},
                                       {"translation", target_suggestion->predicted->translation}};
      set_frame_extra(f, "guidance", gj.dump());
    }
    s.frames.push_back(f);
    // The advice calibrates: every frame in one corner order first (a roll past 90 degrees turns
    // the detected board by 180), as the final pass does.
    if (have_intrinsics && f.camera_T_target) orient_frames(s, pattern);
    write_file_atomic(session_path.string(), to_json(s));
    fmt::print(stderr, "hec record: frame {} ({}/{}): {}\n", f.index, s.frames.size(), a.frames,
               info.found ? fmt::format("pattern found, {:.2f} px", info.reprojection_rms_px) : info.reason);

    // What the frames so far give, and where to go next.
    target.reset();
    target_suggestion.reset();
    if (have_intrinsics && !a.no_advice) {
      const hw::JointValues now = q;
      GuidanceOptions g = guidance;
      if (retreat_step) g.max_step = retreat_step;
      // Frames from here on are recorded where the guidance sent the robot: only those before
      // vouch for the trocar point.
      if (driving) g.trocar_reference_frames = frames_before_driving;
      if (a.guided) {
        g.reachable = [&model, now](const Pose& H) { return reach(model, H, now).has_value(); };
      }
      Advice advice = advise(s, cal, g);
      if (advice.next && advice.next->fulcrum) {
        trocar = advice.next->fulcrum;
      } else if (trocar && guidance.fulcrum_mode == GuidanceOptions::FulcrumMode::automatic) {
        // The trocar does not move: when spikes or near-still frames hide it, keep the last one.
        g.fulcrum_mode = GuidanceOptions::FulcrumMode::given;
        g.fulcrum_point = trocar->point;
        g.fulcrum_point_sigma = trocar->point_sigma;
        advice = advise(s, cal, g);
      }
      print_advice(advice, s.length_unit);
      if (until && advice.next && within_until(*advice.next, *until)) {
        fmt::print(stderr, "hec record: the uncertainty is within --until ({:g} deg, {:g} {}): done\n",
                   until->rotation_deg, until->length, s.length_unit);
        reached = true;
        break;
      }
      // Guided to a pose where the target is not found (the estimate that sent the robot there
      // was off): back to the last pose where it was seen, and half the step from there.
      if (a.guided && driving && !f.camera_T_target) {
        const auto seen = std::find_if(s.frames.rbegin(), s.frames.rend(), [](const SessionFrame& x) {
          return x.camera_T_target && x.joints && x.joints->size() == 7;
        });
        if (seen == s.frames.rend() || ++retreats > 4)
          throw Failure(exit_cannot_calibrate,
                        fmt::format("guidance cannot go on (the target was out of view after {} smaller steps); {} "
                                    "frames are saved in {}",
                                    retreats - 1, s.frames.size(), session_path.string()));
        hw::JointValues back{};
        std::copy(seen->joints->begin(), seen->joints->end(), back.begin());
        target = back;
        retreat_step = StepLimit{std::max(0.5 * last_step.rotation_deg, 1.0), 0.5 * last_step.translation};
        last_step = *retreat_step;
        fmt::print(
            stderr,
            "hec record:   the target is out of view: back to frame {}'s pose, then steps of at most {:.1f} deg\n",
            seen->index, retreat_step->rotation_deg);
        continue;
      }
      if (f.camera_T_target) retreats = 0;
      // Guided: go to the best reachable suggestion once there is an estimate of X and, unless
      // told there is none, the trocar point is known; until then the robot's operator (or the
      // simulator's path) moves it, following the generic first steps printed above.
      const bool informed = advice.next && advice.next->basis == "information";
      const bool trocar_known =
          guidance.fulcrum_mode != GuidanceOptions::FulcrumMode::automatic || (advice.next && advice.next->fulcrum);
      if (a.guided && informed && !trocar_known && !driving)
        fmt::print(stderr,
                   "hec record:   not driving yet: no trocar point found in the frames so far "
                   "(give --fulcrum x,y,z, or --fulcrum none for a robot without one)\n");
      // Once it has been driven, the robot stays where it is sent: it must be sent on.
      if (a.guided && (informed || driving) && trocar_known && advice.next && !advice.next->suggestions.empty()) {
        for (const PoseSuggestion& sug : advice.next->suggestions) {  // best first
          if (const auto q_sug = reach(model, sug.base_T_hand, now)) {
            target = *q_sug;
            target_suggestion = sug;
            last_step = StepLimit{sug.step_rotation_deg, sug.step_translation};
            break;
          }
        }
        if (!target) fmt::print(stderr, "hec record:   the suggested pose is out of the robot's reach\n");
        retreat_step.reset();
      }
      if (a.guided && driving && !target)
        throw Failure(exit_cannot_calibrate,
                      fmt::format("guidance cannot go on ({}); {} frames are saved in {}",
                                  !trocar_known ? "the trocar point is no longer found in the frames"
                                  : advice.next ? "no reachable pose to record next"
                                                : advice.failure,
                                  s.frames.size(), session_path.string()));
      if (!driving && target) frames_before_driving = static_cast<int>(s.frames.size());
      driving |= target.has_value();
    }
    if (!target) std::this_thread::sleep_until(frame_start + std::chrono::duration<double>(a.interval));
  }
  // Final pass: intrinsics if missing (then detection over all frames), and one corner order for
  // the whole session, checked against the robot motions.
  std::size_t found = 0;
  if (!have_intrinsics) {
    for (const auto& r : detect_session(s, dir, false, true)) found += r.found ? 1 : 0;
  } else {
    orient_frames(s, pattern);
    for (const auto& f : s.frames) found += f.camera_T_target ? 1 : 0;
  }
  write_file_atomic(session_path.string(), to_json(s));
  fmt::print(stderr,
             "hec record: wrote {} ({} frames, pattern in {}; link retries {}, rejected frames {}, exposures taken "
             "again for a slow bracket of joint readings {}){}\n",
             session_path.string(), s.frames.size(), found, link.retries(), link.rejected_frames(), retakes,
             until && !reached ? "; --until was not reached" : "");
}

}  // namespace

void add_record_command(CLI::App& app) {
  auto args = std::make_shared<RecordArgs>();
  auto* c = app.add_subcommand("record", "Record a session from the robot and a camera (crash-safe, resumable)");
  c->add_option("--robot", args->robot, "Serial device of the robot (e.g. /dev/ttyUSB0 or a sim-robot link)");
  c->add_flag("--simulate", args->simulate, "Simulated robot on its own pseudo-terminal and the synthetic camera");
  c->add_option("--camera", args->camera, "sim | camera index | /dev/videoN | video file | folder of images")
      ->capture_default_str();
  c->add_option("--frames", args->frames, "Frames to record in all (a resumed session counts its frames)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  c->add_option("-o,--output", args->output, "Output folder (session.json and frames/)")->required();
  c->add_option("--interval", args->interval, "Seconds between frames")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  c->add_option("--dh", args->dh, "DH configuration file (default: the shipped AESOP 3000 model)");
  c->add_option("--baud", args->baud, "Baud rate")->capture_default_str();
  c->add_option("--timeout-ms", args->timeout_ms, "Reply timeout per attempt [ms]")
      ->check(CLI::Range(1, 60000))
      ->capture_default_str();
  c->add_option("--attempts", args->attempts, "Attempts per request")->check(CLI::Range(1, 100))->capture_default_str();
  auto* cols = c->add_option("--cols", args->cols, "Chessboard inner corners per row")
                   ->check(CLI::Range(2, 100))
                   ->capture_default_str();
  auto* rows = c->add_option("--rows", args->rows, "Chessboard inner corners per column")
                   ->check(CLI::Range(2, 100))
                   ->capture_default_str();
  auto* square = c->add_option("--square", args->square, "Chessboard square [mm]")
                     ->check(CLI::PositiveNumber)
                     ->capture_default_str();
  c->add_option("--target", args->target,
                "The target as JSON or @FILE in mm (docs/session-format.md), in place of --cols/--rows/--square: e.g. "
                "a ChArUco board, which counts where it is partly in view")
      ->type_name("JSON|@FILE");
  c->add_option("--camera-info", args->camera_info,
                "The camera's intrinsics (ROS camera_info YAML or OpenCV FileStorage), for a new recording; without "
                "them they are estimated from the images when the recording ends (a single AprilTag needs them)");
  c->add_option("--seed", args->sim.seed,
                "Seed of the synthetic camera's noise (and, with --simulate, of the simulated robot)")
      ->capture_default_str();
  c->add_option("--path-frames", args->sim.path_frames, "Simulator path poses (--simulate)")
      ->check(CLI::Range(8, 100000))
      ->capture_default_str();
  c->add_option("--period", args->sim.period, "Simulator seconds per path pose (--simulate)")
      ->check(CLI::Range(0.001, 100.0))
      ->capture_default_str();
  c->add_option("--spike-fraction", args->sim.spike_fraction, "Simulator spike fraction (--simulate)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  c->add_option("--joint-noise-deg", args->sim.joint_noise_deg,
                "Simulator std dev of joints 2-7 readings [deg] (--simulate)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--joint-noise-mm", args->sim.joint_noise_mm, "Simulator std dev of joint 1 readings [mm] (--simulate)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_option("--remount", args->sim_remount,
                "Simulator camera head re-mounted by ROT_DEG about a random axis and LENGTH (mm) in a random "
                "direction, from --seed (--simulate)")
      ->type_name("ROT_DEG,LENGTH");
  c->add_option("--joint-speed", args->sim.joint_speed_deg,
                "Simulator joint speed of commanded motions [deg/s] (--simulate)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_flag("--guided", args->guided,
              "Drive the robot to each suggested next pose (inverse kinematics of the DH model), record, repeat; "
              "from the first estimate of X on (and, with --fulcrum auto, once the trocar point is found)");
  c->add_option("--until", args->until,
                "Stop once the one-sigma uncertainty is within ROT_DEG,LENGTH (e.g. 0.05,0.3mm); with --point, "
                "LENGTH at the working points");
  add_request_options(c, args->request, {"tolerance", "point", "point_tolerance"});
  add_prior_options(c, args->request);
  c->add_option("--fulcrum", args->fulcrum, "Trocar point for the guidance: auto | none | x,y,z (base frame, mm)")
      ->capture_default_str();
  c->add_option("--settle", args->settle, "--guided: seconds to wait after the robot arrives")
      ->check(CLI::Range(0.0, 60.0))
      ->capture_default_str();
  c->add_option("--move-timeout", args->move_timeout, "--guided: seconds a motion may take")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  c->add_flag("--no-advice", args->no_advice, "Do not calibrate after each frame (no verdict, no next pose)");
  c->add_flag("--stream", args->stream,
              "Record continuously: the robot stream at the link's rate and images every --interval with their capture "
              "times (hec calibrate finds the time offset)");
  c->add_option("--robot-period", args->robot_period, "--stream: shortest time between two joint readings [s]")
      ->check(CLI::Range(0.0, 10.0))
      ->capture_default_str();
  c->add_option("--camera-latency-ms", args->camera_latency_ms,
                "--stream with the synthetic camera: stamp each image this much after it was taken")
      ->check(CLI::Range(-1000.0, 1000.0))
      ->capture_default_str();
  c->callback([args, cols, rows, square] {
    args->board_given = cols->count() + rows->count() + square->count() > 0;
    run(*args);
  });
}

}  // namespace hec::cli
