// hec_bench: accuracy and speed of hec next to every method of OpenCV's cv::calibrateHandEye,
// measured in the same run on the same data. Writes docs/benchmarks.md (tables), gnuplot data
// files and, through bench/plots.gp, the SVG plots in docs/plots/.
//
// Timing harness: one warm-up call, then repetitions until a time budget is used (at least
// `min_reps`), reported as the MEDIAN. Memory peaks are per child process: every speed
// measurement at a frame count runs in a fresh child (this program re-executed in probe mode,
// which reports its own VmHWM, or the `hec` tool). ru_maxrss of a forked child starts at the
// parent's peak (it survives exec), so `hec` is started by a small fresh spawner (this program
// in --spawn mode), whose wait4() ru_maxrss then is the tool's own peak (floor: the spawner's).
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <fmt/format.h>

#include "guidance_study.hpp"
#include "stats.hpp"
#include "image_study.hpp"
#include "remount_study.hpp"
#include "target_study.hpp"
#include "stream_study.hpp"

import hec;
import hec.session;
import hec.stats;

#include "opencv_peers.hpp"  // (after the imports: it uses hec's types)

namespace fs = std::filesystem;
using namespace hec;
using hec::bench::cv_input;
using hec::bench::cv_methods;
using hec::bench::cv_solve;
using hec::bench::CvInput;

namespace {

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();
volatile double g_sink = 0;  ///< results flow here so that no timed call is optimised away

double now_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// Reporting statistics (bench/stats.hpp), not the pipeline's hec::median.
using bench::mean;
using bench::median;

/// How long and how often to repeat one measurement.
struct Budget {
  double seconds = 0.5;  ///< stop repeating once this much time is used ...
  int min_reps = 3;      ///< ... but not before this many repetitions
  int max_reps = 25;
};

/// Median seconds of f() after one warm-up call (the warm-up alone counts when it exceeds the budget).
double measure(const std::function<void()>& f, const Budget& b) {
  double t0 = now_s();
  f();
  const double first = now_s() - t0;
  if (first > b.seconds) return first;
  std::vector<double> ts;
  double total = 0;
  while (int(ts.size()) < b.max_reps && (int(ts.size()) < b.min_reps || total < b.seconds)) {
    t0 = now_s();
    f();
    const double dt = now_s() - t0;
    ts.push_back(dt);
    total += dt;
  }
  return median(ts);
}

// ---------------------------------------------------------------------------------------------
// Peers: OpenCV's calibrateHandEye.

// ---------------------------------------------------------------------------------------------
// Child processes: fork/exec with stdout captured, peak memory from wait4.

struct ChildRun {
  int exit_code = -1;
  std::string out;
  double wall_s = 0;
  double maxrss_mb = 0;
};

ChildRun run_child(const std::vector<std::string>& args, bool capture) {
  ChildRun r;
  int fd[2];
  if (pipe(fd) != 0) return r;
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // posix_spawn (vfork-like) rather than fork: copying this process's page tables (OpenCV is
  // mapped) would be timed as part of the child's start-up.
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (capture)
    posix_spawn_file_actions_adddup2(&actions, fd[1], STDOUT_FILENO);
  else
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addclose(&actions, fd[0]);
  posix_spawn_file_actions_addclose(&actions, fd[1]);
  const double t0 = now_s();
  pid_t pid = -1;
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    close(fd[0]);
    close(fd[1]);
    r.exit_code = 127;
    return r;
  }
  close(fd[1]);
  char buf[4096];
  ssize_t got;
  while ((got = read(fd[0], buf, sizeof buf)) > 0) r.out.append(buf, static_cast<std::size_t>(got));
  close(fd[0]);
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  r.wall_s = now_s() - t0;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.maxrss_mb = double(ru.ru_maxrss) / 1024.0;
  return r;
}

/// Peak resident set of this process since its exec (VmHWM), in MB.
double peak_mb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return nan_v;
}

/// "key value" lines printed by a probe.
std::map<std::string, double> parse_probe(const std::string& text) {
  std::map<std::string, double> m;
  std::istringstream in(text);
  std::string k;
  double v;
  while (in >> k >> v) m[k] = v;
  return m;
}

double get(const std::map<std::string, double>& m, const std::string& k) {
  const auto it = m.find(k);
  return it == m.end() ? nan_v : it->second;
}

// ---------------------------------------------------------------------------------------------
// Sessions of the speed study: endoscope paths with 10 % pose spikes, default noise.

SimulatedSession speed_session(int n, std::uint64_t seed) {
  SimulationOptions so;
  so.frames = n;
  so.seed = seed;
  so.spike_fraction = 0.1;
  return simulate(so);
}

/// Probe "core N": every stage of the pipeline at N frames, as calibrate() runs them.
int probe_core(int n, const Budget& b) {
  const auto s = speed_session(n, 1);
  const CalibrationOptions opt;  // the defaults of `hec calibrate`
  std::vector<RelativeMotion> motions;
  const double t_pre = measure(
      [&] {
        motions = build_motions(s.frames, s.setup, MotionGraph::all_pairs, opt.min_angle_deg * deg,
                                opt.max_angle_deg * deg, opt.max_motions);
      },
      b);
  std::vector<Vector3<double>> axes;
  for (const auto& m : motions) axes.push_back(m.camera_axis);
  const std::size_t budget = std::min(opt.max_pairs, pair_budget(motions.size(), opt.pair_fraction));
  const double all_pairs = 0.5 * double(motions.size()) * double(motions.size() - 1);
  std::vector<MotionPair> brute, scal;
  double t_brute = nan_v;
  if (all_pairs <= 2.5e8) t_brute = measure([&] { brute = select_pairs_brute_force(axes, budget); }, b);
  const double t_scal = measure([&] { scal = select_pairs_scalable(axes, budget); }, b);
  const double same = brute.empty() ? nan_v : (brute == scal ? 1.0 : 0.0);
  const auto cand = motions_of_pairs(scal, motions.size());
  RansacOptions ro;
  ro.confidence = opt.ransac_confidence;
  ro.seed = opt.seed;
  RansacResult rr;
  const double t_ransac = measure([&] { rr = ransac_hand_eye(motions, scal, cand, ro); }, b);
  std::optional<DaniilidisSolution> sol;
  const double t_solve = measure([&] { sol = solve_daniilidis(motions, rr.inliers); }, b);
  const Pose X = sol ? sol->X : rr.X;
  // The kept frames: those RANSAC does not blame (approximated by the true inliers here).
  std::vector<Observation> good;
  for (const auto& f : s.frames)
    if (!std::binary_search(s.spike_frames.begin(), s.spike_frames.end(), f.index)) good.push_back(f);
  std::vector<Pose> targets;
  for (const auto& f : good) targets.push_back(target_from_frame(f, X, s.setup));
  const Pose Y = mean_pose(targets);
  std::vector<double> fr, ft;
  for (const auto& f : good) {
    const Pose e = f.camera_T_target->inverse() * predicted_camera_T_target(f.base_T_hand, X, Y, s.setup);
    fr.push_back(e.q.angle());
    ft.push_back(e.t.norm());
  }
  JointRefinementResult jr;
  const double t_refine = measure(
      [&] {
        jr = refine_hand_eye_joint(X, Y, good, s.setup, std::max(1e-12, hec::median(fr)),
                                   std::max(1e-12, hec::median(ft)));
      },
      b);
  CalibrationResult cr;
  const double t_calib = measure([&] { cr = calibrate(s.frames, s.setup, opt); }, b);
  // The input doctor (part of calibrate()): on the session as recorded, and on the same session
  // with the robot poses inverted (every reading tested).
  InputDiagnosis doctor;
  const double t_doctor = measure([&] { doctor = diagnose_input(s.frames, s.setup, opt.diagnosis); }, b);
  std::vector<Observation> misread = s.frames;
  for (auto& f : misread) f.base_T_hand = f.base_T_hand.inverse();
  const double t_doctor_misread = measure([&] { doctor = diagnose_input(misread, s.setup, opt.diagnosis); }, b);
  g_sink = g_sink + jr.X.t.x() + cr.X.t.x() + double(doctor.findings.size());
  fmt::print("motions {}\npairs {}\nall_pairs {}\npreselect_s {}\nbrute_s {}\nscalable_s {}\nsame {}\n", motions.size(),
             scal.size(), all_pairs, t_pre, t_brute, t_scal, same);
  fmt::print("ransac_s {}\nransac_samples {}\nsolve_s {}\nrefine_s {}\nrefine_iter {}\ncalibrate_s {}\n", t_ransac,
             rr.samples, t_solve, t_refine, jr.iterations, t_calib);
  fmt::print("doctor_s {}\ndoctor_misread_s {}\n", t_doctor, t_doctor_misread);
  fmt::print("rot_err_deg {}\npeak_mb {}\n", angle_between(cr.X.q, s.truth_X().q) / deg, peak_mb());
  return 0;
}

