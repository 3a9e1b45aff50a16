// The input doctor end to end, as a user meets it: every shipped real set (MoveIt, ViSP poses,
// ViSP Franka images in both setups, the three ethz-asl streams) with each mistake of the issue
// applied to its session file by this test's own arithmetic; `hec calibrate --json` must name the
// mistake, the `hec fix` command line it prints must write a session that calibrates to the X of
// the correct one. The correct sessions must raise no alarm. Also: importers with the wrong
// convention on the command line, hec fix's own errors, next-pose and the exit-3 line.
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <functional>
#include <map>
#include <numbers>
#include <string>
#include <vector>
#include "support/ethz_asl.hpp"
#include "support/files.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string data_dir = HEC_SOURCE_DIR "/tests/data";
const std::string bin_dir = HEC_BINARY_DIR "/bin";

fs::path tmp_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(HEC_BINARY_DIR) / "tests" / "tool" / ("doctor-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}
std::string tmp(const std::string& name) { return (tmp_dir() / name).string(); }

struct Run {
  int status = -1;
  std::string out, err;
};

/// Runs a shell command line with build/bin first on PATH (the fix commands say `hec fix ...`).
Run run(const std::string& command) {
  static int counter = 0;
  const std::string base = tmp("run" + std::to_string(counter++));
  const std::string cmd = "PATH='" + bin_dir + "':\"$PATH\" timeout 120 " + command + " >'" + base + ".out' 2>'" +
                          base + ".err' </dev/null";
  const int rc = std::system(cmd.c_str());
  Run r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = hec::testing::slurp(base + ".out");
  r.err = hec::testing::slurp(base + ".err");
  return r;
}

json read_json(const std::string& path) { return json::parse(hec::testing::slurp(path)); }
void write_json(const std::string& path, const json& j) { std::ofstream(path) << j.dump(2); }

// ---- Poses as the session file holds them, by Eigen's arithmetic ----

Eigen::Quaterniond quat(const json& p) {
  return Eigen::Quaterniond(p["q"][0].get<double>(), p["q"][1].get<double>(), p["q"][2].get<double>(),
                            p["q"][3].get<double>());
}
Eigen::Vector3d trans(const json& p) {
  return Eigen::Vector3d(p["t"][0].get<double>(), p["t"][1].get<double>(), p["t"][2].get<double>());
}
json pose(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  return {{"q", {q.w(), q.x(), q.y(), q.z()}}, {"t", {t.x(), t.y(), t.z()}}};
}
json inverted(const json& p) {
  const Eigen::Quaterniond qi = quat(p).normalized().conjugate();
  return pose(qi, -(qi * trans(p)));
}
json transposed(const json& p) { return pose(quat(p).conjugate(), trans(p)); }
/// Numbers x y z w read as w x y z.
json xyzw_as_wxyz(const json& p) { return {{"q", {p["q"][1], p["q"][2], p["q"][3], p["q"][0]}}, {"t", p["t"]}}; }
json scaled(const json& p, double k) { return pose(quat(p), trans(p) * k); }

using PoseMap = std::function<json(const json&)>;

void each_robot(json& s, const PoseMap& f) {
  for (auto& fr : s["frames"])
    if (fr.contains("base_T_hand") && !fr["base_T_hand"].is_null()) fr["base_T_hand"] = f(fr["base_T_hand"]);
  if (s.contains("robot_stream"))
    for (auto& r : s["robot_stream"]) r["base_T_hand"] = f(r["base_T_hand"]);
}
void each_camera(json& s, const PoseMap& f) {
  for (auto& fr : s["frames"])
    if (fr.contains("camera_T_target") && !fr["camera_T_target"].is_null())
      fr["camera_T_target"] = f(fr["camera_T_target"]);
}
void shift_camera(json& s, int k) {
  const json frames = s["frames"];
  const int n = int(frames.size());
  for (int i = 0; i < n; ++i) {
    const int j = i + k;
    s["frames"][std::size_t(i)]["camera_T_target"] =
        j >= 0 && j < n ? frames[std::size_t(j)]["camera_T_target"] : json();
    s["frames"][std::size_t(i)].erase("corners");
  }
}

struct Mistake {
  std::string name;
  std::function<void(json&)> apply;
  std::vector<std::string> codes;  // what the doctor may call it (one code except for lengths)
  bool streams = true;             // applies to robot streams too
};

std::vector<Mistake> mistakes() {
  const std::vector<std::string> length{"length_scale_mismatch"};
  return {
      {"robot poses inverted", [](json& s) { each_robot(s, inverted); }, {"robot_poses_inverted"}},
      {"camera poses inverted", [](json& s) { each_camera(s, inverted); }, {"camera_poses_inverted"}},
      {"the other setup",
       [](json& s) {
         s["setup"] = s["setup"] == "eye-in-hand" ? "eye-to-hand" : "eye-in-hand";
         s.erase("ground_truth");
       },
       {"setup_mismatch"}},
      // The rotation conventions are those of the session file itself, as a user's own script writes
      // it (no import record: the quaternions read w x y z).
      {"robot rotations transposed",
       [](json& s) { s.erase("import"), each_robot(s, transposed); },
       {"robot_rotation_convention"}},
      {"camera rotations transposed",
       [](json& s) { s.erase("import"), each_camera(s, transposed); },
       {"camera_rotation_convention"}},
      {"robot quaternions x y z w",
       [](json& s) { s.erase("import"), each_robot(s, xyzw_as_wxyz); },
       {"robot_rotation_convention"}},
      {"camera quaternions x y z w",
       [](json& s) { s.erase("import"), each_camera(s, xyzw_as_wxyz); },
       {"camera_rotation_convention"}},
      {"camera 1000 times", [](json& s) { each_camera(s, [](const json& p) { return scaled(p, 1000); }); }, length},
      {"camera in inches", [](json& s) { each_camera(s, [](const json& p) { return scaled(p, 1 / 25.4); }); }, length},
      {"square 0.8 times", [](json& s) { each_camera(s, [](const json& p) { return scaled(p, 0.8); }); }, length},
      {"camera poses 2 frames late", [](json& s) { shift_camera(s, 2); }, {"pairing_shift"}, false},
      {"camera poses 1 frame early", [](json& s) { shift_camera(s, -1); }, {"pairing_shift"}, false},
  };
}

/// The real sessions: imported (and detected) from tests/data as a user would.
std::map<std::string, std::string> real_sessions() {
  static const std::map<std::string, std::string> sessions = [] {
    std::map<std::string, std::string> out;
    auto ok = [](const Run& r, const std::string& what) {
      if (r.status != 0) FAIL(what << ": " << r.err);
    };
    ok(run("hec import moveit '" + data_dir + "/moveit-eye-to-hand/pose_samples.json' -o '" + tmp("moveit.json") + "'"),
       "moveit");
    out["moveit"] = tmp("moveit.json");
    ok(run("hec import visp '" + data_dir + "/visp-poses-eye-in-hand' -o '" + tmp("visp-poses.json") + "'"), "visp");
    out["visp-poses"] = tmp("visp-poses.json");
    for (const char* set : {"visp-franka-eye-in-hand", "visp-franka-eye-to-hand"}) {
      const std::string raw = tmp(std::string(set) + "-raw.json"), det = tmp(std::string(set) + ".json");
      const std::string setup = std::string(set).find("to-hand") != std::string::npos ? " --setup eye-to-hand" : "";
      ok(run("hec import visp '" + data_dir + "/" + set + "' -o '" + raw + "'" + setup), set);
      ok(run("hec detect '" + raw + "' -o '" + det + "'"), set);
      out[set] = det;
    }
    for (const auto& e : hec::testing::ethz_asl_sets) {
      const std::string path = tmp(std::string(e.name) + ".json");
      ok(run("hec import csv '" + data_dir + "/ethz-asl/" + e.hand + "' '" + data_dir + "/ethz-asl/" + e.camera +
             "' -o '" + path + "'"),
         e.name);
      out[e.name] = path;
    }
    return out;
  }();
  return sessions;
}

/// hec calibrate --json on a session: the result, or the error object of a session it cannot solve.
json calibrate_json(const std::string& path, int* status = nullptr) {
  const Run r = run("hec calibrate '" + path + "' --json");
  if (status) *status = r.status;
  REQUIRE_MESSAGE((r.status == 0 || r.status == 3), path << ": " << r.err);
  return json::parse(r.out);
}

/// The input doctor's first alarming finding (its findings carry a fix).
const json* first_alarm(const json& j) {
  const json& findings = j.contains("error") ? j["findings"] : j["quality"]["findings"];
  for (const auto& f : findings)
    if (f["alarming"].get<bool>() && f.contains("fix")) return &f;
  return nullptr;
}

}  // namespace

