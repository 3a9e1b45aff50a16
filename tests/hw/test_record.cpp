// The recorder end to end: kill it mid-session (every finished frame must survive and the
// session must stay valid, then resume), and sim-robot -> record -> calibrate against the
// simulator's truth.
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fmt/core.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "corners.hpp"
#include "process.hpp"
#include "support/files.hpp"

namespace fs = std::filesystem;
using hec::testing::spawn;
using hec::testing::wait_for;

namespace {
const std::string hec_bin = std::string(HEC_BINARY_DIR) + "/bin/hec";

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::path(HEC_BINARY_DIR) / "test-hw-record" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::optional<nlohmann::json> try_read(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return std::nullopt;
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return std::nullopt;
  return j;
}

Eigen::Quaterniond quat(const nlohmann::json& q) {
  return Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>())
      .normalized();
}
Eigen::Vector3d vec(const nlohmann::json& t) { return {t[0].get<double>(), t[1].get<double>(), t[2].get<double>()}; }

/// `hec sim-robot` on the symlink `link` with `args`; returns its pid once the link exists.
pid_t start_sim_robot(const fs::path& link, std::vector<std::string> args, const fs::path& log) {
  std::vector<std::string> cmd = {hec_bin, "sim-robot", "--link", link.string()};
  cmd.insert(cmd.end(), args.begin(), args.end());
  const pid_t robot = spawn(cmd, log.string());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::is_symlink(link) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return robot;
}

/// A recorded session calibrated by `hec calibrate --json`, against its ground truth.
struct Calibrated {
  nlohmann::json session, result;
  double rotation_error_deg = 0, translation_error = 0;
};
Calibrated calibrate_recording(const fs::path& dir) {
  const fs::path session = dir / "rec" / "session.json";
  const fs::path result = dir / "result.json";
  const int rc = std::system(fmt::format("'{}' calibrate '{}' --json > '{}' 2> '{}'", hec_bin, session.string(),
                                         result.string(), (dir / "calibrate.log").string())
                                 .c_str());
  REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(dir / "calibrate.log"));
  const auto s = try_read(session);
  const auto r = try_read(result);
  REQUIRE(s);
  REQUIRE(r);
  const auto& truth = (*s)["ground_truth"]["hand_T_camera"];
  Calibrated c{*s, *r};
  c.rotation_error_deg =
      quat(truth["q"]).angularDistance(quat((*r)["hand_T_camera"]["q"])) * 180 / 3.14159265358979323846;
  c.translation_error = (vec(truth["t"]) - vec((*r)["hand_T_camera"]["t"])).norm();
  return c;
}
/// `hec record --simulate` of 30 frames on the simulated path of seed 5 into dir/rec, with the
/// target options `target_args`; its log in dir/record.log. Requires success.
void record_simulated_path(const fs::path& dir, std::vector<std::string> target_args) {
  std::vector<std::string> cmd = {hec_bin, "record",      "--simulate", "--frames", "30",       "--interval",
                                  "0.1",   "--no-advice", "--seed",     "5",        "--period", "0.05"};
  cmd.insert(cmd.end(), target_args.begin(), target_args.end());
  cmd.insert(cmd.end(), {"-o", (dir / "rec").string()});
  const int rec = wait_for(spawn(cmd, (dir / "record.log").string()));
  REQUIRE_MESSAGE(rec == 0, hec::testing::slurp(dir / "record.log"));
}