/// Probe "session FILE": what the browser's calibrate(text) does, in-process and native: parse
/// the session text, calibrate it with the defaults, write the result JSON (the median of
/// repetitions; tests/web/bench.mjs sets the wasm call beside it).
int probe_session(const std::string& path, const Budget& b) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::string out;
  const double t = measure(
      [&] {
        const Session session = parse_session(text);
        CalibrationOptions options;
        options.tolerance = default_tolerance(session.length_unit);
        out = result_to_json(calibrate_session(session, options), session.length_unit, options);
      },
      b);
  g_sink = g_sink + double(out.size());
  fmt::print("time_s {}\n", t);
  return 0;
}

/// Probe "opencv METHOD N": one OpenCV method on the same N frames (all n(n-1)/2 pairs).
int probe_opencv(int method, int n, const Budget& b) {
  const auto s = speed_session(n, 1);
  const CvInput in = cv_input(s.frames, s.setup, 1e-3);
  Pose X;
  const double t = measure([&] { X = cv_solve(in, cv_methods[std::size_t(method)].id); }, b);
  g_sink = g_sink + X.t.x();
  fmt::print("time_s {}\nrot_err_deg {}\npeak_mb {}\n", t, angle_between(X.q, s.truth_X().q) / deg, peak_mb());
  return 0;
}

// ---------------------------------------------------------------------------------------------
// Accuracy study.

struct Err {
  double rot_deg = nan_v, trans_mm = nan_v, time_s = nan_v;
};
double rot_err_deg(const Pose& a, const Pose& b) { return angle_between(a.q, b.q) / deg; }

/// One row's results over the seeds of one cell.
struct Cell {
  std::vector<double> rot, trans, time;
  std::string note;  ///< e.g. the method the oracle picked
  Err summary() const { return {mean(rot), mean(trans), median(time)}; }
};

const std::vector<std::string> hec_rows = {"hec robust", "hec best-pairs", "hec temporal"};
std::vector<std::string> all_rows() {
  std::vector<std::string> r = hec_rows;
  for (const auto& m : cv_methods) r.push_back(std::string("OpenCV ") + m.name);
  r.push_back("oracle");
  return r;
}

struct Case {
  std::string name;
  SimulationOptions options;
  int seeds = 0;  ///< its own number of seeds (from 1001 on); 0: the study's
};

/// Runs every row on one case with the given seeds. Errors in mm (simulated sessions are in mm).
std::map<std::string, Cell> run_case(const Case& c, const std::vector<std::uint64_t>& seeds) {
  std::map<std::string, Cell> cells;
  const std::vector<Method> methods = {Method::robust, Method::best_pairs, Method::temporal};
  // Oracle candidates on the true inlier frames: hec best-pairs / all-pairs and each OpenCV method.
  std::map<std::string, std::pair<std::vector<double>, std::vector<double>>> oracle;
  std::map<std::string, std::vector<double>> oracle_time;
  bool warm = false;
  for (const auto seed : seeds) {
    SimulationOptions so = c.options;
    so.seed = seed;
    const auto s = simulate(so);
    const Pose& T = s.truth_X();
    auto record = [&](const std::string& row, const Pose& X, double t) {
      cells[row].rot.push_back(rot_err_deg(X, T));
      cells[row].trans.push_back((X.t - T.t).norm());
      cells[row].time.push_back(t);
    };
    for (std::size_t j = 0; j < methods.size(); ++j) {
      CalibrationOptions o;
      o.method = methods[j];
      Pose X{Quat{nan_v, nan_v, nan_v, nan_v}, Eigen::Vector3d::Constant(nan_v)};
      auto run = [&] {
        try {
          X = calibrate(s.frames, s.setup, o).X;
        } catch (const CalibrationError&) {
        }
      };
      if (!warm) run();
      const double t0 = now_s();
      run();
      record(hec_rows[j], X, now_s() - t0);
    }
    const CvInput in = cv_input(s.frames, s.setup, 1e-3);
    for (const auto& m : cv_methods) {
      if (!warm) g_sink = g_sink + cv_solve(in, m.id).t.x();
      const double t0 = now_s();
      const Pose X = cv_solve(in, m.id);
      record(std::string("OpenCV ") + m.name, X, now_s() - t0);
    }
    warm = true;
    // The oracle: told which frames are spikes.
    std::vector<Observation> clean;
    for (const auto& f : s.frames)
      if (!std::binary_search(s.spike_frames.begin(), s.spike_frames.end(), f.index)) clean.push_back(f);
    auto add_oracle = [&](const std::string& name, const Pose& X, double t) {
      oracle[name].first.push_back(rot_err_deg(X, T));
      oracle[name].second.push_back((X.t - T.t).norm());
      oracle_time[name].push_back(t);
    };
    for (const Method m : {Method::best_pairs, Method::all_pairs}) {
      CalibrationOptions o;
      o.method = m;
      const double t0 = now_s();
      try {
        add_oracle(std::string("hec ") + std::string(to_string(m)), calibrate(clean, s.setup, o).X, now_s() - t0);
      } catch (const CalibrationError&) {
        add_oracle(std::string("hec ") + std::string(to_string(m)),
                   Pose{Quat{nan_v, nan_v, nan_v, nan_v}, Eigen::Vector3d::Constant(nan_v)}, nan_v);
      }
    }
    const CvInput cin = cv_input(clean, s.setup, 1e-3);
    for (const auto& m : cv_methods) {
      const double t0 = now_s();
      const Pose X = cv_solve(cin, m.id);
      add_oracle(std::string("OpenCV ") + m.name, X, now_s() - t0);
    }
  }
  // The oracle row: the candidate with the lowest mean rotation error (then translation).
  std::string best;
  double best_r = std::numeric_limits<double>::infinity(), best_t = best_r;
  for (const auto& [name, e] : oracle) {
    const double r = mean(e.first), t = mean(e.second);
    if (std::isfinite(r) && (r < best_r || (r == best_r && t < best_t))) {
      best = name;
      best_r = r;
      best_t = t;
    }
  }
  if (!best.empty()) {
    Cell& o = cells["oracle"];
    o.rot = oracle[best].first;
    o.trans = oracle[best].second;
    o.time = oracle_time[best];
    o.note = best;
  }
  return cells;
}

/// A real data set: session and its documented result.
struct RealSet {
  std::string name, note;
  std::optional<Session> session;
  Pose truth;
};

std::optional<Session> load_session(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return std::nullopt;
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return parse_session(ss.str());
  } catch (const std::exception& e) {
    fmt::print(stderr, "hec_bench: {}: {}\n", file.string(), e.what());
    return std::nullopt;
  }
}

/// Imports (and, for image sets, detects) a real data set through the `hec` tool.
std::optional<Session> import_real(const std::string& cli, const std::string& format, const fs::path& input,
                                   bool detect, const fs::path& work, const std::string& tag,
                                   const std::string& setup = "") {
  const fs::path imported = work / (tag + ".json");
  std::vector<std::string> args{cli, "import", format, input.string(), "-o", imported.string()};
  if (!setup.empty()) args.insert(args.end(), {"--setup", setup});
  if (run_child(args, false).exit_code != 0) return std::nullopt;
  if (!detect) return load_session(imported);
  const fs::path detected = work / (tag + "-detected.json");
  if (run_child({cli, "detect", imported.string(), "-o", detected.string()}, false).exit_code != 0) return std::nullopt;
  return load_session(detected);
}

Pose visp_pose(double tx, double ty, double tz, double ux, double uy, double uz) {
  return {Quat::from_rotation_vector(Eigen::Vector3d(ux, uy, uz)), Eigen::Vector3d(tx, ty, tz)};
}

std::vector<RealSet> real_sets(const std::string& cli, const fs::path& datasets, const fs::path& work) {
  std::vector<RealSet> out;
  {
    RealSet r{"ViSP poses, eye-in-hand (8)", "documented eMc of the ViSP tutorial", {}, {}};
    r.session = import_real(cli, "visp", datasets / "visp-poses-eye-in-hand", false, work, "visp-poses");
    r.truth = visp_pose(0.05346, -0.00952, -0.04510, -0.02347, -0.07939, 1.57459);
    out.push_back(r);
  }
  {
    RealSet r{"ViSP Franka images, eye-in-hand (8)",
              "camera poses by `hec detect`; documented eMc (Tsai + refinement)",
              {},
              {}};
    r.session = import_real(cli, "visp", datasets / "visp-franka-eye-in-hand", true, work, "visp-franka");
    r.truth = visp_pose(0.05771519632, -0.03392488515, -0.04227690244, 0.001783530191, 0.009173747947, 1.581782359);
    out.push_back(r);
  }
  {
    RealSet r{"ViSP Franka AprilTag images, eye-to-hand (8)",
              "camera poses by `hec detect` (one AprilTag); documented rMc",
              {},
              {}};
    r.session =
        import_real(cli, "visp", datasets / "visp-franka-eye-to-hand", true, work, "visp-franka-e2h", "eye-to-hand");
    r.truth = visp_pose(0.9540358034, -0.05123574465, 0.4762201018, -1.104108108, -1.112745553, 1.289540899);
    out.push_back(r);
  }
  {
    RealSet r{"MoveIt samples, eye-to-hand (50)", "documented base_T_camera of MoveIt's own test", {}, {}};
    r.session =
        import_real(cli, "moveit", datasets / "moveit-eye-to-hand" / "pose_samples.json", false, work, "moveit");
    // Eigen eulerAngles(0, 1, 2) = (a, b, c) means R = Rx(a) Ry(b) Rz(c).
    const Quat q = Quat::from_axis_angle(Eigen::Vector3d::UnitX(), 0.230) *
                   Quat::from_axis_angle(Eigen::Vector3d::UnitY(), -2.540) *
                   Quat::from_axis_angle(Eigen::Vector3d::UnitZ(), 1.950);
    r.truth = {q.canonical(), Eigen::Vector3d(0.659, -0.249, 0.830)};
    out.push_back(r);
  }
  return out;
}

