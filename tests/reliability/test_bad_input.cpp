// The bad-input suite, numeric extremes and degenerate motions (docs/reliability.md): sessions
// built here from a known hand_T_camera X and base_T_target Y (camera_T_target = (H X)^-1 Y),
// fed to `hec calibrate`. Each case asserts the exit status (docs/cli.md) and that the one-line
// message names what is wrong; a solvable case must land on the known X. The malformed-file
// classes of the tool issue are in tests/tool/test_tool.cpp ("bad session files").
#include <doctest/doctest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fmt/core.h>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>
#include "support/files.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
const std::string hec_bin = std::string(HEC_BINARY_DIR) + "/bin/hec";

fs::path tmp_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::path(HEC_BINARY_DIR) / "test-reliability" / ("bad-input-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

using hec::testing::slurp;

struct Run {
  int status = -1;  ///< exit status; -1 when killed by a signal or by the timeout
  std::string out, err;
};

Run calibrate(const std::string& name, const std::string& text, const std::string& flags = "") {
  const fs::path path = tmp_dir() / (name + ".json");
  std::ofstream(path, std::ios::binary) << text;
  const fs::path out = tmp_dir() / (name + ".out"), err = tmp_dir() / (name + ".err");
  const std::string cmd = fmt::format("timeout 30 '{}' calibrate '{}' {} > '{}' 2> '{}' < /dev/null", hec_bin,
                                      path.string(), flags, out.string(), err.string());
  const int rc = std::system(cmd.c_str());
  Run r;
  r.status = WIFEXITED(rc) && WEXITSTATUS(rc) != 124 ? WEXITSTATUS(rc) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

Eigen::Isometry3d make(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t) {
  Eigen::Isometry3d m = Eigen::Isometry3d::Identity();
  if (rotvec.norm() > 0) m.linear() = Eigen::AngleAxisd(rotvec.norm(), rotvec.normalized()).toRotationMatrix();
  m.translation() = t;
  return m;
}

json pose(const Eigen::Isometry3d& m) {
  const Eigen::Quaterniond q(m.linear());
  return {{"q", {q.w(), q.x(), q.y(), q.z()}}, {"t", {m.translation().x(), m.translation().y(), m.translation().z()}}};
}

// The truth of every generated session (eye-in-hand, millimetres).
const Eigen::Isometry3d X = make({0.1, -0.2, 0.3}, {10, 20, 30});
const Eigen::Isometry3d Y = make({0.5, 0.1, -0.2}, {500, 100, -50});

/// A session with these robot poses and exact camera poses.
json session(const std::vector<Eigen::Isometry3d>& hands) {
  json frames = json::array();
  for (std::size_t i = 0; i < hands.size(); ++i)
    frames.push_back(
        {{"index", i}, {"base_T_hand", pose(hands[i])}, {"camera_T_target", pose((hands[i] * X).inverse() * Y)}});
  return {
      {"format", "hec-session"}, {"version", 1}, {"length_unit", "mm"}, {"setup", "eye-in-hand"}, {"frames", frames}};
}

/// `n` robot poses with random rotations (about 35 degrees per axis) and translations (100 mm).
std::vector<Eigen::Isometry3d> random_hands(std::size_t n, bool rotate = true, bool translate = true, unsigned s = 1) {
  std::mt19937 rng(s);
  std::normal_distribution<double> g;
  std::vector<Eigen::Isometry3d> h;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d r(g(rng), g(rng), g(rng)), t(g(rng), g(rng), g(rng));
    h.push_back(make(rotate ? Eigen::Vector3d(r * 0.6) : Eigen::Vector3d::Zero(),
                     translate ? Eigen::Vector3d(t * 100.0) : Eigen::Vector3d::Zero()));
  }
  return h;
}

/// The transform printed by `hec calibrate --json`, compared with the truth X.
void check_lands_on_truth(const Run& r, double max_deg, double max_mm) {
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const json j = json::parse(r.out);
  const json& x = j["hand_T_camera"];
  const Eigen::Quaterniond q(x["q"][0].get<double>(), x["q"][1].get<double>(), x["q"][2].get<double>(),
                             x["q"][3].get<double>());
  const Eigen::Vector3d t(x["t"][0].get<double>(), x["t"][1].get<double>(), x["t"][2].get<double>());
  CHECK(q.normalized().angularDistance(Eigen::Quaterniond(X.linear())) * 180.0 / M_PI < max_deg);
  CHECK((t - X.translation()).norm() < max_mm);
}

/// A refused calibration: the status, one line naming the file, and `what` in the message.
void check_refused(const Run& r, int status, const std::string& what) {
  INFO(r.err);
  CHECK(r.status == status);
  CHECK(lines(r.err) == 1);
  CHECK(r.err.find("hec: ") == 0);
  CHECK(r.err.find(what) != std::string::npos);
}
}  // namespace

TEST_CASE("a single frame: exit 3, too few frames") {
  check_refused(calibrate("single", session(random_hands(1)).dump()), 3,
                "too few usable frames: 1 with a camera pose, at least 3 needed");
}

TEST_CASE("two frames: exit 3, one motion cannot determine the rotation") {
  check_refused(calibrate("two", session(random_hands(2)).dump()), 3, "too few usable frames: 2 with a camera pose");
}

TEST_CASE("all-identical poses: exit 3, no usable motion") {
  check_refused(calibrate("identical", session(std::vector<Eigen::Isometry3d>(10, random_hands(1)[0])).dump()), 3,
                "no relative motion has a camera rotation between 10 and 170 degrees");
}