/// `hec detect` on the recording with its camera, corners and poses removed: the intrinsics it
/// estimates from the images (every view of the board, partial ones too) against the synthetic
/// camera's, which the recorder stored; and the frames posed again.
void check_intrinsics_from_images(const fs::path& dir) {
  auto s = try_read(dir / "rec" / "session.json");
  REQUIRE(s);
  const nlohmann::json truth = (*s)["camera"];
  s->erase("camera");
  for (auto& f : (*s)["frames"]) {
    f.erase("corners");
    f.erase("corner_ids");
    f["camera_T_target"] = nullptr;
  }
  const fs::path bare = dir / "rec" / "without-camera.json", detected = dir / "rec" / "detected.json";
  std::ofstream(bare) << s->dump();
  const int rc = std::system(fmt::format("'{}' detect '{}' -o '{}' > '{}' 2>&1", hec_bin, bare.string(),
                                         detected.string(), (dir / "detect.log").string())
                                 .c_str());
  REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(dir / "detect.log"));
  const auto d = try_read(detected);
  REQUIRE(d);
  const auto& K = (*d)["camera"]["K"];
  MESSAGE("intrinsics from the images: fx " << K[0] << " fy " << K[4] << " cx " << K[2] << " cy " << K[5] << " k1 "
                                            << (*d)["camera"]["distortion"][0]);
  CHECK(K[0].get<double>() == doctest::Approx(truth["K"][0].get<double>()).epsilon(0.01));
  CHECK(K[4].get<double>() == doctest::Approx(truth["K"][4].get<double>()).epsilon(0.01));
  CHECK(std::abs(K[2].get<double>() - truth["K"][2].get<double>()) < 3);
  CHECK(std::abs(K[5].get<double>() - truth["K"][5].get<double>()) < 3);
  CHECK(std::abs((*d)["camera"]["distortion"][0].get<double>() - truth["distortion"][0].get<double>()) < 0.03);
  int posed = 0, before = 0;
  for (const auto& f : (*d)["frames"]) posed += f["camera_T_target"].is_null() ? 0 : 1;
  const auto recorded = try_read(dir / "rec" / "session.json");  // (kept: the loop reads into it)
  REQUIRE(recorded);
  for (const auto& f : (*recorded)["frames"]) before += f["camera_T_target"].is_null() ? 0 : 1;
  CHECK(posed >= before - 2);
}
}  // namespace

TEST_CASE("recorder killed mid-session keeps every finished frame and resumes") {
  const fs::path dir = fresh_dir("kill");
  const fs::path session = dir / "session.json";
  const std::vector<std::string> cmd = {hec_bin, "record", "--simulate", "--frames", "12",        "--interval",
                                        "0.05",  "--seed", "4",          "-o",       dir.string()};
  const pid_t pid = spawn(cmd, (dir / "first.log").string());
  // Wait until a few frames are on disk, then kill without warning.
  std::size_t seen = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  while (seen < 4 && std::chrono::steady_clock::now() < deadline) {
    if (auto j = try_read(session)) seen = (*j)["frames"].size();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  REQUIRE(seen >= 4);
  ::kill(pid, SIGKILL);
  CHECK(wait_for(pid) == 128 + SIGKILL);

  // Valid JSON with complete frames, each with its image on disk; hec reads it.
  const auto j = try_read(session);
  REQUIRE(j);
  const std::size_t kept = (*j)["frames"].size();
  CHECK(kept >= seen);
  CHECK(kept < 12);
  for (const auto& f : (*j)["frames"]) {
    CHECK(f["joints"].size() == 7);
    CHECK(fs::exists(dir / f["image"].get<std::string>()));
  }
  // The calibration reads it: exit 0, or 3 where the frames so far cannot determine X; 2 would
  // mean it refused the file.
  const int read =
      std::system(fmt::format("'{}' calibrate '{}' --json > /dev/null 2>&1", hec_bin, session.string()).c_str());
  REQUIRE(WIFEXITED(read));
  CHECK((WEXITSTATUS(read) == 0 || WEXITSTATUS(read) == 3));

  // Resume: the same command completes the session; the first frames are untouched.
  REQUIRE(wait_for(spawn(cmd, (dir / "second.log").string())) == 0);
  const auto k = try_read(session);
  REQUIRE(k);
  REQUIRE((*k)["frames"].size() == 12);
  std::set<int> indices;
  for (const auto& f : (*k)["frames"]) indices.insert(f["index"].get<int>());
  CHECK(indices.size() == 12);
  CHECK(*indices.rbegin() == 11);
  for (std::size_t i = 0; i < kept; ++i) {
    // Same frame (the reader re-normalises q, so compare to rounding, not bit for bit).
    const auto& a = (*k)["frames"][i]["base_T_hand"];
    const auto& b = (*j)["frames"][i]["base_T_hand"];
    CHECK(quat(a["q"]).angularDistance(quat(b["q"])) < 1e-12);
    CHECK((vec(a["t"]) - vec(b["t"])).norm() < 1e-9);
    CHECK((*k)["frames"][i]["image"] == (*j)["frames"][i]["image"]);
  }
}

/// Every frame with a pose keeps its image points, in the order of the target frame its pose
/// refers to (also after the corner order was turned to match the robot motion): the pose
/// reprojects them as closely as the detection reported.
void check_stored_corners(const nlohmann::json& session) {
  int with_corners = 0;
  for (const auto& f : session["frames"]) {
    if (f["camera_T_target"].is_null()) continue;
    CAPTURE(f["index"]);
    const auto rms = hec::testing::corner_reprojection_rms(session, f);
    REQUIRE(rms);
    CHECK(*rms < 1.0);
    CHECK(*rms == doctest::Approx(f["detection"]["reprojection_rms_px"].get<double>()).epsilon(0.01));
    ++with_corners;
  }
  CHECK(with_corners >= 6);
}

TEST_CASE("sim-robot -> record -> calibrate lands within 0.2 degrees and 1 mm of the truth") {
  const fs::path dir = fresh_dir("e2e");
  const fs::path link = dir / "robot";
  const pid_t robot = start_sim_robot(link, {"--seed", "3", "--period", "0.05"}, dir / "robot.log");
  REQUIRE(fs::is_symlink(link));
  const int rec = wait_for(spawn({hec_bin, "record", "--robot", link.string(), "--camera", "sim", "--seed", "3",
                                  "--frames", "40", "--interval", "0.1", "-o", (dir / "rec").string()},
                                 (dir / "record.log").string()));
  ::kill(robot, SIGTERM);
  CHECK(wait_for(robot) == 0);    // ends cleanly on SIGTERM
  CHECK_FALSE(fs::exists(link));  // and removes its link
  REQUIRE(rec == 0);
  const Calibrated c = calibrate_recording(dir);
  MESSAGE("hand_T_camera error: " << c.rotation_error_deg << " deg, " << c.translation_error << " mm");
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);
  check_stored_corners(c.session);
  check_intrinsics_from_images(dir);
}