/// Every row except the oracle on a real data set; errors against the documented result, in mm.
std::map<std::string, Cell> run_real(const RealSet& r) {
  std::map<std::string, Cell> cells;
  if (!r.session) return cells;
  const auto frames = observations(*r.session);
  const double to_mm = metres_per_unit(r.session->length_unit) * 1000;
  auto record = [&](const std::string& row, const Pose& X, double t) {
    cells[row].rot.push_back(rot_err_deg(X, r.truth));
    cells[row].trans.push_back((X.t - r.truth.t).norm() * to_mm);
    cells[row].time.push_back(t);
  };
  const std::vector<Method> methods = {Method::robust, Method::best_pairs, Method::temporal};
  for (std::size_t j = 0; j < methods.size(); ++j) {
    CalibrationOptions o;
    o.method = methods[j];
    Pose X{Quat{nan_v, nan_v, nan_v, nan_v}, Eigen::Vector3d::Constant(nan_v)};
    const double t = measure(
        [&] {
          try {
            X = calibrate(frames, r.session->setup, o).X;
          } catch (const CalibrationError&) {
          }
        },
        Budget{0.05, 3, 15});
    record(hec_rows[j], X, t);
  }
  const CvInput in = cv_input(frames, r.session->setup, metres_per_unit(r.session->length_unit));
  for (const auto& m : cv_methods) {
    Pose X;
    const double t = measure([&] { X = cv_solve(in, m.id); }, Budget{0.05, 3, 15});
    record(std::string("OpenCV ") + m.name, X, t);
  }
  return cells;
}

// ---------------------------------------------------------------------------------------------
// Output.

