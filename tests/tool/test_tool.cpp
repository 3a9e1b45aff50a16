// End-to-end tests through the `hec` binary: importers on the real data sets in tests/data
// (results against the documented results of their authors, and against OpenCV), the bad-input
// list (exit status and message), unit invariance, simulate / calibrate / evaluate / experiment.

#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <opencv2/calib3d.hpp>
#include <nlohmann/json.hpp>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/eigen.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>
#include "support/ethz_asl.hpp"
#include "support/files.hpp"

import hec.session;

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string data_dir = HEC_SOURCE_DIR "/tests/data";
constexpr double degrees_per_radian = 180.0 / std::numbers::pi;

fs::path tmp_dir() {
  static const fs::path dir = [] {
    // One folder per process: the ctest entries of this program run side by side.
    fs::path d = fs::path(HEC_BINARY_DIR) / "tests" / "tool" / ("tmp-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string tmp(const std::string& name) { return (tmp_dir() / name).string(); }

std::string quoted(const std::string& s) { return "'" + s + "'"; }

using hec::testing::slurp;

void write(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

struct Run {
  int status = -1;  ///< exit status; -1 when killed by a signal (a crash)
  std::string out, err;
};

/// Runs build/bin/hec with `args` (already shell-quoted where needed).
Run run_hec(const std::string& args) {
  static int counter = 0;
  const std::string base = tmp("run" + std::to_string(counter++));
  const std::string cmd = std::string("timeout 60 ") + HEC_BINARY_DIR "/bin/hec " + args + " >" +
                          quoted(base + ".out") + " 2>" + quoted(base + ".err") + " </dev/null";
  const int rc = std::system(cmd.c_str());
  Run r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(base + ".out");
  r.err = slurp(base + ".err");
  return r;
}

/// Numbers joined by commas, in the shortest form that reads back (or with `decimals` fixed ones).
std::string fmt_numbers(const std::vector<double>& v, int decimals = -1) {
  std::string out;
  char buf[64];
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (decimals >= 0)
      std::snprintf(buf, sizeof buf, "%.*f", decimals, v[i]);
    else
      std::snprintf(buf, sizeof buf, "%.17g", v[i]);
    out += (i ? "," : "") + std::string(buf);
  }
  return out;
}

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

Eigen::Vector3d vec3(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }
Eigen::Quaterniond quat(const json& j) {
  return Eigen::Quaterniond(j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>());
}
/// Rotation of a theta-u vector, by OpenCV's Rodrigues (independent of hec's conversions).
Eigen::Matrix3d rodrigues(double x, double y, double z) {
  cv::Mat R;
  cv::Rodrigues(cv::Vec3d(x, y, z), R);
  Eigen::Matrix3d m;
  cv::cv2eigen(R, m);
  return m;
}
Eigen::Quaterniond from_theta_u(double x, double y, double z) { return Eigen::Quaterniond(rodrigues(x, y, z)); }

/// `hec calibrate SESSION --json` parsed, or fails the test.
json calibrate_json(const std::string& session, const std::string& extra = "") {
  const Run r = run_hec("calibrate " + quoted(session) + " --json " + extra);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  return json::parse(r.out);
}

std::string import(const std::string& format, const std::string& inputs, const std::string& name,
                   const std::string& flags = "") {
  const std::string out = tmp(name);
  const Run r = run_hec("import " + format + " " + inputs + " -o " + quoted(out) + " " + flags);
  REQUIRE_MESSAGE(r.status == 0, r.err);
  return out;
}

// Documented result of the ViSP tutorial poses (tests/data/visp-poses-eye-in-hand/PROVENANCE.md).
const Eigen::Vector3d visp_t(0.05346, -0.00952, -0.04510);
const Eigen::Quaterniond visp_q = from_theta_u(-0.02347, -0.07939, 1.57459);

}  // namespace

TEST_CASE("help and usage errors") {
  const Run help = run_hec("--help");
  CHECK(help.status == 0);
  for (const char* cmd : {"calibrate", "import", "simulate", "evaluate", "experiment"}) {
    CHECK(help.out.find(cmd) != std::string::npos);
    const Run h = run_hec(std::string(cmd) + " --help");
    CHECK_MESSAGE(h.status == 0, cmd);
  }
  CHECK(run_hec("calibrate --help").out.find("--no-refine") != std::string::npos);
  const Run none = run_hec("");
  CHECK(none.status == 1);
  const Run bad_method = run_hec("calibrate x.json --method fastest");
  CHECK(bad_method.status == 1);
  CHECK(bad_method.err.find("--method") != std::string::npos);
  CHECK(lines(bad_method.err) == 1);
  CHECK(run_hec("calibrate x.json --min-angle 500").status == 1);
  CHECK(run_hec("import xml foo -o bar.json").status == 1);
  CHECK(run_hec("frobnicate").status == 1);
}

TEST_CASE("unreadable files: exit 4 with the path") {
  const Run r = run_hec("calibrate " + quoted(tmp("does-not-exist.json")));
  CHECK(r.status == 4);
  CHECK(r.err.find("does-not-exist.json: cannot open") != std::string::npos);
  CHECK(lines(r.err) == 1);
  const Run dir = run_hec("calibrate " + quoted(tmp_dir().string()));
  CHECK(dir.status == 4);
  // Writing into a folder that does not exist fails cleanly, and nothing is left behind.
  const Run w = run_hec("simulate -o " + quoted(tmp("no/such/folder/sim.json")));
  CHECK(w.status == 4);
  CHECK(w.err.find("sim.json") != std::string::npos);
}

TEST_CASE("bad session files: exit 2, one line naming the field and frame or the byte offset") {
  const std::string pose = R"({"q": [1, 0, 0, 0], "t": [0, 0, 0]})";
  const auto doc = [&](const std::string& unit, const std::string& frames) {
    return R"({"format": "hec-session", "version": 1, "length_unit": ")" + unit +
           R"(", "setup": "eye-in-hand", "frames": )" + frames + "}";
  };
  const auto frames_with = [&](const std::string& bad_pose) {
    return doc("mm",
               R"([{"index": 0, "base_T_hand": )" + pose + R"(}, {"index": 1, "base_T_hand": )" + bad_pose + "}]");
  };
  const std::string good = doc("mm", R"([{"index": 0, "base_T_hand": )" + pose + "}]");
  const auto stream_doc = [&](const std::string& stream) {
    return doc("mm", R"([{"index": 0, "time": 0.005, "camera_T_target": )" + pose + R"(}], "robot_stream": )" + stream);
  };
  struct Case {
    const char* name;
    std::string text;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"empty", "", "empty input"},
      {"truncated", good.substr(0, 60), "invalid JSON at byte 60"},
      {"not-json", "this is not json", "invalid JSON at byte 1"},
      {"nan", doc("mm", R"([{"index": 0, "base_T_hand": {"q": [NaN, 0, 0, 0], "t": [0, 0, 0]}}])"),
       "invalid JSON at byte"},
      {"deep", std::string(5000, '[') + std::string(5000, ']'), "nesting deeper than 64 levels at byte 64"},
      {"format", R"({"format": "other", "version": 1})", "format: expected \"hec-session\""},
      {"version", R"({"format": "hec-session", "version": 7})", "version: unsupported version 7"},
      {"unit", doc("inch", "[]"), "length_unit: unknown length unit \"inch\""},
      {"no-frames", R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-in-hand"})",
       "frames: missing"},
      {"empty-frames", doc("mm", "[]"), "frames: empty"},
      {"setup", R"({"format": "hec-session", "version": 1, "length_unit": "m", "setup": "eye-on-hand", "frames": []})",
       "setup: unknown setup \"eye-on-hand\""},
      {"non-finite", frames_with(R"({"q": [1, 0, 0, 0], "t": [0, -1e400, 0]})"),
       "frames[1].base_T_hand.t[1]: non-finite number -1e400"},
      {"string", frames_with(R"({"q": [1, 0, 0, 0], "t": [0, 0, "12.5"]})"),
       "frames[1].base_T_hand.t[2]: expected a number, got a string"},
      {"length", frames_with(R"({"q": [1, 0, 0, 0], "t": [0, 0, 0, 0]})"),
       "frames[1].base_T_hand.t: expected 3 numbers, got 4"},
      {"zero-q", frames_with(R"({"q": [0, 0, 0, 0], "t": [0, 0, 0]})"),
       "frames[1].base_T_hand.q: quaternion norm 0 outside [0.9, 1.1]"},
      {"far-q", frames_with(R"({"q": [0.5, 0.5, 0, 0], "t": [0, 0, 0]})"),
       "frames[1].base_T_hand.q: quaternion norm 0.707 outside [0.9, 1.1]"},
      {"duplicate",
       doc("mm", R"([{"index": 3, "base_T_hand": )" + pose + R"(}, {"index": 3, "base_T_hand": )" + pose + "}]"),
       "frames[1].index: duplicate frame index 3 (also in frames[0])"},
      {"missing-index", doc("mm", R"([{"base_T_hand": )" + pose + "}]"), "frames[0].index: missing"},
      // Robot streams.
      {"stream-order",
       stream_doc(R"([{"time": 0, "base_T_hand": )" + pose + R"(}, {"time": 0.02, "base_T_hand": )" + pose +
                  R"(}, {"time": 0.01, "base_T_hand": )" + pose + "}]"),
       "robot_stream[2].time: not increasing (0.01 after 0.02)"},
      {"stream-nan",
       stream_doc(R"([{"time": 0, "base_T_hand": )" + pose +
                  R"(}, {"time": 0.01, "base_T_hand": {"q": [1, 0, 0, 0], "t": [0, 1e999, 0]}}])"),
       "robot_stream[1].base_T_hand.t[1]: non-finite number 1e999"},
      {"stream-short", stream_doc(R"([{"time": 0, "base_T_hand": )" + pose + "}]"),
       "robot_stream: holds 1 pose(s), at least 2"},
      {"stream-no-time",
       doc("mm", R"([{"index": 0, "camera_T_target": )" + pose + R"(}], "robot_stream": [{"time": 0, "base_T_hand": )" +
                     pose + R"(}, {"time": 1, "base_T_hand": )" + pose + "}]"),
       "frames[0].time: missing (frames of a session with a robot_stream need their time)"},
  };
  for (const Case& c : cases) {
    const std::string path = tmp(std::string("bad-") + c.name + ".json");
    write(path, c.text);
    const Run r = run_hec("calibrate " + quoted(path));
    INFO(c.name, ": ", r.err);
    CHECK(r.status == 2);
    CHECK(r.err.find(path + ": ") != std::string::npos);
    CHECK(r.err.find(c.message) != std::string::npos);
    CHECK(lines(r.err) == 1);
  }
  // evaluate reads sessions the same way.
  const Run ev = run_hec("evaluate " + quoted(tmp("bad-zero-q.json")) + " " + quoted(tmp("bad-zero-q.json")));
  CHECK(ev.status == 2);
  CHECK(ev.err.find("frames[1].base_T_hand.q: quaternion norm 0") != std::string::npos);
}