TEST_CASE("two distinct poses duplicated into 12 frames: exit 3") {
  std::vector<Eigen::Isometry3d> h;
  const auto two = random_hands(2);
  for (int i = 0; i < 6; ++i) h.insert(h.end(), two.begin(), two.end());
  check_refused(calibrate("dup-two", session(h).dump()), 3, "degenerate motion: all camera rotation axes are parallel");
}

TEST_CASE("every frame recorded twice (new index, same poses): the duplicates do not spoil the result") {
  auto h = random_hands(10);
  const auto copy = h;
  h.insert(h.end(), copy.begin(), copy.end());
  check_lands_on_truth(calibrate("dup-all", session(h).dump(), "--json"), 1e-3, 1e-3);
}

TEST_CASE("pure translations: exit 3, rotations too small to calibrate") {
  check_refused(calibrate("pure-translations", session(random_hands(10, false, true)).dump()), 3,
                "no relative motion has a camera rotation between 10 and 170 degrees");
}

TEST_CASE("pure rotations about the hand origin: solvable, lands on the truth") {
  check_lands_on_truth(calibrate("pure-rotations", session(random_hands(10, true, false)).dump(), "--json"), 1e-3,
                       1e-3);
}

TEST_CASE("rotations about a single axis: exit 3, degenerate") {
  std::vector<Eigen::Isometry3d> h;
  for (int i = 0; i < 10; ++i) h.push_back(make(Eigen::Vector3d(0, 0, 0.3 * i), Eigen::Vector3d(10.0 * i, 0, 0)));
  check_refused(calibrate("one-axis", session(h).dump()), 3,
                "degenerate motion: all camera rotation axes are parallel");
}

TEST_CASE("1e308 in one robot translation: refused or rejected, never a non-finite transform") {
  json s = session(random_hands(12));
  s["frames"][3]["base_T_hand"]["t"] = {1e308, 0, 0};
  const Run r = calibrate("big-one", s.dump(), "--json");
  INFO(r.err);
  CHECK(r.status != -1);
  if (r.status == 0)
    check_lands_on_truth(r, 1e-3, 1e-3);
  else
    check_refused(r, 3, "frame 3: base_T_hand.t is too large to compute with (1e+308)");
}

TEST_CASE("1e308 in every translation: exit 3, never a non-finite transform") {
  json s = session(random_hands(10));
  for (auto& f : s["frames"]) {
    f["base_T_hand"]["t"] = {1e308, -1e308, 1e308};
    f["camera_T_target"]["t"] = {-1e308, 1e308, 1e308};
  }
  check_refused(calibrate("big-all", s.dump()), 3, "frame 0: base_T_hand.t is too large to compute with (1e+308)");
}

TEST_CASE("denormal translations everywhere: a finite answer or exit 3, no crash") {
  json s = session(random_hands(10));
  for (auto& f : s["frames"]) {
    f["base_T_hand"]["t"] = {4.9e-324, -4.9e-324, 2.2e-310};
    f["camera_T_target"]["t"] = {2.2e-310, 4.9e-324, 0};
  }
  const Run r = calibrate("denormal-t", s.dump(), "--json");
  INFO(r.err);
  CHECK((r.status == 0 || r.status == 3));
  if (r.status == 0) {
    const json j = json::parse(r.out);
    for (const auto& v : j["hand_T_camera"]["t"]) CHECK(std::isfinite(v.get<double>()));
  }
}

TEST_CASE("denormal quaternion components: read as the same rotation, lands on the truth") {
  json s = session(random_hands(10));
  for (auto& f : s["frames"]) f["base_T_hand"]["q"][2] = f["base_T_hand"]["q"][2].get<double>() + 4.9e-324;
  check_lands_on_truth(calibrate("denormal-q", s.dump(), "--json"), 1e-3, 1e-3);
}

TEST_CASE("non-finite numbers outside base_T_hand name their field") {
  struct Case {
    const char* name;
    std::function<void(json&)> spoil;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"camera-t", [](json& s) { s["frames"][2]["camera_T_target"]["t"][0] = "@INF@"; },
       "frames[2].camera_T_target.t[0]: non-finite number 1e999"},
      {"camera-q", [](json& s) { s["frames"][4]["camera_T_target"]["q"][3] = "@NINF@"; },
       "frames[4].camera_T_target.q[3]: non-finite number -1e999"},
      {"time", [](json& s) { s["frames"][1]["time"] = "@INF@"; }, "frames[1].time"},
      {"joints", [](json& s) { s["frames"][0]["joints"] = {1, 2, 3, 4, 5, 6, "@INF@"}; }, "frames[0].joints[6]"},
      {"truth", [](json& s) { s["ground_truth"] = {{"hand_T_camera", {{"q", {1, 0, 0, 0}}, {"t", {0, "@INF@", 0}}}}}; },
       "ground_truth.hand_T_camera.t[1]"},
  };
  for (const Case& c : cases) {
    json s = session(random_hands(6));
    c.spoil(s);
    std::string text = s.dump();
    for (const auto& [from, to] : {std::pair<std::string, std::string>{"\"@INF@\"", "1e999"}, {"\"@NINF@\"", "-1e999"}})
      for (std::size_t p; (p = text.find(from)) != std::string::npos;) text.replace(p, from.size(), to);
    const Run r = calibrate(std::string("nonfinite-") + c.name, text);
    INFO(c.name, ": ", r.err);
    CHECK(r.status == 2);
    CHECK(lines(r.err) == 1);
    CHECK(r.err.find(c.message) != std::string::npos);
  }
}