std::string shell_line(const std::string& cmd) {
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[256];
    while (fgets(buf, sizeof buf, p)) out += buf;
    pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

std::string num(double v, int digits = 3) {
  if (!std::isfinite(v)) return "fail";
  if (v == 0) return "0";
  const double a = std::abs(v);
  if (a >= 1e4 || a < 1e-3) return fmt::format("{:.{}e}", v, digits - 1);
  const int dec = std::max(0, digits - 1 - static_cast<int>(std::floor(std::log10(a))));
  return fmt::format("{:.{}f}", v, dec);
}
std::string ms(double seconds) { return std::isfinite(seconds) ? num(seconds * 1e3) : "—"; }

struct Options {
  bool quick = false;
  std::string study = "all";  ///< all | guidance | stream
  std::string out_md, plots_dir, data_dir, cli = HEC_CLI_PATH, datasets;
  int seeds = 5;
  int image_seeds = 0;     ///< simulated recordings per case of the image study (0: 40, --quick 2)
  int image_replicas = 0;  ///< simulated copies of each real image set (0: 200, --quick 3)
  std::vector<int> sizes = {10, 25, 50, 100, 200, 500, 1000, 2000, 10000};
};

struct SpeedRow {
  int n = 0;
  std::map<std::string, double> core;
  double core_rss = nan_v;
  double cli_s = nan_v, cli_rss = nan_v;
  std::vector<double> cv_s, cv_rss;
  std::vector<std::string> cv_note;
};

struct SelectionRow {
  std::size_t m = 0, k = 0;
  double brute_s = nan_v, scal_s = nan_v;
  double same = nan_v;
};

bench::GuidanceStudyOptions guidance_options(const Options& opt) {
  bench::GuidanceStudyOptions g;
  g.seeds = opt.quick ? 3 : std::max(20, opt.seeds);
  if (opt.quick) g.max_added = 12;
  return g;
}

bench::StreamStudyOptions stream_options(const Options& opt) {
  bench::StreamStudyOptions s;
  s.seeds = opt.quick ? 2 : 10;
  s.duration = opt.quick ? 12 : 30;
  s.cli = opt.cli;
  s.datasets = opt.datasets;
  s.work = (fs::path(opt.data_dir) / "work").string();
  fs::create_directories(s.work);
  return s;
}

/// One study alone (`--study guidance|stream`): its targets and section written to opt.out_md.
int write_study(const Options& opt, const std::string& title, const std::vector<bench::StudyTarget>& targets,
                const std::string& markdown, double t0) {
  std::string md = "# " + title + "\n\n| target | measured | met |\n|---|---|---|\n";
  for (const auto& t : targets) md += fmt::format("| {} | {} | {} |\n", t.what, t.measured, t.met ? "yes" : "**no**");
  md += "\n" + markdown;
  std::ofstream(opt.out_md) << md;
  fmt::print("wrote {} ({:.0f} s)\n", opt.out_md, now_s() - t0);
  return 0;
}

bench::ImageStudyOptions image_options(const Options& opt) {
  bench::ImageStudyOptions s;
  s.seeds = opt.image_seeds > 0 ? opt.image_seeds : opt.quick ? 2 : 40;
  s.replicas = opt.image_replicas > 0 ? opt.image_replicas : opt.quick ? 3 : 200;
  s.cli = opt.cli;
  s.datasets = opt.datasets;
  s.work = (fs::path(opt.data_dir) / "work" / "image").string();
  return s;
}

int run_image_only(const Options& opt) {
  const double t0 = now_s();
  const auto r = bench::run_image_study(image_options(opt));
  return write_study(opt, "Image criterion study (hec_bench --study image)", r.targets, r.markdown, t0);
}

int run_stream_only(const Options& opt) {
  const double t0 = now_s();
  const auto r = bench::run_stream_study(stream_options(opt));
  return write_study(opt, "Stream study (hec_bench --study stream)", r.targets, r.markdown, t0);
}

bench::RemountStudyOptions remount_options(const Options& opt) {
  bench::RemountStudyOptions r;
  r.trials = opt.quick ? 40 : 400;
  if (opt.quick) r.recalibration_seeds = 4;
  r.aesop_seeds = opt.quick ? 2 : 8;
  r.cli = opt.cli;
  r.work = (fs::path(opt.data_dir) / "work").string();
  fs::create_directories(r.work);
  return r;
}

int run_remount_only(const Options& opt) {
  const double t0 = now_s();
  const auto r = bench::run_remount_study(remount_options(opt));
  return write_study(opt, "Re-mount study (hec_bench --study remount)", r.targets, r.markdown, t0);
}

bench::TargetStudyOptions target_options(const Options& opt) {
  bench::TargetStudyOptions t;
  t.seeds = opt.quick ? 1 : 20;
  t.cli = opt.cli;
  t.work = (fs::path(opt.data_dir) / "work" / "targets").string();
  return t;
}

int run_targets_only(const Options& opt) {
  const double t0 = now_s();
  const auto r = bench::run_target_study(target_options(opt));
  return write_study(opt, "Target study (hec_bench --study targets)", r.targets, r.markdown, t0);
}

int run_guidance_only(const Options& opt) {
  const double t0 = now_s();
  const auto r = bench::run_guidance_study(guidance_options(opt));
  return write_study(opt, "Guidance study (hec_bench --study guidance)", r.targets, r.markdown, t0);
}

/// Results of the accuracy study: per case (simulated, then real), a cell per method row.
struct AccuracyStudy {
  std::size_t seeds = 0;
  std::vector<std::string> rows;
  std::vector<std::pair<std::string, std::map<std::string, Cell>>> results;
  std::vector<RealSet> reals;
};

/// The case with the camera's depth noise 4x its lateral noise (issue 34, part 3).
constexpr std::string_view depth_noise_case = "clean, camera depth noise 4x its lateral noise (55 frames)";

/// Simulated cases with known truth over seeds 1..opt.seeds, and the real data sets.
AccuracyStudy run_accuracy(const Options& opt, const fs::path& work) {
  AccuracyStudy acc;
  std::vector<std::uint64_t> seeds;
  for (int s = 1; s <= opt.seeds; ++s) seeds.push_back(std::uint64_t(s));
  acc.seeds = seeds.size();
  fmt::print("accuracy study: {} seeds per cell\n", seeds.size());
  std::vector<Case> cases;
  auto base = [](int n) {
    SimulationOptions o;
    o.frames = n;
    return o;
  };
  cases.push_back({"clean (endoscope, 100 frames, default noise)", base(100)});
  {
    SimulationOptions o = base(100);
    o.camera_rotation_noise_deg = 0.002 / deg;
    o.camera_translation_noise = 5;
    o.robot_rotation_noise_deg = 0.001 / deg;
    o.robot_translation_noise = 1;
    cases.push_back({"OpenCV test noise (100 frames)", o});
  }
  for (double f : {0.1, 0.2, 0.3}) {
    SimulationOptions o = base(100);
    o.spike_fraction = f;
    cases.push_back({fmt::format("{:.0f} % spike frames (100 frames)", f * 100), o});
  }
  for (double a : {5.0, 10.0, 20.0}) {
    SimulationOptions o = base(100);
    o.mode = SimulationMode::cone;
    o.cone_half_angle_deg = a;
    cases.push_back({fmt::format("cone of axes {:.0f} deg (100 frames)", a), o});
  }
  for (int n : {55, 100, 300})
    cases.push_back({fmt::format("endoscope path, {} frames (ALF-like)", n), alf_like_options(n, 1)});
  {
    // PnP's depth is its least certain direction: the camera's translation noise 4x along its axis.
    SimulationOptions o = base(55);
    o.camera_depth_noise_factor = 4;
    // A gain of a few per cent over OpenCV's best: 100 seeds of its own, so that it is not their draw.
    cases.push_back({std::string(depth_noise_case), o, opt.quick ? 3 : 100});
  }

  acc.rows = all_rows();
  auto& results = acc.results;
  for (const auto& c : cases) {
    fmt::print("  {}\n", c.name);
    std::fflush(stdout);
    std::vector<std::uint64_t> own;
    for (int k = 0; k < c.seeds; ++k) own.push_back(1001 + std::uint64_t(k));
    results.emplace_back(c.name, run_case(c, c.seeds ? own : seeds));
  }
  acc.reals = real_sets(opt.cli, opt.datasets, work);
  for (const auto& r : acc.reals) {
    fmt::print("  {}{}\n", r.name, r.session ? "" : " (not available)");
    results.emplace_back("real: " + r.name, run_real(r));
  }
  return acc;
}

/// Results of the speed study: a row per session size, and the tool's start-up.
/// The browser build against the native library, both in-process (tests/web/bench.mjs), one
/// size: each repetition times both, one right after the other.
struct WasmRow {
  int n = 0;
  std::vector<double> native_ms, wasm_ms, ratio;
};

struct SpeedStudy {
  std::vector<SpeedRow> rows;
  double idle_mb = nan_v, spawn_floor_mb = nan_v, startup_s = nan_v;
  std::vector<WasmRow> wasm;
  std::string wasm_note;  ///< why the browser build was not measured
};

/// tests/web/bench.mjs at 100 and 1000 frames, repeated; needs node and the browser build
/// (build-web/site, `make web`).
void run_wasm(const Options& opt, SpeedStudy& sp) {
  const std::string script = std::string(HEC_SOURCE_DIR) + "/tests/web/bench.mjs",
                    site = std::string(HEC_SOURCE_DIR) + "/build-web/site";
  if (!fs::exists(site + "/hec.wasm") || !fs::exists("/usr/bin/node")) {
    sp.wasm_note = "not measured: no browser build in build-web/site (make web) or no node";
    return;
  }
  for (const int n : {100, 1000}) {
    fmt::print("wasm: n = {}\n", n);
    std::fflush(stdout);
    WasmRow row;
    row.n = n;
    for (int rep = 0; rep < (opt.quick ? 2 : 6); ++rep) {
      const ChildRun c = run_child({"/usr/bin/env", "HEC_CLI=" + opt.cli, "HEC_SITE=" + site, "/usr/bin/node", script,
                                    "--frames", std::to_string(n), "--runs", opt.quick ? "10" : "40"},
                                   true);
      std::smatch native, wasm;
      static const std::regex native_re(R"(native in-process:\s+([0-9.]+) ms)"),
          wasm_re(R"(wasm calibrate\(\):\s+([0-9.]+) ms)");
      if (c.exit_code != 0 || !std::regex_search(c.out, native, native_re) ||
          !std::regex_search(c.out, wasm, wasm_re)) {
        sp.wasm_note = fmt::format("tests/web/bench.mjs failed at {} frames (exit {})", n, c.exit_code);
        return;
      }
      row.native_ms.push_back(std::stod(native[1]));
      row.wasm_ms.push_back(std::stod(wasm[1]));
      row.ratio.push_back(row.wasm_ms.back() / row.native_ms.back());
    }
    sp.wasm.push_back(row);
  }
}

/// Each size in its own child process: the core stages, the whole `hec calibrate` process, and
/// OpenCV's methods (skipped once their quadratic growth predicts too much time or memory).
SpeedStudy run_speed(const Options& opt, const std::string& self, const fs::path& work) {
  SpeedStudy sp;
  sp.idle_mb = get(parse_probe(run_child({self, "--probe", "idle"}, true).out), "peak_mb");
  // Start-up of the tool alone: `hec --help`.
  std::vector<double> startup_walls;
  for (int rep = 0; rep < 6; ++rep) {
    const auto r = parse_probe(run_child({self, "--spawn", opt.cli, "--help"}, true).out);
    if (rep > 0) startup_walls.push_back(get(r, "wall_s"));
  }
  sp.startup_s = median(startup_walls);
  std::vector<double> last_cv_s(cv_methods.size(), nan_v), last_cv_rss(cv_methods.size(), nan_v);
  int last_n = 0;
  const double cv_time_limit = opt.quick ? 3 : 35, cv_rss_limit_mb = 6000;
  for (const int n : opt.sizes) {
    fmt::print("speed: n = {}\n", n);
    std::fflush(stdout);
    SpeedRow row;
    row.n = n;
    const ChildRun core = run_child({self, "--probe", "core", std::to_string(n), opt.quick ? "quick" : "full"}, true);
    row.core = parse_probe(core.out);
    row.core_rss = get(row.core, "peak_mb");
    // Whole process: `hec calibrate S.json --json`, median of repetitions.
    const auto s = speed_session(n, 1);
    Session session;
    session.length_unit = "mm";
    session.setup = s.setup;
    session.frames = frames_from_observations(s.frames);
    session.ground_truth = GroundTruth{s.truth_X(), s.truth_Y(), std::nullopt};
    const fs::path file = work / fmt::format("speed-{}.json", n);
    std::ofstream(file) << to_json(session);
    std::vector<double> walls;
    double rss = 0, spent = 0;
    const int max_reps = opt.quick ? 3 : 9;
    for (int rep = 0; rep <= max_reps && (rep < 4 || spent < 3); ++rep) {
      const auto r = parse_probe(run_child({self, "--spawn", opt.cli, "calibrate", file.string(), "--json"}, true).out);
      if (get(r, "exit") != 0) {
        fmt::print(stderr, "hec_bench: hec calibrate failed on {} frames (exit {})\n", n, get(r, "exit"));
        break;
      }
      if (rep > 0) walls.push_back(get(r, "wall_s"));  // rep 0 warms the file cache
      spent += get(r, "wall_s");
      rss = std::max(rss, get(r, "maxrss_mb"));
      sp.spawn_floor_mb = get(r, "floor_mb");
    }
    row.cli_s = median(walls);
    row.cli_rss = rss;
    // OpenCV, skipped once the quadratic growth predicts too much time or memory.
    for (std::size_t j = 0; j < cv_methods.size(); ++j) {
      const double grow = last_n ? double(n) * double(n) / (double(last_n) * double(last_n)) : 1;
      if (std::isfinite(last_cv_s[j]) && last_cv_s[j] * grow > cv_time_limit) {
        row.cv_s.push_back(nan_v);
        row.cv_rss.push_back(nan_v);
        row.cv_note.push_back(fmt::format("skipped: predicted {:.0f} s", last_cv_s[j] * grow));
        last_cv_s[j] = last_cv_s[j] * grow;
        continue;
      }
      if (std::isfinite(last_cv_rss[j]) && last_cv_rss[j] * grow > cv_rss_limit_mb) {
        row.cv_s.push_back(nan_v);
        row.cv_rss.push_back(nan_v);
        row.cv_note.push_back(fmt::format("skipped: predicted {:.0f} MB", last_cv_rss[j] * grow));
        last_cv_rss[j] = last_cv_rss[j] * grow;
        continue;
      }
      const ChildRun c = run_child(
          {self, "--probe", "opencv", std::to_string(j), std::to_string(n), opt.quick ? "quick" : "full"}, true);
      const auto m = parse_probe(c.out);
      row.cv_s.push_back(c.exit_code == 0 ? get(m, "time_s") : nan_v);
      row.cv_rss.push_back(c.exit_code == 0 ? get(m, "peak_mb") : nan_v);
      row.cv_note.push_back(c.exit_code == 0 ? "" : fmt::format("failed (exit {})", c.exit_code));
      last_cv_s[j] = row.cv_s.back();
      last_cv_rss[j] = row.cv_rss.back();
    }
    last_n = n;
    sp.rows.push_back(row);
  }
  return sp;
}

/// Scalable against brute-force pair selection, by motion count m and by pair count k.
struct SelectionStudy {
  std::vector<SelectionRow> by_motions, by_pairs;
};

SelectionStudy run_selection(const Options& opt) {
  SelectionStudy sel;
  auto& sel_m = sel.by_motions;
  auto& sel_k = sel.by_pairs;
  {
    const auto s = speed_session(opt.quick ? 500 : 2000, 1);
    const auto motions_all = build_motions(s.frames, s.setup, MotionGraph::all_pairs, 10 * deg, 170 * deg, 0);
    std::vector<Vector3<double>> axes_all;
    for (const auto& m : motions_all) axes_all.push_back(m.camera_axis);
    const Budget b{opt.quick ? 0.2 : 0.6, 3, 15};
    // (a) growing motion count m at the pipeline's pair cap k = 2000: an evenly spread subset.
    std::vector<std::size_t> ms_ = {1000, 2000, 5000, 10000, 20000, 50000, 100000};
    if (!opt.quick) ms_.push_back(200000);
    for (const std::size_t m : ms_) {
      if (m > axes_all.size()) break;
      std::vector<Vector3<double>> axes;
      for (std::size_t j = 0; j < m; ++j) axes.push_back(axes_all[j * axes_all.size() / m]);
      SelectionRow r;
      r.m = m;
      r.k = 2000;
      std::vector<MotionPair> a, bsel;
      r.scal_s = measure([&] { bsel = select_pairs_scalable(axes, r.k); }, b);
      if (0.5 * double(m) * double(m) <= (opt.quick ? 2e7 : 2.1e8)) {
        r.brute_s = measure([&] { a = select_pairs_brute_force(axes, r.k); }, Budget{b.seconds, 1, 5});
        r.same = a == bsel ? 1 : 0;
      }
      sel_m.push_back(r);
    }
    // (b) growing pair count k at m = 20000 motions.
    std::vector<Vector3<double>> axes;
    const std::size_t m = std::min<std::size_t>(20000, axes_all.size());
    for (std::size_t j = 0; j < m; ++j) axes.push_back(axes_all[j * axes_all.size() / m]);
    for (const std::size_t k : {250u, 500u, 1000u, 2000u, 4000u, 8000u, 16000u, 32000u, 64000u}) {
      SelectionRow r;
      r.m = m;
      r.k = k;
      std::vector<MotionPair> a, bsel;
      r.scal_s = measure([&] { bsel = select_pairs_scalable(axes, k); }, b);
      if (k == 2000 || k == 64000) {
        r.brute_s = measure([&] { a = select_pairs_brute_force(axes, k); }, Budget{b.seconds, 1, 3});
        r.same = a == bsel ? 1 : 0;
      }
      sel_k.push_back(r);
    }
  }
  return sel;
}

/// The gnuplot data files in opt.data_dir and the plots (bench/plots.gp) in opt.plots_dir;
/// false when gnuplot failed.
bool write_plots(const Options& opt, const AccuracyStudy& acc, const SpeedStudy& sp, const SelectionStudy& sel) {
  const auto& rows = acc.rows;
  const auto& results = acc.results;
  const auto& speed = sp.rows;
  const auto& sel_m = sel.by_motions;
  const auto& sel_k = sel.by_pairs;
  const fs::path dd = opt.data_dir;
  {
    // Accuracy by spike fraction: the clean case (0 %) and the three spike cases.
    std::ofstream f(dd / "spikes.dat");
    f << "# spike% rotation error (deg) per row: " << fmt::format("{}", fmt::join(rows, " | ")) << "\n";
    const std::vector<std::pair<double, std::size_t>> idx = {{0, 0}, {10, 2}, {20, 3}, {30, 4}};
    for (const auto& [pct, i] : idx) {
      f << pct;
      for (const auto& r : rows) {
        const auto it = results[i].second.find(r);
        f << ' ' << (it == results[i].second.end() ? nan_v : it->second.summary().rot_deg);
      }
      f << '\n';
    }
  }
  {
    std::ofstream f(dd / "speed.dat");
    f << "# n preselect brute scalable ransac solve refine calibrate(in-process) hec-calibrate(process)";
    for (const auto& m : cv_methods) f << ' ' << m.name;
    f << " | peak MB: core-probe hec-process";
    for (const auto& m : cv_methods) f << ' ' << m.name;
    f << '\n';
    for (const auto& r : speed) {
      f << r.n;
      for (const char* k : {"preselect_s", "brute_s", "scalable_s", "ransac_s", "solve_s", "refine_s", "calibrate_s"})
        f << ' ' << get(r.core, k) * 1e3;
      f << ' ' << r.cli_s * 1e3;
      for (double v : r.cv_s) f << ' ' << v * 1e3;
      f << ' ' << r.core_rss << ' ' << r.cli_rss;
      for (double v : r.cv_rss) f << ' ' << v;
      f << '\n';
    }
  }
  {
    std::ofstream f(dd / "selection_m.dat");
    f << "# motions pairs brute_ms scalable_ms\n";
    for (const auto& r : sel_m) f << r.m << ' ' << r.k << ' ' << r.brute_s * 1e3 << ' ' << r.scal_s * 1e3 << '\n';
    std::ofstream g(dd / "selection_k.dat");
    g << "# motions pairs brute_ms scalable_ms\n";
    for (const auto& r : sel_k) g << r.m << ' ' << r.k << ' ' << r.brute_s * 1e3 << ' ' << r.scal_s * 1e3 << '\n';
  }
  const std::string gp = std::string(HEC_SOURCE_DIR) + "/bench/plots.gp";
  const std::string plot_cmd =
      fmt::format("gnuplot -e \"datadir='{}'; outdir='{}'\" '{}'", dd.string(), opt.plots_dir, gp);
  const bool plotted = std::system(plot_cmd.c_str()) == 0;
  if (!plotted) fmt::print(stderr, "hec_bench: gnuplot failed; plots not updated ({})\n", plot_cmd);
  return plotted;
}

/// The targets of every study, each with what was measured in this run.
std::vector<bench::StudyTarget> all_targets(const AccuracyStudy& acc, const SpeedStudy& sp,
                                            const SelectionStudy& selection, const bench::GuidanceStudyResult& guidance,
                                            const bench::StreamStudyResult& streams,
                                            const bench::ImageStudyResult& images) {
  const auto& results = acc.results;
  const auto& speed = sp.rows;
  const auto& sel_m = selection.by_motions;
  const auto& sel_k = selection.by_pairs;
  auto summary = [&](std::size_t i, const std::string& row) {
    const auto it = results[i].second.find(row);
    return it == results[i].second.end() ? Err{} : it->second.summary();
  };
  auto best_cv = [&](std::size_t i, bool rotation) {
    double best = std::numeric_limits<double>::infinity();
    std::string name;
    for (const auto& m : cv_methods) {
      const Err e = summary(i, std::string("OpenCV ") + m.name);
      const double v = rotation ? e.rot_deg : e.trans_mm;
      if (std::isfinite(v) && v < best) {
        best = v;
        name = m.name;
      }
    }
    return std::pair<double, std::string>{best, name};
  };
  auto speed_at = [&](int n) -> const SpeedRow* {
    for (const auto& r : speed)
      if (r.n == n) return &r;
    return nullptr;
  };
  std::vector<bench::StudyTarget> targets;
  for (const auto& t : guidance.targets) targets.push_back({t.what, t.measured, t.met});
  for (const auto& t : streams.targets) targets.push_back({t.what, t.measured, t.met});
  for (const auto& t : images.targets) targets.push_back({t.what, t.measured, t.met});
  {
    const Err r = summary(3, "hec robust"), o = summary(3, "oracle");
    const auto [cvr, cvrn] = best_cv(3, true);
    const auto [cvt, cvtn] = best_cv(3, false);
    targets.push_back({"20 % spikes: error within 1.1x of the oracle",
                       fmt::format("rotation {}x, translation {}x of the oracle ({})", num(r.rot_deg / o.rot_deg),
                                   num(r.trans_mm / o.trans_mm), results[3].second.at("oracle").note),
                       r.rot_deg <= 1.1 * o.rot_deg && r.trans_mm <= 1.1 * o.trans_mm});
    targets.push_back({"20 % spikes: at least 5x lower error than the best OpenCV method",
                       fmt::format("rotation {}x lower than {}, translation {}x lower than {}", num(cvr / r.rot_deg),
                                   cvrn, num(cvt / r.trans_mm), cvtn),
                       cvr >= 5 * r.rot_deg && cvt >= 5 * r.trans_mm});
  }
  for (std::size_t i = 0; i < results.size(); ++i)
    if (results[i].first == depth_noise_case) {
      const Err r = summary(i, "hec robust");
      const auto [cvr, cvrn] = best_cv(i, true);
      const auto [cvt, cvtn] = best_cv(i, false);
      targets.push_back(
          {"clean data with the camera's depth noise 4x: at most the best OpenCV method in both",
           fmt::format("rotation {} vs {} deg ({}: {}x), translation {} vs {} mm ({}: {}x)", num(r.rot_deg), num(cvr),
                       cvrn, num(r.rot_deg / cvr), num(r.trans_mm), num(cvt), cvtn, num(r.trans_mm / cvt)),
           r.rot_deg <= cvr && r.trans_mm <= cvt});
    }
  {
    const Err r = summary(0, "hec robust");
    const auto [cvr, cvrn] = best_cv(0, true);
    const auto [cvt, cvtn] = best_cv(0, false);
    targets.push_back({"clean data: no worse than the best OpenCV method",
                       fmt::format("rotation {} vs {} deg ({}), translation {} vs {} mm ({})", num(r.rot_deg), num(cvr),
                                   cvrn, num(r.trans_mm), num(cvt), cvtn),
                       r.rot_deg <= cvr && r.trans_mm <= cvt});
  }
  if (const SpeedRow* r = speed_at(1000)) {
    targets.push_back(
        {"`hec calibrate` process, 1000 frames: under 1 s", fmt::format("{} ms", ms(r->cli_s)), r->cli_s < 1});
    const double park = r->cv_s[1];
    targets.push_back({"`hec calibrate` process, 1000 frames: at most 1/4 of OpenCV Park's time",
                       fmt::format("{} of Park's {} ms", num(r->cli_s / park), ms(park)), r->cli_s <= 0.25 * park});
    const double sel = get(r->core, "all_pairs") <= 4e6 ? get(r->core, "brute_s") : get(r->core, "scalable_s");
    const double core = sel + get(r->core, "ransac_s") + get(r->core, "refine_s");
    targets.push_back({"core, 1000 frames: pair selection + RANSAC + refinement under 1 s",
                       fmt::format("{} ms (the pipeline picks {} selection)", ms(core),
                                   get(r->core, "all_pairs") <= 4e6 ? "brute-force" : "scalable"),
                       core < 1});
  }
  // Speed at every size (issue 16): whole process, in-process call against OpenCV Park's.
  for (const auto& [n, limit_ms] :
       {std::pair{25, 8.0}, std::pair{100, 20.0}, std::pair{1000, 100.0}, std::pair{10000, 400.0}})
    if (const SpeedRow* r = speed_at(n))
      targets.push_back({fmt::format("`hec calibrate` process, {} frames: at most {} ms", n, limit_ms),
                         fmt::format("{} ms", ms(r->cli_s)), r->cli_s * 1e3 <= limit_ms});
  // The input doctor inside calibrate() (issue 30): at most 10 % of it at 100 frames, at most
  // 20 ms at 10000.
  if (const SpeedRow* r = speed_at(100))
    targets.push_back(
        {"input doctor, 100 frames: at most 10 % of calibrate() in-process",
         fmt::format("{} ms of {} ms ({} %); a misread session {} ms", ms(get(r->core, "doctor_s")),
                     ms(get(r->core, "calibrate_s")), num(100 * get(r->core, "doctor_s") / get(r->core, "calibrate_s")),
                     ms(get(r->core, "doctor_misread_s"))),
         get(r->core, "doctor_s") <= 0.1 * get(r->core, "calibrate_s")});
  if (const SpeedRow* r = speed_at(10000))
    targets.push_back({"input doctor, 10000 frames: at most 20 ms",
                       fmt::format("{} ms; a misread session {} ms", ms(get(r->core, "doctor_s")),
                                   ms(get(r->core, "doctor_misread_s"))),
                       get(r->core, "doctor_s") <= 0.02});
  if (const SpeedRow* r = speed_at(10000))
    targets.push_back({"`hec calibrate` process, 10000 frames: peak memory at most 64 MB",
                       fmt::format("{} MB", num(r->cli_rss)), r->cli_rss <= 64});
  if (const SpeedRow* r = speed_at(100))
    targets.push_back({"`hec calibrate` process, 100 frames: at most 0.5x OpenCV Park's in-process call",
                       fmt::format("{}x of Park's {} ms", num(r->cli_s / r->cv_s[1]), ms(r->cv_s[1])),
                       r->cli_s <= 0.5 * r->cv_s[1]});
  {
    std::string cells;
    bool all = true;
    int compared = 0;
    for (const auto& r : speed) {
      if (!std::isfinite(r.cv_s[1])) continue;
      const double ratio = get(r.core, "calibrate_s") / r.cv_s[1];
      cells += fmt::format("{}{}: {}x", cells.empty() ? "" : ", ", r.n, num(ratio));
      all = all && ratio <= 1;
      ++compared;
    }
    targets.push_back({"calibrate() in-process: at most OpenCV Park's time at every size (10 frames up)",
                       "calibrate() / Park: " + cells, all && compared > 0});
  }
  {
    std::string cells = sp.wasm_note;
    bool met = !sp.wasm.empty();
    for (const auto& r : sp.wasm) {
      const double ratio = median(r.ratio);
      cells += fmt::format("{}{} frames: {}x", cells.empty() ? "" : ", ", r.n, num(ratio));
      met = met && ratio <= 1.5;
    }
    targets.push_back({"browser build (wasm) within 1.5x of native, both in-process, at 100 and 1000 frames",
                       cells + " (median over repetitions)", met});
  }
  if (const SpeedRow* r = speed_at(100)) {
    targets.push_back(
        {"`hec calibrate` process, 100 frames: under 150 ms", fmt::format("{} ms", ms(r->cli_s)), r->cli_s < 0.15});
    const double sel = get(r->core, "all_pairs") <= 4e6 ? get(r->core, "brute_s") : get(r->core, "scalable_s");
    const double core = sel + get(r->core, "ransac_s") + get(r->core, "refine_s");
    targets.push_back({"core, 100 frames: pair selection + RANSAC + refinement well under 50 ms",
                       fmt::format("{} ms", ms(core)), core < 0.05});
  }
  {
    bool same = true;
    int compared = 0;
    for (const auto& r : speed)
      if (std::isfinite(get(r.core, "same"))) {
        ++compared;
        same = same && get(r.core, "same") == 1;
      }
    for (const auto* v : {&sel_m, &sel_k})
      for (const auto& r : *v)
        if (std::isfinite(r.same)) {
          ++compared;
          same = same && r.same == 1;
        }
    targets.push_back({"scalable selection: same pairs as brute force",
                       fmt::format("identical in {} of {} comparisons", same ? compared : -1, compared),
                       same && compared > 0});
    // Log-log slope of time over pair count k (k >= 1000, where fixed costs no longer dominate).
    std::vector<double> x, y;
    for (const auto& r : sel_k)
      if (r.k >= 1000 && std::isfinite(r.scal_s) && r.scal_s > 0) {
        x.push_back(std::log(double(r.k)));
        y.push_back(std::log(r.scal_s));
      }
    double slope = nan_v;
    if (x.size() >= 2) {
      const double mx = mean(x), my = mean(y);
      double sxy = 0, sxx = 0;
      for (std::size_t j = 0; j < x.size(); ++j) {
        sxy += (x[j] - mx) * (y[j] - my);
        sxx += (x[j] - mx) * (x[j] - mx);
      }
      slope = sxy / sxx;
    }
    targets.push_back({"scalable selection: near-linear growth in the number of selected pairs",
                       fmt::format("time ~ k^{} for k = 1000..64000 at {} motions", num(slope, 2),
                                   sel_k.empty() ? 0 : sel_k.front().m),
                       std::isfinite(slope) && slope < 1.3});
  }
  return targets;
}

/// docs/benchmarks.md: the run's facts, the targets, then each study's tables and plots.
std::string benchmarks_markdown(const Options& opt, double wall_s, const std::vector<bench::StudyTarget>& targets,
                                const AccuracyStudy& acc, const SpeedStudy& sp, const SelectionStudy& sel,
                                const bench::GuidanceStudyResult& guidance, const bench::StreamStudyResult& streams,
                                const bench::ImageStudyResult& images, const bench::RemountStudyResult& remount,
                                const bench::TargetStudyResult& coded, bool plotted) {
  const auto& rows = acc.rows;
  const auto& results = acc.results;
  const auto& reals = acc.reals;
  const auto& speed = sp.rows;
  const auto& sel_m = sel.by_motions;
  const auto& sel_k = sel.by_pairs;
  std::string md;
  auto w = [&](const std::string& s) { md += s; };
  const std::string commit = shell_line(fmt::format("git -C '{}' rev-parse --short HEAD 2>/dev/null", HEC_SOURCE_DIR));
  // The program's own outputs (this file and the plots, written just before) do not count.
  const std::string dirty =
      shell_line(fmt::format("git -C '{}' status --porcelain --untracked-files=no -- . ':!docs/benchmarks.md' "
                             "':!docs/plots' 2>/dev/null | head -1",
                             HEC_SOURCE_DIR));
  char date[64];
  const std::time_t tt = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M %Z", std::localtime(&tt));
  const std::string cv_names = [] {
    std::string s;
    for (const auto& m : cv_methods) s += std::string(s.empty() ? "" : ", ") + m.name;
    return s;
  }();
  w("# Benchmarks: hec next to OpenCV's calibrateHandEye\n\n");
  w("Written by `bench/hec_bench` (`make bench`; `make bench-ci` is a bounded quick run). Every number\n"
    "below comes from one run of that program; ratios compare numbers measured in the same run on\n"
    "the same data. Plots: `bench/plots.gp` (gnuplot) from the program's data files.\n\n");
  w(fmt::format(
      "- Date: {}\n- Commit: {}{}\n- Machine: {} x {} (nproc = {})\n- Mode: {}\n- Wall time of the run: {:.0f} s\n\n",
      date, commit.empty() ? "unknown" : commit, dirty.empty() ? "" : " (working tree with uncommitted changes)",
      sysconf(_SC_NPROCESSORS_ONLN), cpu_model(), sysconf(_SC_NPROCESSORS_ONLN),
      opt.quick ? "quick (`--quick`: fewer seeds, sizes and repetitions)" : "full", wall_s));
  w("**Noise warning.** The machine has 2 cores shared with other work (compilers) while these numbers\n"
    "were taken; timings are medians of repetitions, but single cells can still be off by tens of per\n"
    "cent. Accuracy numbers are deterministic (fixed seeds).\n\n");

  w("## Targets\n\n| target | measured | met |\n|---|---|---|\n");
  for (const auto& t : targets) w(fmt::format("| {} | {} | {} |\n", t.what, t.measured, t.met ? "yes" : "**no**"));

  w(fmt::format(
      "\n## Accuracy\n\nSimulated sessions (`hec.simulate`, millimetres) with known truth, seeds 1..{} per cell;\n"
      "errors of X = hand_T_camera (base_T_camera for MoveIt) as the MEAN over the seeds, times as the\n"
      "median over the seeds of one call each (after a warm-up call). Default noise: camera 0.03 deg /\n"
      "0.1 mm, robot 0.02 deg / 0.1 mm (per axis); OpenCV test noise: camera 0.002 rad / 5 mm, robot\n"
      "0.001 rad / 1 mm. Spikes: 2 deg / 5 mm on the robot pose at the frames where the motion turns.\n"
      "ALF-like paths: one sweep through 6 waypoints with 10 % spikes (`alf_like_options`).\n"
      "Rows: `hec robust` is `hec calibrate`'s default (pre-selection, best pairs, RANSAC, joint\n"
      "refinement); `best-pairs` skips RANSAC; `temporal` uses consecutive frames only; the OpenCV\n"
      "methods ({}) get all frames (translations in metres, the unit of OpenCV's own tests) and use\n"
      "all n(n-1)/2 motion pairs. The **oracle** is the best of hec best-pairs, hec all-pairs and\n"
      "the five OpenCV methods when given only the true inlier frames (lowest mean rotation error;\n"
      "the table below names it) — the floor a robust method can reach. Real data sets are compared\n"
      "against their authors' documented results (themselves estimates, so no method reaches 0);\n"
      "they have no oracle.\n\n",
      acc.seeds, cv_names));
  auto table = [&](const std::string& title, const std::function<std::string(const Err&)>& value) {
    w("### " + title + "\n\n| case |");
    for (const auto& r : rows) w(" " + r + " |");
    w("\n|---|");
    for (std::size_t j = 0; j < rows.size(); ++j) w("---|");
    w("\n");
    for (const auto& [name, cells] : results) {
      w("| " + name + " |");
      for (const auto& r : rows) {
        const auto it = cells.find(r);
        w(" " + (it == cells.end() ? std::string("—") : value(it->second.summary())) + " |");
      }
      w("\n");
    }
    w("\n");
  };
  table("Rotation error (deg)", [](const Err& e) { return num(e.rot_deg); });
  table("Translation error (mm)", [](const Err& e) { return num(e.trans_mm); });
  table("Time per call (ms)", [](const Err& e) { return ms(e.time_s); });
  w("Oracle's method per case: ");
  {
    std::vector<std::string> parts;
    for (const auto& [name, cells] : results)
      if (cells.count("oracle")) parts.push_back(fmt::format("{}: {}", name, cells.at("oracle").note));
    w(fmt::format("{}.\n\n", fmt::join(parts, "; ")));
  }
  for (const auto& r : reals)
    w(fmt::format("- {}: {}{}\n", r.name, r.note, r.session ? "" : " — **not available** (import/detection failed)"));
  w(fmt::format(
      "\nOn the eye-to-hand sets OpenCV {}'s Tsai, Horaud and Daniilidis land 110-180 deg off. This is the OpenCV\n"
      "problem reported as opencv/opencv#24871, where only Park and Andreff work in all cases; the fix proposed there\n"
      "(#24896) gives the quaternions of each motion pair the same sign for Horaud and Daniilidis and drops pairs of "
      "small\n"
      "rotation for Tsai.\n\n",
      CV_VERSION));
  w("![rotation error by spike fraction](plots/accuracy_spikes.svg)\n\n");

  w(fmt::format(
      "## Speed and scaling\n\nEndoscope sessions with 10 % spikes at n frames. Each n runs in a fresh child process\n"
      "(peak memory: the probe's own VmHWM; a probe that only starts up peaks at {:.0f} MB, which is\n"
      "included; for `hec calibrate` the wait4 ru_maxrss under a fresh spawner, floor {:.0f} MB).\n"
      "Stages as `calibrate()` runs them with its defaults: pre-selection builds the relative motions\n"
      "(capped at 20000 by spread frame offsets) and keeps camera rotations of 10..170 deg; pair rating +\n"
      "selection picks min(2000, 30 %) pairs, by brute force and by the scalable ball-tree search (the\n"
      "pipeline uses brute force up to 4e6 candidate pairs); RANSAC; the linear Daniilidis solve on the\n"
      "inliers; the joint X/Y refinement. `calibrate()` is the whole in-process call; `hec calibrate` is\n"
      "the whole process (`hec calibrate S.json --json`: start-up, JSON parse, calibration, output),\n"
      "median wall time of repeated runs. OpenCV's methods get the same frames. Times in ms.\n\n",
      sp.idle_mb, sp.spawn_floor_mb));
  w("| n | motions | pre-selection | brute force | scalable | same | RANSAC (samples) | linear solve | refinement | "
    "calibrate() | `hec calibrate` |");
  for (const auto& m : cv_methods) w(fmt::format(" OpenCV {} |", m.name));
  w("\n|---|---|---|---|---|---|---|---|---|---|---|");
  for (std::size_t j = 0; j < cv_methods.size(); ++j) w("---|");
  w("\n");
  for (const auto& r : speed) {
    const double same = get(r.core, "same");
    w(fmt::format("| {} | {} | {} | {} | {} | {} | {} ({}) | {} | {} | {} | {} |", r.n, get(r.core, "motions"),
                  ms(get(r.core, "preselect_s")), ms(get(r.core, "brute_s")), ms(get(r.core, "scalable_s")),
                  std::isfinite(same) ? (same == 1 ? "yes" : "**no**") : "—", ms(get(r.core, "ransac_s")),
                  get(r.core, "ransac_samples"), ms(get(r.core, "solve_s")), ms(get(r.core, "refine_s")),
                  ms(get(r.core, "calibrate_s")), ms(r.cli_s)));
    for (std::size_t j = 0; j < r.cv_s.size(); ++j)
      w(" " + (std::isfinite(r.cv_s[j]) ? ms(r.cv_s[j]) : r.cv_note[j]) + " |");
    w("\n");
  }
  w(
      fmt::format("\nStart-up of the tool alone (`hec --help`, median): {} ms, included in every `hec calibrate` "
                  "time above.\n",
                  ms(sp.startup_s)));
  w("\nRatios in this run (OpenCV method time / `hec calibrate` process time):\n\n| n |");
  for (const auto& m : cv_methods) w(fmt::format(" {} |", m.name));
  w("\n|---|");
  for (std::size_t j = 0; j < cv_methods.size(); ++j) w("---|");
  w("\n");
  for (const auto& r : speed) {
    w(fmt::format("| {} |", r.n));
    for (double v : r.cv_s) w(" " + (std::isfinite(v) ? num(v / r.cli_s) + "x" : std::string("—")) + " |");
    w("\n");
  }
  w("\n### Memory peak (MB, per child process)\n\n| n | core stages (probe) | `hec calibrate` |");
  for (const auto& m : cv_methods) w(fmt::format(" OpenCV {} |", m.name));
  w("\n|---|---|---|");
  for (std::size_t j = 0; j < cv_methods.size(); ++j) w("---|");
  w("\n");
  for (const auto& r : speed) {
    w(fmt::format("| {} | {} | {} |", r.n, num(r.core_rss), num(r.cli_rss)));
    for (double v : r.cv_rss) w(" " + (std::isfinite(v) ? num(v) : std::string("—")) + " |");
    w("\n");
  }
  w("\n### Browser build against native\n\n`tests/web/bench.mjs`: the page's `calibrate(text)` (parse, "
    "calibrate with the defaults, result JSON) in node against the same three steps in-process natively "
    "(`hec_bench --probe session`), on one simulated session with 5 % spikes, each repetition timing both one "
    "right after the other. Medians in ms; the ratio is the median of the repetitions' ratios.\n\n");
  if (!sp.wasm_note.empty()) w(sp.wasm_note + "\n");
  if (!sp.wasm.empty()) {
    w("| frames | repetitions | native | wasm | wasm / native (range) |\n|---|---|---|---|---|\n");
    for (const auto& r : sp.wasm) {
      const auto [lo, hi] = std::minmax_element(r.ratio.begin(), r.ratio.end());
      w(fmt::format("| {} | {} | {} | {} | {} ({}-{}) |\n", r.n, r.ratio.size(), num(median(r.native_ms)),
                    num(median(r.wasm_ms)), num(median(r.ratio)), num(*lo), num(*hi)));
    }
  }
  w("\n![time per stage and whole process against n](plots/scaling.svg)\n\n"
    "![memory peak against n](plots/memory.svg)\n\n");

  w("### Pair selection: scalable against brute force\n\nMotions: an evenly spread subset of all pre-selected "
    "motions of one endoscope session (no motion cap). Times in ms (median).\n\n"
    "| motions m | pairs k | brute force | scalable | identical |\n|---|---|---|---|---|\n");
  for (const auto* v : {&sel_m, &sel_k})
    for (const auto& r : *v)
      w(fmt::format("| {} | {} | {} | {} | {} |\n", r.m, r.k, ms(r.brute_s), ms(r.scal_s),
                    std::isfinite(r.same) ? (r.same == 1 ? "yes" : "**no**") : "—"));
  w("\n![pair selection time](plots/selection.svg)\n\n");
  w(guidance.markdown);
  w(streams.markdown);
  w(images.markdown);
  w("\n" + remount.markdown);
  w("\n" + coded.markdown);
  if (!plotted) w("\n(gnuplot was not available in this run: the plots are from an earlier run.)\n");
  return md;
}

int run_all(const Options& opt) {
  const double t_start = now_s();
  const fs::path work = fs::path(opt.data_dir) / "work";
  fs::create_directories(work);
  fs::create_directories(opt.plots_dir);
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  if (!fs::exists(opt.cli)) {
    fmt::print(stderr, "hec_bench: the hec tool is missing at {} (build it first)\n", opt.cli);
    return 2;
  }
  const AccuracyStudy acc = run_accuracy(opt, work);
  SpeedStudy sp = run_speed(opt, self, work);
  run_wasm(opt, sp);
  fmt::print("pair selection scaling\n");
  const SelectionStudy sel = run_selection(opt);
  const bool plotted = write_plots(opt, acc, sp, sel);
  fmt::print("guidance study: {} seeds per scenario\n", guidance_options(opt).seeds);
  std::fflush(stdout);
  const bench::GuidanceStudyResult guidance = bench::run_guidance_study(guidance_options(opt));
  fmt::print("stream study\n");
  std::fflush(stdout);
  const bench::StreamStudyResult streams = bench::run_stream_study(stream_options(opt));
  fmt::print("image criterion study\n");
  std::fflush(stdout);
  const bench::ImageStudyResult images = bench::run_image_study(image_options(opt));
  fmt::print("re-mount study\n");
  std::fflush(stdout);
  const bench::RemountStudyResult remount = bench::run_remount_study(remount_options(opt));
  auto targets = all_targets(acc, sp, sel, guidance, streams, images);
  targets.insert(targets.end(), remount.targets.begin(), remount.targets.end());
  fmt::print("target study\n");
  std::fflush(stdout);
  const bench::TargetStudyResult coded = bench::run_target_study(target_options(opt));
  targets.insert(targets.end(), coded.targets.begin(), coded.targets.end());
  std::ofstream(opt.out_md) << benchmarks_markdown(opt, now_s() - t_start, targets, acc, sp, sel, guidance, streams,
                                                   images, remount, coded, plotted);
  fmt::print("wrote {} and plots in {} ({:.0f} s)\n", opt.out_md, opt.plots_dir, now_s() - t_start);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc > 2 && std::string(argv[1]) == "--spawn") {
    // Internal: run argv[2..] with stdout discarded; print its wall time, exit code and peak.
    const double floor = peak_mb();
    const ChildRun r = run_child(std::vector<std::string>(argv + 2, argv + argc), false);
    fmt::print("wall_s {}\nexit {}\nmaxrss_mb {}\nfloor_mb {}\n", r.wall_s, r.exit_code, r.maxrss_mb, floor);
    return 0;
  }
  CLI::App app{"hec_bench: accuracy and speed of hec next to OpenCV's calibrateHandEye; writes docs/benchmarks.md"};
  Options opt;
  opt.out_md = std::string(HEC_SOURCE_DIR) + "/docs/benchmarks.md";
  opt.plots_dir = std::string(HEC_SOURCE_DIR) + "/docs/plots";
  opt.data_dir = "bench-data";
  opt.datasets = std::string(HEC_SOURCE_DIR) + "/tests/data";
  std::vector<std::string> probe;
  app.add_flag("--quick", opt.quick, "Bounded run: 2 seeds, n up to 500, fewer repetitions");
  app.add_option("--out", opt.out_md, "Markdown file to write")->capture_default_str();
  app.add_option("--plots", opt.plots_dir, "Folder for the SVG plots")->capture_default_str();
  app.add_option("--data", opt.data_dir, "Folder for data files and temporary sessions")->capture_default_str();
  app.add_option("--cli", opt.cli, "The hec tool")->capture_default_str();
  app.add_option("--datasets", opt.datasets, "Folder of the real data sets")->capture_default_str();
  app.add_option("--seeds", opt.seeds, "Seeds per accuracy cell")->check(CLI::Range(1, 100));
  app.add_option("--image-replicas", opt.image_replicas,
                 "Simulated copies of each real image set in the image study (default 200)")
      ->check(CLI::Range(1, 10000));
  app.add_option("--image-seeds", opt.image_seeds, "Simulated recordings per case of the image study (default 40)")
      ->check(CLI::Range(1, 100));
  app.add_option("--sizes", opt.sizes, "Frame counts of the speed study")->check(CLI::Range(10, 10000));
  app.add_option("--study", opt.study, "all | guidance | stream | image | remount | targets (only that study)")
      ->check(CLI::IsMember({"all", "guidance", "stream", "image", "remount", "targets"}))
      ->capture_default_str();
  app.add_option("--probe", probe, "Internal: one measurement in this child process")->expected(1, 4);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  const bool seeds_given = app.count("--seeds") > 0, sizes_given = app.count("--sizes") > 0;
  if (!probe.empty()) {
    const Budget b = probe.back() == "quick" ? Budget{0.15, 2, 7} : Budget{0.5, 3, 25};
    try {
      if (probe[0] == "idle") {
        fmt::print("peak_mb {}\n", peak_mb());
        return 0;
      }
      if (probe[0] == "core" && probe.size() >= 2) return probe_core(std::stoi(probe[1]), b);
      if (probe[0] == "session" && probe.size() >= 2) return probe_session(probe[1], b);
      if (probe[0] == "opencv" && probe.size() >= 3) {
        const int m = std::stoi(probe[1]);
        if (m >= 0 && m < int(cv_methods.size())) return probe_opencv(m, std::stoi(probe[2]), b);
      }
    } catch (const std::exception& e) {
      fmt::print(stderr, "hec_bench: probe {}: {}\n", probe[0], e.what());
      return 1;
    }
    fmt::print(stderr, "hec_bench: --probe: unknown measurement '{}'\n", fmt::join(probe, " "));
    return 2;
  }
  if (opt.quick) {
    if (!seeds_given) opt.seeds = 2;
    if (!sizes_given) opt.sizes = {25, 50, 100, 200, 500};
  }
  try {
    return opt.study == "guidance"  ? run_guidance_only(opt)
           : opt.study == "stream"  ? run_stream_only(opt)
           : opt.study == "image"   ? run_image_only(opt)
           : opt.study == "remount" ? run_remount_only(opt)
           : opt.study == "targets" ? run_targets_only(opt)
                                    : run_all(opt);
  } catch (const std::exception& e) {
    fmt::print(stderr, "hec_bench: {}\n", e.what());
    return 1;
  }
}