TEST_CASE("the synthetic camera renders the simulator's world, whatever the recorder's seed") {
  // The world (hand_T_camera, base_T_target) comes over the link, so a recorder without the
  // simulator's --seed records images of the board where the robot looks.
  const fs::path dir = fresh_dir("seeds");
  const fs::path link = dir / "robot";
  const pid_t robot = start_sim_robot(link, {"--seed", "9", "--period", "0.05"}, dir / "robot.log");
  REQUIRE(fs::is_symlink(link));
  const int rec = wait_for(spawn({hec_bin, "record", "--robot", link.string(), "--camera", "sim", "--frames", "30",
                                  "--interval", "0.1", "--no-advice", "-o", (dir / "rec").string()},
                                 (dir / "record.log").string()));
  ::kill(robot, SIGTERM);
  CHECK(wait_for(robot) == 0);
  REQUIRE_MESSAGE(rec == 0, hec::testing::slurp(dir / "record.log"));
  const Calibrated c = calibrate_recording(dir);
  std::size_t found = 0;
  for (const auto& f : c.session["frames"]) found += f["camera_T_target"].is_null() ? 0 : 1;
  // The simulator's path takes the board partly out of view at many poses: which part of the
  // path 30 frames see depends on how fast the recorder runs (natively about 22 of 30 frames
  // show the whole board, under the sanitizers 8 to 24). With a world the recorder made up,
  // none would, and the calibration below would fail.
  CHECK(found >= 6);
  MESSAGE("sim-robot seed 9, recorder without a seed: " << c.rotation_error_deg << " deg, " << c.translation_error
                                                        << " mm");
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);
}