TEST_CASE("visp importer on the ViSP tutorial poses: documented result, and OpenCV agrees") {
  const std::string session = import("visp", quoted(data_dir + "/visp-poses-eye-in-hand"), "visp-poses.json");
  const hec::Session s = hec::parse_session(slurp(session));
  CHECK(s.length_unit == "m");
  CHECK(s.setup == hec::Setup::eye_in_hand);
  REQUIRE(s.frames.size() == 8);
  CHECK(s.frames.front().index == 1);
  // pose_fPe_1.yaml: 0.400422 -0.0262847 0.365594 | 3.12734 -0.0857978 -0.0168582 (negative numbers kept).
  CHECK(s.frames[0].base_T_hand->t.y() == -0.0262847);
  CHECK(s.frames[0].base_T_hand->q.to_rotation_vector().x() == doctest::Approx(3.12734).epsilon(1e-12));

  // The imported poses, handed to OpenCV's Tsai solver, give the documented ViSP result: the
  // importer's conventions (fPe = base_T_hand, cPo = camera_T_target, theta-u) are right.
  std::vector<cv::Mat> R_g, t_g, R_c, t_c;
  for (const auto& f : s.frames) {
    cv::Mat r1, r2;
    cv::eigen2cv(Eigen::Matrix3d(f.base_T_hand->rotation_matrix()), r1);
    cv::eigen2cv(Eigen::Matrix3d(f.camera_T_target->rotation_matrix()), r2);
    R_g.push_back(r1);
    R_c.push_back(r2);
    t_g.push_back((cv::Mat_<double>(3, 1) << f.base_T_hand->t.x(), f.base_T_hand->t.y(), f.base_T_hand->t.z()));
    t_c.push_back(
        (cv::Mat_<double>(3, 1) << f.camera_T_target->t.x(), f.camera_T_target->t.y(), f.camera_T_target->t.z()));
  }
  cv::Mat R_x, t_x;
  cv::calibrateHandEye(R_g, t_g, R_c, t_c, R_x, t_x, cv::CALIB_HAND_EYE_TSAI);
  Eigen::Matrix3d R_cv;
  cv::cv2eigen(R_x, R_cv);
  const Eigen::Vector3d t_cv(t_x.at<double>(0), t_x.at<double>(1), t_x.at<double>(2));
  CHECK((t_cv - visp_t).norm() < 0.0015);
  CHECK(Eigen::Quaterniond(R_cv).angularDistance(visp_q) * degrees_per_radian < 0.2);

  const json res = calibrate_json(session);
  const Eigen::Vector3d t = vec3(res["hand_T_camera"]["t"]);
  const Eigen::Quaterniond q = quat(res["hand_T_camera"]["q"]);
  CHECK(res["length_unit"] == "m");
  CHECK(res["frames_used"] == 8);
  INFO("hand_T_camera t = ", t.transpose(), ", rotation off by ", q.angularDistance(visp_q) * degrees_per_radian,
       " deg");
  CHECK((t - visp_t).norm() < 0.0015);
  CHECK(q.angularDistance(visp_q) * degrees_per_radian < 0.2);
  // ... and well within the uncertainty hec reports for its estimate on these 8 frames.
  REQUIRE(res.contains("uncertainty"));
  CHECK((t - visp_t).norm() < res["uncertainty"]["translation"].get<double>());
  CHECK(q.angularDistance(visp_q) * degrees_per_radian < res["uncertainty"]["rotation_deg"].get<double>());
}