namespace hec::testing {
/// Where `hec fix` writes: name.json -> name-fixed.json.
std::string fixed_path(const std::string& path) { return path.substr(0, path.size() - 5) + "-fixed.json"; }
}  // namespace hec::testing

namespace {

std::string x_name(const json& result) { return result.contains("hand_T_camera") ? "hand_T_camera" : "base_T_camera"; }
double metres(const json& result) { return result["length_unit"] == "mm" ? 1e-3 : 1.0; }

/// Rotation (deg) and translation (m) between the X of two results.
std::pair<double, double> difference(const json& a, const json& b) {
  const json& pa = a[x_name(a)];
  const json& pb = b[x_name(b)];
  const double rot = quat(pa).normalized().angularDistance(quat(pb).normalized()) * 180 / std::numbers::pi;
  return {rot, (trans(pa) * metres(a) - trans(pb) * metres(b)).norm()};
}

}  // namespace

TEST_CASE("the shipped real sessions as they are: no alarm from the input doctor") {
  for (const auto& [name, path] : real_sessions()) {
    CAPTURE(name);
    const json r = calibrate_json(path);
    REQUIRE(r.contains("input_check"));
    CHECK(r["input_check"]["checked"].get<bool>());
    CHECK(first_alarm(r) == nullptr);
  }
}