TEST_CASE("guided simulated recording: advice after every frame, --until reached, result within 3 sigma of the truth") {
  const fs::path dir = fresh_dir("guided");
  const int rec = wait_for(spawn({hec_bin, "record", "--simulate", "--guided", "--until", "0.03,0.2", "--frames", "45",
                                  "--joint-speed", "300", "--seed", "3", "-o", (dir / "rec").string()},
                                 (dir / "record.log").string()));
  const std::string log = hec::testing::slurp(dir / "record.log");
  INFO(log);
  REQUIRE(rec == 0);
  CHECK(log.find("the uncertainty is within --until (0.03 deg, 0.2 mm): done") != std::string::npos);
  CHECK(log.find("hec record:   verdict ") != std::string::npos);
  CHECK(log.find("hec record:   next: From the current pose") != std::string::npos);
  const Calibrated c = calibrate_recording(dir);
  CHECK(c.session["frames"].size() < 45);
  CHECK(c.session["frames"].size() >= 6);  // fewer leave the uncertainty itself unknown: not --until
  int guided = 0;
  for (const auto& f : c.session["frames"]) guided += f.contains("guidance") ? 1 : 0;
  CHECK(guided >= 1);  // frames recorded where next-pose sent the robot (one may reach --until)
  const double sr = c.result["uncertainty"]["rotation_deg"].get<double>(),
               st = c.result["uncertainty"]["translation"].get<double>();
  MESSAGE("guided: " << c.session["frames"].size() << " frames, error " << c.rotation_error_deg << " deg / "
                     << c.translation_error << " mm, one sigma " << sr << " deg / " << st << " mm");
  CHECK(sr <= 0.03);
  CHECK(st <= 0.2);
  CHECK(c.rotation_error_deg <= 3 * sr);
  CHECK(c.translation_error <= 3 * st);
  check_stored_corners(c.session);

  // Before the next operation: a guided re-calibration with the stored result as the prior and
  // --until at a working point 100 mm in front of the camera.
  const fs::path again = fresh_dir("guided-prior");
  const int rec2 = wait_for(spawn({hec_bin,
                                   "record",
                                   "--simulate",
                                   "--guided",
                                   "--prior",
                                   (dir / "result.json").string(),
                                   "--prior-spread",
                                   "0.15,0.75",
                                   "--point",
                                   "0,0,100",
                                   "--until",
                                   "0.03,0.3",
                                   "--frames",
                                   "45",
                                   "--joint-speed",
                                   "300",
                                   "--seed",
                                   "4",
                                   "-o",
                                   (again / "rec").string()},
                                  (again / "record.log").string()));
  const std::string log2 = hec::testing::slurp(again / "record.log");
  INFO(log2);
  REQUIRE(rec2 == 0);
  CHECK(log2.find("mm at the working point; with the prior)") != std::string::npos);
  CHECK(log2.find("the uncertainty is within --until (0.03 deg, 0.3 mm): done") != std::string::npos);
  const auto s2 = try_read(again / "rec" / "session.json");
  REQUIRE(s2);
  MESSAGE("guided with the prior: " << (*s2)["frames"].size() << " frames");
  CHECK((*s2)["frames"].size() < 45);
}

TEST_CASE("stream recording: robot stream and timed images; calibrate finds the simulated camera latency; resumable") {
  const fs::path dir = fresh_dir("stream");
  // The frames span 3 to 10 s natively, longer under the sanitizers. At 0.05 s per path pose that
  // is the whole simulated path; at the default 0.2 s it was a varying part of it, sometimes one
  // that rotates about nearly one axis (then hec rightly reports parallel axes and a weak result).
  const std::vector<std::string> cmd = {
      hec_bin,    "record", "--simulate",          "--stream", "--frames", "40", "--interval", "0.05",
      "--period", "0.05",   "--camera-latency-ms", "40",       "--seed",   "3",  "-o",         (dir / "rec").string()};
  const int rc = wait_for(spawn(cmd, (dir / "record.log").string()));
  REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(dir / "record.log"));
  const Calibrated c = calibrate_recording(dir);
  REQUIRE(c.session["robot_stream"].size() > 200);
  CHECK_FALSE(c.session["frames"][0].contains("base_T_hand"));
  CHECK(c.session["ground_truth"]["time_offset"].get<double>() == -0.04);
  // The image stamped t was taken 40 ms earlier: the offset is -40 ms (the link's own delay
  // is a fraction of a millisecond).
  const double offset = c.result["time_offset"]["seconds"].get<double>();
  MESSAGE("stream: offset " << offset * 1e3 << " ms, error " << c.rotation_error_deg << " deg, " << c.translation_error
                            << " mm");
  CHECK(std::abs(offset + 0.04) < 2e-3);
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);

  // Resumed: more frames, the stream continued after a pause longer than any interpolation gap.
  std::vector<std::string> more = cmd;
  more[5] = "50";  // --frames
  REQUIRE(wait_for(spawn(more, (dir / "resume.log").string())) == 0);
  const auto s = try_read(dir / "rec" / "session.json");
  REQUIRE(s);
  CHECK((*s)["frames"].size() == 50);
  CHECK((*s)["robot_stream"].size() > c.session["robot_stream"].size());
  for (std::size_t i = 0; i < c.session["robot_stream"].size(); ++i)
    REQUIRE((*s)["robot_stream"][i]["time"] == c.session["robot_stream"][i]["time"]);  // kept as recorded
}