TEST_CASE("moveit importer on MoveIt's samples: documented result within 1 % and 1 degree") {
  const std::string session =
      import("moveit", quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json"), "moveit.json");
  const json res = calibrate_json(session);
  REQUIRE(res.contains("base_T_camera"));
  CHECK(res["frames_used"] == 50);
  const Eigen::Vector3d t = vec3(res["base_T_camera"]["t"]);
  const Eigen::Vector3d t_doc(0.659, -0.249, 0.830);
  CHECK((t - t_doc).norm() < 0.01 * t_doc.norm());
  // Documented rotation as Eigen eulerAngles(0, 1, 2): R = Rx(a) Ry(b) Rz(c).
  const Eigen::Quaterniond q_doc(
      Eigen::Matrix3d(rodrigues(0.230, 0, 0) * rodrigues(0, -2.540, 0) * rodrigues(0, 0, 1.950)));
  CHECK(quat(res["base_T_camera"]["q"]).angularDistance(q_doc) * degrees_per_radian < 1.0);
  for (const char* key : {"hand_T_target", "frames_rejected", "motions_selected", "motions_inlier", "condition_number",
                          "singular_values", "frame_errors", "options"})
    CHECK_MESSAGE(res.contains(key), key);

  // The readable report names every representation.
  const Run report = run_hec("calibrate " + quoted(session));
  CHECK(report.status == 0);
  for (const char* part :
       {"quaternion (w x y z)", "axis-angle", "Euler rpy", "4x4 matrix", "Condition number", "Residuals"})
    CHECK_MESSAGE(report.out.find(part) != std::string::npos, part);
}

TEST_CASE("unit invariance: the same session in m and in mm gives the same transform") {
  const std::string moveit = quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json");
  const json m = calibrate_json(import("moveit", moveit, "moveit-m.json"));
  const json mm = calibrate_json(import("moveit", moveit, "moveit-mm.json", "--session-unit mm"));
  CHECK(mm["length_unit"] == "mm");
  const Eigen::Quaterniond qm = quat(m["base_T_camera"]["q"]), qmm = quat(mm["base_T_camera"]["q"]);
  CHECK(qm.angularDistance(qmm) < 1e-9);
  const Eigen::Vector3d tm = vec3(m["base_T_camera"]["t"]), tmm = vec3(mm["base_T_camera"]["t"]);
  CHECK((tmm / 1000 - tm).norm() < 1e-9 * tm.norm());
  CHECK(m["frames_rejected"] == mm["frames_rejected"]);
}

TEST_CASE("visp importer on the Franka folder: robot poses, intrinsics, target and images; no camera poses") {
  const std::string session = import("visp", quoted(data_dir + "/visp-franka-eye-in-hand"), "franka.json");
  const hec::Session s = hec::parse_session(slurp(session));
  REQUIRE(s.frames.size() == 8);
  REQUIRE(s.camera);
  CHECK(s.camera->width == 640);
  CHECK(s.camera->K[0] == 607.5931396484375);
  CHECK(s.camera->K[5] == 243.25529479980469);
  REQUIRE(s.target);
  CHECK(s.target->cols == 9);
  CHECK(s.target->rows == 6);
  CHECK(s.target->square == 0.0236);
  for (const auto& f : s.frames) {
    CHECK_FALSE(f.camera_T_target);
    REQUIRE(f.image);
    CHECK(fs::exists(fs::path(session).parent_path() / *f.image));
  }
  // franka_pose_rPe_1.yaml: 0.335091 -0.0321497 0.30857 | -3.01226 0.0236777 -0.451343
  CHECK(s.frames[0].base_T_hand->t.x() == 0.335091);
  CHECK(s.frames[0].base_T_hand->q.to_rotation_vector().z() == doctest::Approx(-0.451343).epsilon(1e-9));
  const Run r = run_hec("calibrate " + quoted(session));
  CHECK(r.status == 3);
  CHECK(lines(r.err) == 1);
}

TEST_CASE("csv and tum importers: the ViSP poses written as ethz-asl CSV and TUM files read back the same") {
  const hec::Session visp =
      hec::parse_session(slurp(import("visp", quoted(data_dir + "/visp-poses-eye-in-hand"), "visp-ref.json")));
  std::string hand_csv = "t, x, y, z, q_x, q_y, q_z, q_w\n", cam_csv = hand_csv,
              hand_tum = "# timestamp tx ty tz qx qy qz qw\n", cam_tum = hand_tum;
  char buf[512];
  for (std::size_t i = 0; i < visp.frames.size(); ++i) {
    const double time = 100.0 + 0.5 * double(i);
    const hec::Pose& h = *visp.frames[i].base_T_hand;
    const hec::Pose c = visp.frames[i].camera_T_target->inverse();  // target_T_camera: camera pose in the target frame
    std::snprintf(buf, sizeof buf, "%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g\n", time, h.t.x(), h.t.y(),
                  h.t.z(), h.q.x, h.q.y, h.q.z, h.q.w);
    hand_csv += buf;
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", time, h.t.x() * 1000,
                  h.t.y() * 1000, h.t.z() * 1000, h.q.x, h.q.y, h.q.z, h.q.w);
    hand_tum += buf;
    std::snprintf(buf, sizeof buf, "%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g\n", time + 0.003, c.t.x(),
                  c.t.y(), c.t.z(), c.q.x, c.q.y, c.q.z, c.q.w);
    cam_csv += buf;
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", time - 0.004, c.t.x() * 1000,
                  c.t.y() * 1000, c.t.z() * 1000, c.q.x, c.q.y, c.q.z, c.q.w);
    cam_tum += buf;
  }
  // An unmatched camera row far from any hand time is ignored.
  cam_csv += "500, 0, 0, 0, 0, 0, 0, 1\n";
  write(tmp("hand.csv"), hand_csv);
  write(tmp("camera.csv"), cam_csv);
  write(tmp("hand.tum"), hand_tum);
  write(tmp("camera.tum"), cam_tum);
  const hec::Session csv = hec::parse_session(
      slurp(import("csv", quoted(tmp("hand.csv")) + " " + quoted(tmp("camera.csv")), "csv.json", "--pairing nearest")));
  const hec::Session tum =
      hec::parse_session(slurp(import("tum", quoted(tmp("hand.tum")) + " " + quoted(tmp("camera.tum")), "tum.json",
                                      "--pairing nearest --unit mm --session-unit m")));
  for (const hec::Session* s : {&csv, &tum}) {
    REQUIRE(s->frames.size() == visp.frames.size());
    CHECK(s->length_unit == "m");
    for (std::size_t i = 0; i < visp.frames.size(); ++i) {
      const auto& a = visp.frames[i];
      const auto& b = s->frames[i];
      CHECK((a.base_T_hand->t - b.base_T_hand->t).norm() < 1e-12);
      CHECK(hec::angle_between(a.base_T_hand->q, b.base_T_hand->q) < 1e-9);
      REQUIRE(b.camera_T_target);
      CHECK((a.camera_T_target->t - b.camera_T_target->t).norm() < 1e-12);
      CHECK(hec::angle_between(a.camera_T_target->q, b.camera_T_target->q) < 1e-9);
    }
  }
  // Tolerance: nothing matches within 1 ms.
  const Run none = run_hec("import csv " + quoted(tmp("hand.csv")) + " " + quoted(tmp("camera.csv")) +
                           " --pairing nearest --max-dt 0.001 -o " + quoted(tmp("none.json")));
  CHECK(none.status == 2);
  CHECK(none.err.find("no timestamp within") != std::string::npos);

  // As streams (the default): the hand file is the robot stream, every camera row a frame. The
  // camera rows are stamped 3 ms late, so at the offset -3 ms the interpolated hand poses are
  // the ViSP ones and the result is ViSP's.
  const std::string stream_path =
      import("csv", quoted(tmp("hand.csv")) + " " + quoted(tmp("camera.csv")), "csv-stream.json");
  const hec::Session stream = hec::parse_session(slurp(stream_path));
  CHECK(stream.robot_stream.size() == visp.frames.size());
  CHECK(stream.frames.size() == visp.frames.size() + 1);  // with the unmatched row, outside the stream
  CHECK_FALSE(stream.frames[0].base_T_hand);
  const json a = calibrate_json(stream_path, "--time-offset -0.003");
  const json b = calibrate_json(tmp("visp-ref.json"));
  CHECK(a["time_offset"]["seconds"].get<double>() == -0.003);
  CHECK(a["time_offset"]["estimated"] == false);
  CHECK(a["frames_uncovered"] == json::array({int(visp.frames.size())}));
  CHECK((vec3(a["hand_T_camera"]["t"]) - vec3(b["hand_T_camera"]["t"])).norm() < 1e-9);
  CHECK(quat(a["hand_T_camera"]["q"]).angularDistance(quat(b["hand_T_camera"]["q"])) < 1e-9);
  // A session without a stream takes no offset.
  const Run no_stream = run_hec("calibrate " + quoted(tmp("visp-ref.json")) + " --time-offset 0.01");
  CHECK(no_stream.status == 1);
  CHECK(no_stream.err.find("has no robot_stream") != std::string::npos);
}