TEST_CASE("every mistake on every shipped real session: named, fixed by the command it prints, X restored") {
  for (const auto& [name, path] : real_sessions()) {
    const json clean_session = read_json(path);
    const bool stream = clean_session.contains("robot_stream");
    const json clean = calibrate_json(path);
    const double sigma_t = clean["uncertainty"]["translation"].get<double>() * metres(clean);
    const double sigma_r = clean["uncertainty"]["rotation_deg"].get<double>();
    // A set whose own length factor the doctor notes (the ViSP Franka eye-in-hand chessboard: its
    // camera lengths are 0.88 times the robot's): a fix may carry that factor too, so the X of the
    // clean set with its note's fix is the other reference.
    std::vector<json> references{clean};
    for (const auto& f : clean["quality"]["findings"])
      if (f["code"] == "length_scale_mismatch" && f.contains("fix")) {
        REQUIRE(run(f["fix"].get<std::string>()).status == 0);
        references.push_back(calibrate_json(hec::testing::fixed_path(path)));
      }
    // What a set's frames can establish of a length factor (1 sigma): a 20 % error of the square size
    // is below the bar on a set that knows its factor only to 5 %.
    const double factor_sigma = clean["input_check"]["readings"][0]["length_factor_sigma"].get<double>();
    for (const Mistake& m : mistakes()) {
      if (stream && !m.streams) continue;
      if (m.name.find("square") != std::string::npos && 4 * factor_sigma > 0.15) continue;
      // On the long streams the slow mistakes only once (the others have shown the same code paths).
      if (stream && std::string(name) != "robot_arm_sim" && m.name != "robot poses inverted" &&
          m.name != "camera quaternions x y z w" && m.name != "camera 1000 times")
        continue;
      CAPTURE(name);
      CAPTURE(m.name);
      json bad = clean_session;
      m.apply(bad);
      const std::string bad_path = tmp(name + "-bad.json");
      write_json(bad_path, bad);
      int status = 0;
      const json r = calibrate_json(bad_path, &status);
      const json* f = first_alarm(r);
      REQUIRE(f != nullptr);
      CHECK(std::find(m.codes.begin(), m.codes.end(), (*f)["code"].get<std::string>()) != m.codes.end());
      CHECK((*f)["text"].get<std::string>().find("record") == std::string::npos);  // no motion advice
      if (status == 3) CHECK(r["error"]["message"].is_string());
      // The fix command as printed, run as printed; the fixed session calibrates to the clean X.
      const Run fix_run = run((*f)["fix"].get<std::string>());
      REQUIRE_MESSAGE(fix_run.status == 0, fix_run.err);
      const std::string fixed = hec::testing::fixed_path(bad_path);
      const json fixed_session = read_json(fixed);
      REQUIRE(fixed_session.contains("corrections"));
      const json again = calibrate_json(fixed);
      CHECK(first_alarm(again) == nullptr);
      const json& reference = *std::min_element(
          references.begin(), references.end(),
          [&](const json& a, const json& b) { return difference(again, a).second < difference(again, b).second; });
      const auto [rot, t] = difference(again, reference);
      // A length factor the fix estimates from the data (not a unit ratio) restores X within X's
      // uncertainty; so does a shift, which loses the frames at the ends; the rest exactly.
      const std::string fix_text = (*f)["fix"].get<std::string>();
      const bool estimated_scale = fix_text.find("length-scale") != std::string::npos &&
                                   m.name.find("1000") == std::string::npos &&
                                   m.name.find("inches") == std::string::npos;
      if (m.name.find("frame") != std::string::npos) {
        CHECK(rot < 3 * sigma_r);
        CHECK(t < 3 * sigma_t);
      } else if (estimated_scale) {
        CHECK(rot < sigma_r);
        CHECK(t < sigma_t);
      } else {
        CHECK(rot < 1e-4);
        CHECK(t < 1e-6);
      }
    }
  }
}