TEST_CASE("ChArUco board larger than the view: hec record --target keeps the frames that show part of it") {
  // The same simulated path with a chessboard and with a ChArUco board of the same size (its
  // squares 25 mm, 8 x 6 inner corners; the path takes it partly out of view at many poses). A
  // chessboard counts only where it is whole; the coded board wherever enough of it is seen.
  const std::string charuco =
      R"({"type": "charuco", "squares_x": 9, "squares_y": 7, "square": 25, "marker": 18, "dictionary": "DICT_5X5_100"})";
  const fs::path board_dir = fresh_dir("charuco-board"), coded_dir = fresh_dir("charuco");
  record_simulated_path(board_dir, {"--cols", "8", "--rows", "6", "--square", "25"});
  record_simulated_path(coded_dir, {"--target", charuco});
  const auto count = [](const nlohmann::json& s, bool partial_only) {
    int n = 0;
    for (const auto& f : s["frames"])
      if (!f["camera_T_target"].is_null())
        n += !partial_only || (f.contains("corner_ids") && f["corner_ids"].size() < 48) ? 1 : 0;
    return n;
  };
  const auto board_session = try_read(board_dir / "rec" / "session.json");
  REQUIRE(board_session);
  const Calibrated c = calibrate_recording(coded_dir);
  CHECK(c.session["target"]["type"] == "charuco");
  const int seen = count(c.session, false), partial = count(c.session, true), whole = count(*board_session, false);
  MESSAGE("30 frames: the ChArUco board posed in " << seen << " (" << partial << " of them partial views), the "
                                                   << "chessboard in " << whole << "; X from the ChArUco frames "
                                                   << c.rotation_error_deg << " deg, " << c.translation_error << " mm");
  CHECK(partial >= 3);
  CHECK(seen >= whole + 3);
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);
  // The board is never flipped (its markers fix its frame), and the image criterion takes the
  // partial views.
  const fs::path image = coded_dir / "image.json";
  REQUIRE(std::system(fmt::format("'{}' calibrate '{}' --criterion image --json > '{}' 2>/dev/null", hec_bin,
                                  (coded_dir / "rec" / "session.json").string(), image.string())
                          .c_str()) == 0);
  const auto r = try_read(image);
  REQUIRE(r);
  CHECK((*r)["criterion"] == "image");
  // Without intrinsics, `hec detect` estimates them from the partial views.
  check_intrinsics_from_images(coded_dir);
  {
    // And so does the recorder with a camera that has none (here a folder of those images): its
    // last pass estimates them and poses the board.
    const fs::path live = fresh_dir("charuco-live"), link = live / "robot";
    const pid_t robot = start_sim_robot(link, {"--seed", "5", "--period", "0.05"}, live / "robot.log");
    REQUIRE(fs::is_symlink(link));
    const int recorded = wait_for(
        spawn({hec_bin, "record", "--robot", link.string(), "--camera", (coded_dir / "rec" / "frames").string(),
               "--frames", "12", "--interval", "0.1", "--target", charuco, "-o", (live / "rec").string()},
              (live / "record.log").string()));
    ::kill(robot, SIGTERM);
    wait_for(robot);
    REQUIRE_MESSAGE(recorded == 0, hec::testing::slurp(live / "record.log"));
    const auto s = try_read(live / "rec" / "session.json");
    REQUIRE(s);
    REQUIRE(s->contains("camera"));
    CHECK((*s)["camera"]["K"][0].get<double>() ==
          doctest::Approx(c.session["camera"]["K"][0].get<double>()).epsilon(0.01));
    int posed = 0;
    for (const auto& f : (*s)["frames"]) posed += f["camera_T_target"].is_null() ? 0 : 1;
    CHECK(posed >= 8);
  }

  // Bad targets for the recorder: named, nothing recorded.
  const fs::path bad = fresh_dir("charuco-bad");
  const auto refused = [&](std::vector<std::string> extra, const std::string& says) {
    std::vector<std::string> cmd = {hec_bin, "record", "--simulate", "--frames", "3", "-o", (bad / "rec").string()};
    cmd.insert(cmd.end(), extra.begin(), extra.end());
    CHECK(wait_for(spawn(cmd, (bad / "log").string())) == 1);
    const std::string log = hec::testing::slurp(bad / "log");
    CHECK_MESSAGE(log.find(says) != std::string::npos, log);
    CHECK_FALSE(fs::exists(bad / "rec" / "session.json"));
  };
  refused({"--target", charuco, "--cols", "8"}, "not both");
  refused({"--target", R"({"type": "apriltag", "square": 30})"},
          "renders chessboards, circle grids, ChArUco boards and AprilGrids");
  refused({"--target", R"({"type": "charuco", "squares_x": 9})"}, "target.squares_y");
  refused({"--target", R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 5, "tag": 24, "spacing": 0.3, "family": "x"})"},
          "not an AprilTag family");
}