TEST_CASE("csv importer: every rotation convention, per-file units, rows paired by index, intrinsics files") {
  // The ViSP poses written out as robot controllers and tools write them, without time stamps.
  const hec::Session visp =
      hec::parse_session(slurp(import("visp", quoted(data_dir + "/visp-poses-eye-in-hand"), "visp-conv.json")));
  const json reference = calibrate_json(tmp("visp-conv.json"));
  // Rotation numbers by Eigen's arithmetic, independent of hec's conventions module.
  const auto numbers = [](const Eigen::Matrix3d& R, const std::string& conv) -> std::vector<double> {
    const Eigen::Quaterniond q(R);
    const Eigen::AngleAxisd aa(R);
    if (conv == "quat-xyzw") return {q.x(), q.y(), q.z(), q.w()};
    if (conv == "quat-wxyz") return {q.w(), q.x(), q.y(), q.z()};
    if (conv == "rotvec") return {aa.axis().x() * aa.angle(), aa.axis().y() * aa.angle(), aa.axis().z() * aa.angle()};
    const double k = 180 / std::numbers::pi;
    // KUKA A B C: R = Rz(A) Ry(B) Rx(C). Fanuc W P R and UR RPY: R = Rz(R) Ry(P) Rx(W), the same
    // angles in the other order.
    const double A = std::atan2(R(1, 0), R(0, 0)), B = std::asin(-R(2, 0)), C = std::atan2(R(2, 1), R(2, 2));
    if (conv == "euler-zyx-deg") return {A * k, B * k, C * k};
    if (conv == "fixed-xyz-deg") return {C * k, B * k, A * k};
    if (conv == "fixed-xyz-rad") return {C, B, A};
    // Staubli's Rx Ry Rz: R = Rx(a) Ry(b) Rz(c).
    if (conv == "euler-xyz-deg") {
      const double b = std::asin(R(0, 2)), a = std::atan2(-R(1, 2), R(2, 2)), c = std::atan2(-R(0, 1), R(0, 0));
      return {a * k, b * k, c * k};
    }
    return {};
  };
  const auto row = [](const Eigen::Vector3d& t, const std::vector<double>& r) {
    std::string line = fmt_numbers({t.x(), t.y(), t.z()});
    return line + "," + fmt_numbers(r) + "\n";
  };
  for (const std::string conv :
       {"quat-wxyz", "rotvec", "euler-zyx-deg", "fixed-xyz-deg", "fixed-xyz-rad", "euler-xyz-deg", "matrix"}) {
    CAPTURE(conv);
    std::string hand = "x,y,z,r1,r2,r3,r4\n", camera;
    for (const auto& f : visp.frames) {
      const Eigen::Matrix4d H = f.base_T_hand->to_matrix();
      const Eigen::Matrix4d C = f.camera_T_target->to_matrix();
      // The robot in mm, the camera (camera_T_target) in m; matrices row by row, printed with 6 decimals.
      if (conv == "matrix") {
        Eigen::Matrix4d Hmm = H;
        Hmm.topRightCorner<3, 1>() *= 1000;
        const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> h = Hmm, c = C;  // row by row
        hand += fmt_numbers(std::vector<double>(h.data(), h.data() + 16), 6) + "\n";
        camera += fmt_numbers(std::vector<double>(c.data(), c.data() + 16), 6) + "\n";
      } else {
        hand += row(H.topRightCorner<3, 1>() * 1000, numbers(H.topLeftCorner<3, 3>(), conv));
        camera += row(C.topRightCorner<3, 1>(), numbers(C.topLeftCorner<3, 3>(), conv));
      }
    }
    write(tmp("conv-hand.csv"), hand);
    write(tmp("conv-camera.csv"), camera);
    const std::string path = import(
        "csv", quoted(tmp("conv-hand.csv")) + " " + quoted(tmp("conv-camera.csv")), "conv.json",
        "--rotation " + conv + " --robot-unit mm --camera-unit m --session-unit m --camera-poses camera_T_target");
    const json s = json::parse(slurp(path));
    CHECK(s["import"]["robot"]["rotation"] == conv);
    CHECK(s["import"]["robot"]["unit"] == "mm");
    CHECK(s["frames"].size() == visp.frames.size());
    const json r = calibrate_json(path);
    const double tol = conv == "matrix" ? 1e-3 : 1e-7;  // the matrices carry 6 decimals only
    CHECK(quat(r["hand_T_camera"]["q"]).angularDistance(quat(reference["hand_T_camera"]["q"])) < tol);
    CHECK((vec3(r["hand_T_camera"]["t"]) - vec3(reference["hand_T_camera"]["t"])).norm() < tol);
  }
  // What cannot be read is named: radians that are degrees, a matrix with a scale, a mixed file.
  write(tmp("deg.csv"), "0,0,0,10,170,30\n0,0,0,15,172,30\n0,0,0,10,150,20\n");
  Run r = run_hec("import csv " + quoted(tmp("deg.csv")) + " " + quoted(tmp("deg.csv")) +
                  " --rotation euler-zyx-rad -o " + quoted(tmp("x.json")));
  CHECK(r.status == 2);
  CHECK(r.err.find("deg.csv:1: angle 10 is beyond 2 pi: are these degrees") != std::string::npos);
  write(tmp("scaled.csv"), "1.01,0,0,0,0,1.01,0,0,0,0,1.01,0,0,0,0,1\n");
  r = run_hec("import csv " + quoted(tmp("scaled.csv")) + " " + quoted(tmp("scaled.csv")) + " --rotation matrix -o " +
              quoted(tmp("x.json")));
  CHECK(r.status == 2);
  CHECK(r.err.find("scaled.csv:1: the rotation block is not a rotation") != std::string::npos);
  write(tmp("mixed.csv"), "0,0,0,0,0,0,1\n1.0,0,0,0,0,0,0,1\n");
  r = run_hec("import csv " + quoted(tmp("mixed.csv")) + " " + quoted(tmp("mixed.csv")) + " -o " +
              quoted(tmp("x.json")));
  CHECK(r.status == 2);
  CHECK(r.err.find("mixed.csv:2: 8 values where the rows before have 7") != std::string::npos);
  write(tmp("short-camera.csv"), "0,0,0,0,0,0,1\n");
  r = run_hec("import csv " + quoted(tmp("conv-hand.csv")) + " " + quoted(tmp("short-camera.csv")) +
              " --rotation matrix -o " + quoted(tmp("x.json")));
  CHECK(r.status == 2);
  r = run_hec("import csv " + quoted(tmp("mixed.csv")) + " " + quoted(tmp("mixed.csv")) + " --rotation quat-zyxw -o " +
              quoted(tmp("x.json")));
  CHECK(r.status == 1);
  CHECK(r.err.find("--rotation: expected") != std::string::npos);
  r = run_hec("import moveit " + quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json") + " --rotation rotvec -o " +
              quoted(tmp("x.json")));
  CHECK(r.status == 1);
  CHECK(r.err.find("are for csv and tum") != std::string::npos);

  // Intrinsics: ROS 1 and ROS 2 camera_info, OpenCV FileStorage YAML and XML (the fuzz seeds).
  const std::string seeds = HEC_SOURCE_DIR "/tests/fuzz/corpus/camera_info/";
  struct Info {
    const char* file;
    int width, height;
    double fx, cy;
    std::size_t distortion;
  };
  for (const Info& i :
       {Info{"ros1.bin", 640, 480, 607.59, 243.26, 5}, Info{"ros2.bin", 1280, 720, 900, 360, 5},
        Info{"opencv.bin", 640, 480, 535.91573396163199, 235.57082909788173, 5},
        Info{"opencv-xml.bin", 640, 480, 535.9, 235.6, 5}, Info{"ros-rational.bin", 1280, 1024, 402.1, 509.3, 8}}) {
    CAPTURE(i.file);
    const std::string path = import("moveit", quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json"),
                                    "with-camera.json", "--camera-info " + quoted(seeds + i.file));
    const json s = json::parse(slurp(path));
    REQUIRE(s.contains("camera"));
    CHECK(s["camera"]["width"] == i.width);
    CHECK(s["camera"]["height"] == i.height);
    CHECK(s["camera"]["K"][0].get<double>() == doctest::Approx(i.fx));
    CHECK(s["camera"]["K"][5].get<double>() == doctest::Approx(i.cy));
    CHECK(s["camera"]["distortion"].size() == i.distortion);
  }
  // Zero groups of coefficients are dropped down to one of OpenCV's counts, never into the middle
  // of a group: the rational model's k4 stays with k5 and k6 zero.
  for (const auto& [coefficients, kept] :
       std::vector<std::pair<std::string, std::size_t>>{{"[0.1, -0.2, 0, 0, 0.01, 0.3, 0, 0]", 8},
                                                        {"[0.1, -0.2, 0, 0, 0.01, 0.3, 0, 0.002, 0, 0, 0, 0, 0, 0]", 8},
                                                        {"[0.1, -0.2, 0, 0, 0.01, 0, 0, 0, 0, 0, 0, 0]", 5},
                                                        {"[0.1, -0.2, 0, 0, 0, 0, 0, 0]", 5}}) {
    CAPTURE(coefficients);
    write(tmp("rational.yaml"),
          "width: 640\nheight: 480\nk: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n"
          "distortion_model: rational_polynomial\nd: " +
              coefficients + "\n");
    const std::string path = import("moveit", quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json"),
                                    "with-rational.json", "--camera-info " + quoted(tmp("rational.yaml")));
    const json s = json::parse(slurp(path));
    CHECK(s["camera"]["distortion"].size() == kept);
  }
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {"image_width: 640\nimage_height: 480\n", "no camera matrix"},
           {"width: 640\nheight: 480\nk: [1, 0, 0, 0, 1, 0, 0, 0]\n", "has 8 numbers, expected 9"},
           {"k: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n", "no image size"},
           {"width: 640\nheight: 480\nk: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
            "distortion_model: equidistant\n",
            "equidistant is not supported"},
           {"k: [1, 0, 0\n", "not YAML"},
           {"<opencv_storage><K>1 0 0</K>", "not XML"},
           {std::string(40, '[') + "1" + std::string(40, ']'), "nested deeper"}}) {
    CAPTURE(message);
    write(tmp("bad-camera.yaml"), text);
    const Run b = run_hec("import moveit " + quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json") +
                          " --camera-info " + quoted(tmp("bad-camera.yaml")) + " -o " + quoted(tmp("x.json")));
    CHECK(b.status == 2);
    CHECK(b.err.find("bad-camera.yaml: ") != std::string::npos);
    CHECK(b.err.find(message) != std::string::npos);
  }
}