TEST_CASE("an import with the wrong convention on the command line: named, fixed against the import's record") {
  // The ethz-asl files hold x y z w quaternions and target_T_camera; read them otherwise.
  const auto& e = hec::testing::ethz_asl_sets[0];
  const std::string hand = data_dir + "/ethz-asl/" + e.hand, camera = data_dir + "/ethz-asl/" + e.camera;
  const json clean = calibrate_json(real_sessions().at(e.name));
  struct Case {
    std::string options, code, fix_option;
  };
  for (const Case& c : {Case{"--camera-poses camera_T_target", "camera_poses_inverted", "--invert-camera"},
                        Case{"--rotation quat-wxyz", "robot_rotation_convention", "quat-xyzw"},
                        Case{"--camera-rotation quat-wxyz", "camera_rotation_convention", "quat-xyzw"},
                        Case{"--camera-unit mm", "length_scale_mismatch", "--camera-length-scale"}}) {
    CAPTURE(c.options);
    const std::string path = tmp("wrong-import.json");
    REQUIRE(run("hec import csv '" + hand + "' '" + camera + "' -o '" + path + "' " + c.options).status == 0);
    const json r = calibrate_json(path);
    const json* f = first_alarm(r);
    REQUIRE(f != nullptr);
    CHECK((*f)["code"] == c.code);
    CHECK((*f)["fix"].get<std::string>().find(c.fix_option) != std::string::npos);
    REQUIRE(run((*f)["fix"].get<std::string>()).status == 0);
    const json again = calibrate_json(tmp("wrong-import-fixed.json"));
    const auto [rot, t] = difference(again, clean);
    CHECK(rot < 1e-3);
    CHECK(t < 1e-5);
  }
}