TEST_CASE("AprilGrid larger than the view: hec record --target records Kalibr's grid, its partial views posed") {
  // Kalibr's AprilGrid of 6 x 5 tags of 30 mm (225 x 186 mm), on the simulated path of the
  // ChArUco case: tags found by their ids wherever part of the grid is seen, the pose never
  // flipped, X near the simulator's truth.
  const std::string grid = R"({"type": "aprilgrid", "tags_x": 6, "tags_y": 5, "tag": 30, "spacing": 0.25,
                               "family": "tag36h11"})";
  const fs::path dir = fresh_dir("aprilgrid");
  record_simulated_path(dir, {"--target", grid});
  const Calibrated c = calibrate_recording(dir);
  CHECK(c.session["target"]["type"] == "aprilgrid");
  CHECK(c.session["target"]["spacing"] == 0.25);
  int seen = 0, partial = 0;
  for (const auto& f : c.session["frames"]) {
    if (f["camera_T_target"].is_null()) continue;
    ++seen;
    partial += f.contains("corner_ids") && f["corner_ids"].size() < 120 ? 1 : 0;
  }
  MESSAGE("30 frames: the AprilGrid posed in " << seen << " (" << partial << " partial views); X "
                                               << c.rotation_error_deg << " deg, " << c.translation_error << " mm");
  CHECK(seen >= 10);
  CHECK(partial >= 3);
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);
  check_stored_corners(c.session);
  check_intrinsics_from_images(dir);
}

TEST_CASE("circle grid: hec record --target renders ROS-Industrial's modified grid and records its whole views") {
  // A 10 x 10 grid of dots 8 mm apart, its origin marked by a larger dot, on the simulated path:
  // found where it is whole in the image, numbered from the marked dot (so never turned), X near
  // the simulator's truth; the stored dots agree with the grid's layout.
  const std::string grid = R"({"type": "circles", "cols": 10, "rows": 10, "spacing": 8, "marked_origin": true})";
  const fs::path dir = fresh_dir("circles");
  record_simulated_path(dir, {"--target", grid});
  const Calibrated c = calibrate_recording(dir);
  CHECK(c.session["target"]["type"] == "circles");
  int seen = 0;
  for (const auto& f : c.session["frames"]) seen += f["camera_T_target"].is_null() ? 0 : 1;
  MESSAGE("30 frames: the circle grid posed in " << seen << "; X " << c.rotation_error_deg << " deg, "
                                                 << c.translation_error << " mm");
  CHECK(seen >= 6);  // (9 on this seed; 19 and 21 on seeds 11 and 12)
  CHECK(c.rotation_error_deg < 0.2);
  CHECK(c.translation_error < 1.0);
  check_stored_corners(c.session);
}