TEST_CASE("streams: simulate --stream, calibrate finds the time offset; the ethz-asl sets import and calibrate") {
  const std::string sim = tmp("stream.json");
  REQUIRE(run_hec("simulate --stream --duration 12 --time-offset -0.071 --seed 4 -o " + quoted(sim)).status == 0);
  const json r = calibrate_json(sim);
  CHECK(std::abs(r["time_offset"]["seconds"].get<double>() + 0.071) < 1e-3);
  CHECK(r["time_offset"]["uncertainty"].get<double>() < 1e-3);
  CHECK(r["time_offset"]["estimated"] == true);
  const Run text = run_hec("calibrate " + quoted(sim));
  CHECK(text.out.find("Time offset: -71.") != std::string::npos);
  // The truth in the session, for evaluate: its time offset is used for the hand poses.
  const Run ev = run_hec("evaluate " + quoted(sim) + " " + quoted(sim));
  CHECK(ev.status == 0);

  // A still recording: exit 3, one line with the reason.
  const std::string still = tmp("still.json");
  {
    hec::Session s = hec::parse_session(slurp(sim));
    for (auto& f : s.frames) f.camera_T_target = s.frames.front().camera_T_target;
    for (auto& p : s.robot_stream) p.base_T_hand = s.robot_stream.front().base_T_hand;
    write(still, hec::to_json(s));
  }
  const Run st = run_hec("calibrate " + quoted(still));
  CHECK(st.status == 3);
  CHECK(st.err.find("hardly turns") != std::string::npos);
  CHECK(lines(st.err) == 1);

  // The ethz-asl example sets (tests/data/ethz-asl, BSD 3-Clause): streams on their own clocks.
  const std::string d = data_dir + "/ethz-asl/";
  for (const auto& set : hec::testing::ethz_asl_sets) {
    const std::string name = set.name;
    CAPTURE(name);
    const std::string path =
        import("csv", quoted(d + set.hand) + " " + quoted(d + set.camera), std::string(set.name) + ".json");
    const json e = calibrate_json(path);
    const double offset = e["time_offset"]["seconds"].get<double>();
    MESSAGE(name << ": time offset " << offset * 1e3 << " ms +- " << e["time_offset"]["uncertainty"].get<double>() * 1e3
                 << " ms, " << e["frames_used"].get<int>() << " frames used, rotation RMS "
                 << e["rotation_rms_deg"].get<double>() << " deg");
    CHECK(std::abs(offset) < 0.1);
    CHECK(e["time_offset"]["uncertainty"].get<double>() < 2e-3);
    CHECK(e["frames_used"].get<int>() > 900);
  }
}

TEST_CASE("bad importer input: exit 2 naming the file and line or sample") {
  fs::create_directories(tmp_dir() / "visp-bad");
  write(tmp("visp-bad/pose_fPe_1.yaml"),
        "rows: 6\ncols: 1\ndata:\n  - [0.1]\n  - [abc]\n  - [0.3]\n  - [0]\n  - [0]\n  - [0]\n");
  const Run v = run_hec("import visp " + quoted(tmp("visp-bad")) + " -o " + quoted(tmp("x.json")));
  CHECK(v.status == 2);
  CHECK(v.err.find("pose_fPe_1.yaml:5: not a number: \"abc\"") != std::string::npos);
  write(tmp("visp-bad/pose_fPe_1.yaml"), "rows: 6\ncols: 1\ndata:\n  - [0.1]\n  - [0.2]\n");
  CHECK(run_hec("import visp " + quoted(tmp("visp-bad")) + " -o " + quoted(tmp("x.json")))
            .err.find("expected 6 numbers") != std::string::npos);

  write(tmp("short.csv"), "1.0, 0, 0, 0, 0, 0, 0, 1\n2.0, 0, 0, 0, 0, 0\n");
  const Run c = run_hec("import csv " + quoted(tmp("short.csv")) + " " + quoted(tmp("short.csv")) + " -o " +
                        quoted(tmp("x.json")));
  CHECK(c.status == 2);
  CHECK(c.err.find("short.csv:2: expected 7 or 8 comma-separated values") != std::string::npos);
  write(tmp("zero-q.tum"), "1.0 0 0 0 0 0 0 0\n");
  const Run t = run_hec("import tum " + quoted(tmp("zero-q.tum")) + " " + quoted(tmp("zero-q.tum")) + " -o " +
                        quoted(tmp("x.json")));
  CHECK(t.status == 2);
  CHECK(t.err.find("zero-q.tum:1: quaternion norm 0 outside [0.9, 1.1]") != std::string::npos);

  json samples = json::parse(slurp(data_dir + "/moveit-eye-to-hand/pose_samples.json"));
  samples[3][1][0][0] = 2.0;  // not a rotation any more
  write(tmp("moveit-bad.json"), samples.dump());
  const Run m = run_hec("import moveit " + quoted(tmp("moveit-bad.json")) + " -o " + quoted(tmp("x.json")));
  CHECK(m.status == 2);
  CHECK(m.err.find("sample 3 obj_wrt_sensor: rotation block is not a rotation") != std::string::npos);
  write(tmp("moveit-trunc.json"), slurp(data_dir + "/moveit-eye-to-hand/pose_samples.json").substr(0, 100));
  const Run mt = run_hec("import moveit " + quoted(tmp("moveit-trunc.json")) + " -o " + quoted(tmp("x.json")));
  CHECK(mt.status == 2);
  CHECK(mt.err.find("invalid JSON at byte 100") != std::string::npos);
  CHECK_FALSE(fs::exists(tmp("x.json")));
}