TEST_CASE("robot poses exported as KUKA A B C in mm, camera poses as OpenCV rvec and tvec in m") {
  // MoveIt's samples written out as a robot controller and an OpenCV program would, then read with
  // UR's roll-pitch-yaw convention by mistake.
  const json s = read_json(real_sessions().at("moveit"));
  std::ofstream robot(tmp("kuka.csv")), cam(tmp("rvec.csv"));
  robot << "X,Y,Z,A,B,C\n";
  for (const auto& fr : s["frames"]) {
    const Eigen::Matrix3d R = quat(fr["base_T_hand"]).normalized().toRotationMatrix();
    const Eigen::Vector3d t = trans(fr["base_T_hand"]) * 1000;
    const double A = std::atan2(R(1, 0), R(0, 0)), B = std::asin(-R(2, 0)), C = std::atan2(R(2, 1), R(2, 2));
    const double k = 180 / std::numbers::pi;
    robot << t.x() << "," << t.y() << "," << t.z() << "," << A * k << "," << B * k << "," << C * k << "\n";
    const Eigen::AngleAxisd aa(quat(fr["camera_T_target"]).normalized());
    const Eigen::Vector3d rv = aa.axis() * aa.angle(), tc = trans(fr["camera_T_target"]);
    cam << tc.x() << "," << tc.y() << "," << tc.z() << "," << rv.x() << "," << rv.y() << "," << rv.z() << "\n";
  }
  robot.close();
  cam.close();
  const std::string common =
      "hec import csv '" + tmp("kuka.csv") + "' '" + tmp("rvec.csv") +
      "' --robot-unit mm --camera-unit m --camera-rotation rotvec --camera-poses camera_T_target "
      "--setup eye-to-hand -o ";
  const json clean = calibrate_json(real_sessions().at("moveit"));
  // Read right: the same X as MoveIt's own file gives.
  REQUIRE(run(common + "'" + tmp("kuka-right.json") + "' --robot-rotation euler-zyx-deg").status == 0);
  const json right = calibrate_json(tmp("kuka-right.json"));
  CHECK(first_alarm(right) == nullptr);
  CHECK(difference(right, clean).first < 1e-3);
  CHECK(difference(right, clean).second < 1e-5);
  // Read wrong: named, and the fix re-reads the angles.
  REQUIRE(run(common + "'" + tmp("kuka-wrong.json") + "' --robot-rotation fixed-xyz-deg").status == 0);
  const json wrong = calibrate_json(tmp("kuka-wrong.json"));
  const json* f = first_alarm(wrong);
  REQUIRE(f != nullptr);
  CHECK((*f)["code"] == "robot_rotation_convention");
  CHECK((*f)["fix"].get<std::string>().find("--robot-rotation euler-zyx-deg") != std::string::npos);
  REQUIRE(run((*f)["fix"].get<std::string>()).status == 0);
  CHECK(difference(calibrate_json(tmp("kuka-wrong-fixed.json")), clean).first < 1e-3);
}

TEST_CASE("a misread session that cannot be solved: exit 3, the likely cause on the one line, JSON with findings") {
  json s = read_json(real_sessions().at("visp-poses"));
  s.erase("import");
  each_robot(s, xyzw_as_wxyz);
  each_camera(s, inverted);
  // Three frames more than the doctor needs, too few for the solve to stand the misreading.
  write_json(tmp("misread.json"), s);
  const Run text = run("hec calibrate '" + tmp("misread.json") + "'");
  const Run next = run("hec next-pose '" + tmp("misread.json") + "'");
  CHECK(next.status == 3);
  CHECK(next.err.find("no next pose") != std::string::npos);
  CHECK(next.err.find("hec fix") != std::string::npos);
  CHECK(next.out.find("fix: hec fix") != std::string::npos);
  CHECK(next.out.find("Next pose") == std::string::npos);
  if (text.status == 3) {
    CHECK(text.err.find("the likely cause") != std::string::npos);
    CHECK(text.err.find("hec fix") != std::string::npos);
    CHECK(std::count(text.err.begin(), text.err.end(), '\n') == 1);
  } else {
    CHECK(text.out.find("fix: hec fix") != std::string::npos);
  }
}