TEST_CASE("simulate, calibrate and evaluate: the robust method finds the truth despite pose spikes") {
  const std::string session = tmp("sim.json");
  const Run s = run_hec("simulate -o " + quoted(session) + " --frames 60 --spike-fraction 0.1 --seed 5");
  REQUIRE_MESSAGE(s.status == 0, s.err);
  for (const auto& e : fs::directory_iterator(tmp_dir()))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  const json doc = json::parse(slurp(session));
  CHECK(doc["length_unit"] == "mm");
  REQUIRE(doc["ground_truth"].contains("hand_T_camera"));
  const std::vector<int> spikes = doc["simulation"]["spike_frames"].get<std::vector<int>>();
  CHECK_FALSE(spikes.empty());
  const Eigen::Quaterniond q_true = quat(doc["ground_truth"]["hand_T_camera"]["q"]);
  const Eigen::Vector3d t_true = vec3(doc["ground_truth"]["hand_T_camera"]["t"]);

  const json robust = calibrate_json(session);
  CHECK(quat(robust["hand_T_camera"]["q"]).angularDistance(q_true) * degrees_per_radian < 0.1);
  CHECK((vec3(robust["hand_T_camera"]["t"]) - t_true).norm() < 1.0);
  for (int f : robust["frames_rejected"].get<std::vector<int>>())
    CHECK_MESSAGE(std::find(spikes.begin(), spikes.end(), f) != spikes.end(), "rejected frame ", f, " had no spike");
  const json temporal = calibrate_json(session, "--method temporal");
  CHECK((vec3(temporal["hand_T_camera"]["t"]) - t_true).norm() > (vec3(robust["hand_T_camera"]["t"]) - t_true).norm());

  const std::string result = tmp("sim-result.json");
  REQUIRE(run_hec("calibrate " + quoted(session) + " -o " + quoted(result)).status == 0);
  const Run ev =
      run_hec("evaluate " + quoted(session) + " " + quoted(result) + " --csv " + quoted(tmp("sim-errors.csv")));
  REQUIRE_MESSAGE(ev.status == 0, ev.err);
  CHECK(ev.out.find("mean over 60 frames") != std::string::npos);
  const std::string csv = slurp(tmp("sim-errors.csv"));
  CHECK(lines(csv) == 61);
  // Against the truth itself, the error of a non-spike frame is at the noise level.
  const Run truth = run_hec("evaluate " + quoted(session) + " " + quoted(session) + " --csv -");
  REQUIRE(truth.status == 0);
  std::istringstream rows(truth.out);
  std::string row;
  std::getline(rows, row);
  int checked = 0;
  while (std::getline(rows, row)) {
    const int index = std::stoi(row);
    if (std::find(spikes.begin(), spikes.end(), index) != spikes.end()) continue;
    std::vector<std::string> f;
    std::istringstream cells(row);
    std::string cell;
    while (std::getline(cells, cell, ',')) f.push_back(cell);
    REQUIRE(f.size() >= 8);
    CHECK(std::stod(f[6]) < 0.5);  // rotation error, degrees
    ++checked;
  }
  CHECK(checked > 40);
}

TEST_CASE("simulate in cone mode: eye-to-hand is solved, parallel rotation axes are refused with exit 3") {
  const std::string e2h = tmp("cone-e2h.json");
  REQUIRE(run_hec("simulate --mode cone --setup eye-to-hand --frames 30 -o " + quoted(e2h)).status == 0);
  const json doc = json::parse(slurp(e2h));
  REQUIRE(doc["ground_truth"].contains("base_T_camera"));
  const json res = calibrate_json(e2h);
  CHECK(quat(res["base_T_camera"]["q"]).angularDistance(quat(doc["ground_truth"]["base_T_camera"]["q"])) *
            degrees_per_radian <
        0.1);
  CHECK((vec3(res["base_T_camera"]["t"]) - vec3(doc["ground_truth"]["base_T_camera"]["t"])).norm() < 1.0);

  const std::string parallel = tmp("cone-parallel.json");
  REQUIRE(run_hec("simulate --mode cone --cone-half-angle 0 --frames 30 -o " + quoted(parallel)).status == 0);
  const Run r = run_hec("calibrate " + quoted(parallel));
  CHECK(r.status == 3);
  CHECK(r.err.find("cannot calibrate") != std::string::npos);
  CHECK(lines(r.err) == 1);
  CHECK(r.out.empty());
  CHECK(run_hec("simulate --mode endoscope --setup eye-to-hand -o " + quoted(tmp("x.json"))).status == 1);
}

TEST_CASE("experiment table1 prints both sequences and every method") {
  const Run r = run_hec("experiment table1 --seeds 1");
  REQUIRE_MESSAGE(r.status == 0, r.err);
  for (const char* part :
       {"ALF1-like (55 frames", "ALF2-like (100 frames", "temporal order", "best pairs + RANSAC + refinement"})
    CHECK_MESSAGE(r.out.find(part) != std::string::npos, part);
}

TEST_CASE("verdict: calibrate reports quality against the tolerance, in text and JSON") {
  const std::string session = tmp("verdict.json");
  REQUIRE(run_hec("simulate -o " + quoted(session) + " --frames 60 --seed 3").status == 0);
  const Run text = run_hec("calibrate " + quoted(session));
  REQUIRE(text.status == 0);
  CHECK(text.out.find("Verdict: good (tolerance 0.1 deg, 1 mm") != std::string::npos);
  CHECK(text.out.find("Least determined (hand frame)") != std::string::npos);
  const json good = calibrate_json(session);
  CHECK(good["quality"]["verdict"] == "good");
  CHECK(good["quality"]["reasons"].empty());
  CHECK(good["quality"]["tolerance"]["translation"] == 1.0);
  CHECK(good["quality"]["three_sigma"]["rotation_deg"].get<double>() ==
        doctest::Approx(3 * good["uncertainty"]["rotation_deg"].get<double>()));
  CHECK(good["options"]["tolerance"]["rotation_deg"] == 0.1);
  // A tolerance in another unit is converted; a tight one makes the result weak, with reasons.
  const json converted = calibrate_json(session, "--tolerance 0.1,0.001m");
  CHECK(converted["quality"]["tolerance"]["translation"].get<double>() == doctest::Approx(1.0));
  const json tight = calibrate_json(session, "--tolerance 0.001,0.01");
  CHECK(tight["quality"]["verdict"] == "weak");
  REQUIRE_FALSE(tight["quality"]["reasons"].empty());
  CHECK(tight["quality"]["reasons"][0].get<std::string>().find("above the tolerance") != std::string::npos);
  // The same default tolerance, 1 mm, in a session in metres.
  const std::string moveit = tmp("verdict-moveit.json");
  REQUIRE(
      run_hec("import moveit " + quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json") + " -o " + quoted(moveit))
          .status == 0);
  CHECK(calibrate_json(moveit)["quality"]["tolerance"]["translation"].get<double>() == doctest::Approx(0.001));
  // Parallel axes: weak, and the reason says so.
  const std::string cone = tmp("verdict-cone.json");
  REQUIRE(run_hec("simulate --mode cone --cone-half-angle 2 --frames 30 -o " + quoted(cone)).status == 0);
  const json weak = calibrate_json(cone);
  CHECK(weak["quality"]["verdict"] == "weak");
  bool named = false;
  for (const auto& r : weak["quality"]["reasons"])
    named |= r.get<std::string>().find("camera rotation axes span only") != std::string::npos;
  CHECK(named);
  // Bad tolerances: exit 1, one line naming the option.
  for (const char* bad : {"0.1", "x,1", "0.1,-1", "0.1,1km", "0.1deg,1"}) {
    CAPTURE(bad);
    const Run r = run_hec("calibrate " + quoted(session) + " --tolerance " + quoted(bad));
    CHECK(r.status == 1);
    CHECK(r.err.find("hec: --tolerance: ") == 0);
    CHECK(r.err.find(bad) != std::string::npos);
    CHECK(lines(r.err) == 1);
  }
}

TEST_CASE("next-pose: the suggestion as JSON and as text, generic with few frames, errors") {
  const std::string session = tmp("next.json");
  REQUIRE(run_hec("simulate -o " + quoted(session) + " --frames 20 --seed 4").status == 0);
  const Run j = run_hec("next-pose " + quoted(session) + " --json");
  REQUIRE_MESSAGE(j.status == 0, j.err);
  const json n = json::parse(j.out);
  CHECK(n["basis"] == "information");
  CHECK(n["length_unit"] == "mm");
  REQUIRE(n["base_T_hand"]["q"].size() == 4);
  CHECK(vec3(n["camera_rotation_axis"]).norm() == doctest::Approx(1.0));
  CHECK(n["predicted_uncertainty"]["rotation_deg"].get<double>() <
        n["current_uncertainty"]["rotation_deg"].get<double>());
  CHECK(n["predicted_uncertainty"]["translation"].get<double>() <
        n["current_uncertainty"]["translation"].get<double>());
  CHECK(n["instruction"].get<std::string>().find("From the current pose (frame 19)") == 0);
  // The endoscope's trocar point is found in the session: the simulator's (600, 0, 300) mm.
  REQUIRE(n["fulcrum"].is_object());
  CHECK((vec3(n["fulcrum"]["point"]) - Eigen::Vector3d(600, 0, 300)).norm() < 1.0);
  CHECK(n["fulcrum"]["source"] == "session");
  CHECK(n["quality"]["verdict"].is_string());
  const Run text = run_hec("next-pose " + quoted(session));
  REQUIRE(text.status == 0);
  CHECK(text.out.find("Next pose, base_T_hand:") != std::string::npos);
  CHECK(text.out.find("Trocar point (found in the session)") != std::string::npos);
  CHECK(text.out.find(n["instruction"].get<std::string>()) != std::string::npos);
  // A given trocar point is used as given.
  const json given = json::parse(run_hec("next-pose " + quoted(session) + " --json --fulcrum 600,0,300").out);
  CHECK(given["fulcrum"]["source"] == "option");

  // Two usable frames: a generic first step; none: exit 3 with the reason.
  json doc = json::parse(slurp(session));
  doc["frames"] = json::array({doc["frames"][0], doc["frames"][5]});
  write(tmp("next-two.json"), doc.dump());
  const json two = json::parse(run_hec("next-pose " + quoted(tmp("next-two.json")) + " --json").out);
  CHECK(two["basis"] == "generic");
  CHECK(two["predicted_uncertainty"].is_null());
  for (auto& f : doc["frames"]) f["camera_T_target"] = nullptr;
  write(tmp("next-none.json"), doc.dump());
  const Run none = run_hec("next-pose " + quoted(tmp("next-none.json")));
  CHECK(none.status == 3);
  CHECK(none.err.find("no usable frame") != std::string::npos);
  CHECK(lines(none.err) == 1);
  // Bad options: exit 1 naming the option.
  for (const char* bad : {"--fulcrum 1,2", "--fulcrum a,b,c", "--max-step 10", "--target-point 1,2,3,4"}) {
    CAPTURE(bad);
    const Run r = run_hec("next-pose " + quoted(session) + " " + bad);
    CHECK(r.status == 1);
    CHECK(r.err.find("hec: --") == 0);
  }
}

TEST_CASE("check: a stored result against new frames, exit 0 when consistent and 6 after a re-mount") {
  const std::string old_session = tmp("check-old.json"), result = tmp("check-result.json");
  REQUIRE(run_hec("simulate --mode cone --frames 30 --seed 1 -o " + quoted(old_session)).status == 0);
  REQUIRE(run_hec("calibrate " + quoted(old_session) + " -o " + quoted(result) + " --point 0,0,200").status == 0);
  const json stored = json::parse(slurp(result));
  // The result keeps what a check needs: X's covariance (symmetric, its diagonal the squared
  // uncertainty per axis), the frames' noise, and the accuracy at the point asked for.
  const json& C = stored["X_covariance"]["matrix"];
  REQUIRE(C.size() == 6);
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k) CHECK(C[i][k].get<double>() == doctest::Approx(C[k][i].get<double>()));
  const double sx = stored["uncertainty"]["translation_xyz"][0];
  CHECK(std::sqrt(C[3][3].get<double>()) == doctest::Approx(sx).epsilon(1e-6));
  CHECK(stored["frame_noise"]["camera_rotation_deg"].get<double>() > 0);
  REQUIRE(stored["point_uncertainty"].size() == 1);
  CHECK(stored["point_uncertainty"][0]["frame"] == "camera");
  CHECK(stored["point_uncertainty"][0]["sigma"].get<double>() > 0);
  CHECK(stored["options"]["points"][0][2] == 200.0);
  const Run report = run_hec("calibrate " + quoted(old_session) + " --point 0,0,200 --point-tolerance 0.001mm");
  CHECK(report.out.find("at the working point 200 mm in front of the camera") != std::string::npos);
  CHECK(report.out.find("Verdict: weak") != std::string::npos);

  const std::string same = tmp("check-same.json"), moved = tmp("check-moved.json");
  REQUIRE(run_hec("simulate --mode cone --frames 5 --seed 2 -o " + quoted(same)).status == 0);
  REQUIRE(run_hec("simulate --mode cone --frames 5 --seed 3 --remount 0.5,2 -o " + quoted(moved)).status == 0);
  const Run ok = run_hec("check " + quoted(result) + " " + quoted(same) + " --json --point 0,0,200");
  REQUIRE_MESSAGE(ok.status == 0, ok.err);
  const json c = json::parse(ok.out);
  CHECK(c["consistent"] == true);
  CHECK(c["frames_used"] == 5);
  CHECK(c["p_value"].get<double>() >= 0.05);
  CHECK(c["sentence"].get<std::string>().rfind("consistent: the stored hand_T_camera predicts the 5 new frames", 0) ==
        0);
  CHECK(c["point_uncertainty"][0]["change_sigma"].get<double>() > 0);
  const Run bad = run_hec("check " + quoted(result) + " " + quoted(moved));
  CHECK(bad.status == 6);
  CHECK(bad.out.find("since the stored calibration") != std::string::npos);
  CHECK(bad.err.find("recalibrate") != std::string::npos);
  const json m = json::parse(run_hec("check " + quoted(result) + " " + quoted(moved) + " --json").out);
  CHECK(m["consistent"] == false);
  // The change it reports is the re-mount's (0.5 deg, 2 mm) within a few sigma.
  CHECK(std::abs(m["change"]["rotation_deg"].get<double>() - 0.5) <
        4 * m["change"]["rotation_sigma_deg"].get<double>());
  CHECK(std::abs(m["change"]["translation"].get<double>() - 2) < 4 * m["change"]["translation_sigma"].get<double>());

  // An older result without X_covariance and frame_noise is still read (and says what it derived).
  json older = stored;
  older.erase("X_covariance");
  older.erase("frame_noise");
  const std::string older_path = tmp("check-older.json");
  write(older_path, older.dump());
  const Run o = run_hec("check " + quoted(older_path) + " " + quoted(same) + " --json");
  REQUIRE_MESSAGE(o.status == 0, o.err);
  CHECK(json::parse(o.out)["stored_derived"].get<std::string>().find("uncertainty") != std::string::npos);
  // The stored result in metres, the session in millimetres: the same check.
  json metres = stored;
  metres["length_unit"] = "m";
  for (auto& v : metres["hand_T_camera"]["t"]) v = v.get<double>() / 1000;
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k)
      metres["X_covariance"]["matrix"][i][k] =
          C[i][k].get<double>() / ((i >= 3 ? 1000.0 : 1.0) * (k >= 3 ? 1000.0 : 1.0));
  for (auto& row : metres["frame_noise"]["camera_translation_covariance"])
    for (auto& v : row) v = v.get<double>() / 1e6;
  metres["frame_noise"]["robot_translation"] = stored["frame_noise"]["robot_translation"].get<double>() / 1000;
  const std::string metres_path = tmp("check-metres.json");
  write(metres_path, metres.dump());
  const json cm = json::parse(run_hec("check " + quoted(metres_path) + " " + quoted(same) + " --json").out);
  CHECK(cm["p_value"].get<double>() == doctest::Approx(c["p_value"].get<double>()).epsilon(1e-6));
  CHECK(cm["length_unit"] == "mm");

  // What it refuses, named, with its exit status.
  json no_x = stored;
  no_x.erase("hand_T_camera");
  write(tmp("check-no-x.json"), no_x.dump());
  const Run e1 = run_hec("check " + quoted(tmp("check-no-x.json")) + " " + quoted(same));
  CHECK(e1.status == 2);
  CHECK(e1.err.find("hand_T_camera") != std::string::npos);
  const std::string two = tmp("check-two.json"), other_setup = tmp("check-eth.json");
  REQUIRE(run_hec("simulate --mode cone --frames 2 --seed 4 -o " + quoted(two)).status == 0);
  const Run e2 = run_hec("check " + quoted(result) + " " + quoted(two));
  CHECK(e2.status == 3);
  CHECK(e2.err.find("at least 3 frames") != std::string::npos);
  REQUIRE(run_hec("simulate --mode cone --setup eye-to-hand --frames 5 --seed 4 -o " + quoted(other_setup)).status ==
          0);
  const Run e3 = run_hec("check " + quoted(result) + " " + quoted(other_setup));
  CHECK(e3.status == 3);
  CHECK(e3.err.find("the stored calibration is eye-in-hand, the session eye-to-hand") != std::string::npos);
  const Run e4 = run_hec("check " + quoted(result) + " " + quoted(same) + " --alpha 2");
  CHECK(e4.status == 1);
  CHECK(e4.err.find("--alpha") != std::string::npos);
  const Run e5 = run_hec("calibrate " + quoted(old_session) + " --point 0,0");
  CHECK(e5.status == 1);
  CHECK(e5.err.find("--point") != std::string::npos);
  // The stored result as a prior for a short session after a re-mount; a wrong one is named.
  const std::string short_session = tmp("check-short.json"), far = tmp("check-far.json");
  REQUIRE(run_hec("simulate --mode cone --cone-half-angle 5 --frames 6 --seed 7 --remount 0.15,0.75 -o " +
                  quoted(short_session))
              .status == 0);
  REQUIRE(
      run_hec("simulate --mode cone --cone-half-angle 5 --frames 6 --seed 7 --remount 2,10 -o " + quoted(far)).status ==
      0);
  const json alone = calibrate_json(short_session);
  const json with = calibrate_json(short_session, "--prior " + quoted(result) + " --prior-spread 0.15,0.75mm");
  CHECK(with["prior"]["used"] == true);
  CHECK(with["uncertainty"]["translation"].get<double>() < alone["uncertainty"]["translation"].get<double>());
  CHECK(with["options"]["prior"]["covariance"]["matrix"][3][3].get<double>() ==
        doctest::Approx(C[3][3].get<double>() + 0.75 * 0.75));
  const json wrong = calibrate_json(far, "--prior " + quoted(result) + " --prior-spread 0.15,0.75");
  CHECK(wrong["prior"]["used"] == false);
  CHECK(wrong["hand_T_camera"] == calibrate_json(far)["hand_T_camera"]);
  const Run told = run_hec("calibrate " + quoted(far) + " --prior " + quoted(result) + " --prior-spread 0.15,0.75");
  CHECK(told.out.find("the frames contradict the prior") != std::string::npos);
  const Run p1 = run_hec("calibrate " + quoted(short_session) + " --prior-spread 0.15,0.75");
  CHECK(p1.status == 1);
  CHECK(p1.err.find("--prior-spread: needs a prior (--prior)") != std::string::npos);
  const Run p2 = run_hec("calibrate " + quoted(short_session) + " --prior " + quoted(tmp("check-no-x.json")));
  CHECK(p2.status == 2);
  CHECK(p2.err.find("check-no-x.json: hand_T_camera") != std::string::npos);
  const Run p3 = run_hec("calibrate " + quoted(short_session) + " --prior " + quoted(result) + " --criterion image");
  CHECK(p3.status == 1);
  CHECK(p3.err.find("--prior: is applied under the pose criterion") != std::string::npos);
  const Run e6 = run_hec("calibrate " + quoted(old_session) + " --point-tolerance 1mm");
  CHECK(e6.status == 1);
  CHECK(e6.err.find("--point-tolerance: needs a working point (--point)") != std::string::npos);

  // next-pose takes the same prior and working point: it starts from the fused estimate and
  // predicts the accuracy at the point after the suggested frame.
  const std::string prior_args = " --prior " + quoted(result) + " --prior-spread 0.15,0.75mm --point 0,0,200";
  const Run np = run_hec("next-pose " + quoted(short_session) + " --json" + prior_args);
  REQUIRE_MESSAGE(np.status == 0, np.err);
  const json n = json::parse(np.out);
  CHECK(n["prior"]["used"] == true);
  CHECK(n["current_uncertainty"]["translation"].get<double>() ==
        doctest::Approx(with["uncertainty"]["translation"].get<double>()).epsilon(1e-6));
  REQUIRE(n["current_point_uncertainty"].size() == 1);
  REQUIRE(n["predicted_point_uncertainty"].size() == 1);
  CHECK(n["predicted_point_uncertainty"][0]["point"][2] == 200.0);
  CHECK(n["predicted_point_uncertainty"][0]["sigma"].get<double>() <
        n["current_point_uncertainty"][0]["sigma"].get<double>());
  const json n_alone = json::parse(run_hec("next-pose " + quoted(short_session) + " --json --point 0,0,200").out);
  CHECK(n_alone.count("prior") == 0);
  CHECK(n_alone["current_point_uncertainty"][0]["sigma"].get<double>() >
        n["current_point_uncertainty"][0]["sigma"].get<double>());
  const Run np_text = run_hec("next-pose " + quoted(short_session) + prior_args);
  CHECK(np_text.out.find("the stored hand_T_camera entered as a prior") != std::string::npos);
  CHECK(np_text.out.find("  at the working point 200 mm in front of the camera: ") != std::string::npos);
  const Run np1 = run_hec("next-pose " + quoted(short_session) + " --prior " + quoted(tmp("check-no-x.json")));
  CHECK(np1.status == 2);
  CHECK(np1.err.find("check-no-x.json: hand_T_camera") != std::string::npos);
  const Run np2 = run_hec("next-pose " + quoted(short_session) + " --point-tolerance 1mm");
  CHECK(np2.status == 1);
  CHECK(np2.err.find("--point-tolerance: needs a working point (--point)") != std::string::npos);
  const Run np3 = run_hec("next-pose " + quoted(other_setup) + " --prior " + quoted(result));
  CHECK(np3.status == 1);
  CHECK(np3.err.find("--prior") != std::string::npos);
  CHECK(np3.err.find("eye-to-hand") != std::string::npos);
}