TEST_CASE("a misread session the solve refuses: exit 3, one line with the likely cause and its fix, JSON on stdout") {
  // MoveIt's samples with every robot pose inverted (the viewer's bundled example).
  json s = read_json(real_sessions().at("moveit"));
  each_robot(s, inverted);
  write_json(tmp("inverted.json"), s);
  const Run text = run("hec calibrate '" + tmp("inverted.json") + "'");
  REQUIRE(text.status == 3);
  CHECK(std::count(text.err.begin(), text.err.end(), '\n') == 1);
  CHECK(text.err.rfind("hec: cannot calibrate: ", 0) == 0);
  CHECK(text.err.find(
            "; the likely cause: the robot poses look inverted (hand_T_base given as base_T_hand) (fix: hec fix " +
            tmp("inverted.json") + " -o " + tmp("inverted-fixed.json") + " --invert-robot)") != std::string::npos);
  const Run js = run("hec calibrate '" + tmp("inverted.json") + "' --json");
  REQUIRE(js.status == 3);
  const json e = json::parse(js.out);
  CHECK(e["error"]["kind"] == "degenerate");
  CHECK(e["findings"][0]["code"] == "robot_poses_inverted");
  CHECK(e["findings"][0]["other_fixes"].size() == 2);
}

TEST_CASE("hec fix: what it refuses, what it records, and nothing else changed") {
  const std::string in = real_sessions().at("visp-poses");
  CHECK(run("hec fix '" + in + "' -o '" + tmp("x.json") + "'").status == 1);                      // nothing asked
  CHECK(run("hec fix '" + in + "' -o '" + tmp("x.json") + "' --setup eye-in-hand").status == 1);  // already
  CHECK(run("hec fix '" + in + "' -o '" + tmp("x.json") + "' --camera-length-scale -2").status == 1);
  CHECK(run("hec fix '" + in + "' -o '" + tmp("x.json") + "' --robot-rotation euler-zyq-deg").status == 1);
  // A rotation vector (the ViSP import's record) cannot be re-read as a quaternion.
  const Run sizes = run("hec fix '" + in + "' -o '" + tmp("x.json") + "' --robot-rotation xyzw");
  CHECK(sizes.status == 1);
  CHECK(sizes.err.find("rotvec") != std::string::npos);
  CHECK(run("hec fix '" + in + "' -o '" + tmp("x.json") + "' --shift-camera 8").status == 2);
  CHECK(run("hec fix '" + tmp("missing.json") + "' -o '" + tmp("x.json") + "' --invert-robot").status == 4);
  // Twice inverted is the original, and the session records both corrections.
  REQUIRE(run("hec fix '" + in + "' -o '" + tmp("once.json") + "' --invert-robot").status == 0);
  REQUIRE(run("hec fix '" + tmp("once.json") + "' -o '" + tmp("twice.json") + "' --invert-robot").status == 0);
  json a = read_json(in), b = read_json(tmp("twice.json"));
  REQUIRE(b["corrections"].size() == 2);
  CHECK(b["corrections"][0]["options"] == json::array({"--invert-robot"}));
  for (std::size_t i = 0; i < a["frames"].size(); ++i) {
    CHECK(quat(a["frames"][i]["base_T_hand"]).angularDistance(quat(b["frames"][i]["base_T_hand"])) < 1e-12);
    CHECK((trans(a["frames"][i]["base_T_hand"]) - trans(b["frames"][i]["base_T_hand"])).norm() < 1e-12);
    CHECK(a["frames"][i]["camera_T_target"] == b["frames"][i]["camera_T_target"]);
  }
  b.erase("corrections");
  for (auto& fr : a["frames"]) fr.erase("base_T_hand");
  for (auto& fr : b["frames"]) fr.erase("base_T_hand");
  CHECK(a == b);
}