TEST_CASE("import --target: the board from the command line or a file, checked as a session's target") {
  const std::string samples = quoted(data_dir + "/moveit-eye-to-hand/pose_samples.json");
  const std::string charuco =
      R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.036195, "marker": 0.018256, "dictionary": "DICT_6X6_250"})";
  const Run given =
      run_hec("import moveit " + samples + " --target " + quoted(charuco) + " -o " + quoted(tmp("t.json")));
  REQUIRE_MESSAGE(given.status == 0, given.err);
  const hec::Session s = hec::parse_session(slurp(tmp("t.json")));
  REQUIRE(s.target);
  CHECK(s.target->type == "charuco");
  CHECK(hec::target_point_count(*s.target) == 24);
  CHECK(s.target->marker == doctest::Approx(0.018256));
  // From a file, in the unit the session is written in (here millimetres).
  write(tmp("grid.json"), R"({"type": "circles", "cols": 10, "rows": 10, "spacing": 25.4, "marked_origin": true})");
  const Run file = run_hec("import moveit " + samples + " --session-unit mm --target @" + quoted(tmp("grid.json")) +
                           " -o " + quoted(tmp("t2.json")));
  REQUIRE_MESSAGE(file.status == 0, file.err);
  const hec::Session g = hec::parse_session(slurp(tmp("t2.json")));
  REQUIRE(g.target);
  CHECK(g.target->spacing == 25.4);
  CHECK(g.length_unit == "mm");
  // Wrong descriptions: exit 1, one line naming the field; nothing written.
  struct Bad {
    std::string target, says;
  };
  for (
      const Bad& b :
      {Bad{R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.03, "marker": 0.04, "dictionary": "DICT_6X6_250"})",
           "target.marker: must be positive and smaller than the square"},
       Bad{R"({"type": "charuco", "squares_x": 5, "squares_y": 7, "square": 0.03, "marker": 0.02, "dictionary": "DICT_9X9"})",
           "target.dictionary"},
       Bad{R"({"type": "circles", "cols": 4, "rows": 4, "spacing": 0.02})", "target.marked_origin"},
       Bad{R"({"type": "ring"})", "describes no points"}, Bad{R"({"type": "charuco", )", "--target: not JSON"}}) {
    CAPTURE(b.target);
    const Run r =
        run_hec("import moveit " + samples + " --target " + quoted(b.target) + " -o " + quoted(tmp("t3.json")));
    CHECK(r.status == 1);
    CHECK(r.err.find(b.says) != std::string::npos);
    CHECK(lines(r.err) == 1);
    CHECK_FALSE(fs::exists(tmp("t3.json")));
  }
  const Run missing = run_hec("import moveit " + samples + " --target @" + quoted(tmp("no-such.json")) + " -o " +
                              quoted(tmp("t3.json")));
  CHECK(missing.status == 4);
  CHECK(missing.err.find("no-such.json") != std::string::npos);
}
