// `hec calibrate --criterion image` on a simulated recording (`hec record --simulate`: rendered
// chessboard images, detected corners, the simulator's truth): both criteria against the truth
// with their uncertainty, --refine-intrinsics from perturbed intrinsics back to the simulator's
// camera, the fallback on a session without corners, and bad options.
#include <doctest/doctest.h>

#include <algorithm>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fmt/core.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/files.hpp"

namespace fs = std::filesystem;

namespace {

const std::string hec_bin = std::string(HEC_BINARY_DIR) + "/bin/hec";
const fs::path work = fs::path(HEC_BINARY_DIR) / "test-image-cli";

int run(const std::string& cmd) { return std::system(cmd.c_str()) == 0 ? 0 : 1; }

nlohmann::json read_json(const fs::path& p) {
  std::ifstream in(p);
  return nlohmann::json::parse(in);
}

void write_json(const fs::path& p, const nlohmann::json& j) { std::ofstream(p) << j.dump(2); }

/// One recording for all cases (made on first use).
const fs::path& recording() {
  static const fs::path session = [] {
    fs::remove_all(work);
    fs::create_directories(work);
    const int rc = run(fmt::format(
        "'{}' record --simulate --frames 24 --interval 0.1 --period 0.05 --seed 6 --no-advice -o '{}' > '{}' 2>&1",
        hec_bin, (work / "rec").string(), (work / "record.log").string()));
    REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(work / "record.log"));
    return work / "rec" / "session.json";
  }();
  return session;
}

struct Outcome {
  nlohmann::json result;
  double rotation_error_deg = 0, translation_error = 0;
};

/// `hec calibrate SESSION ARGS --json`, and the error of X against the session's truth.
Outcome calibrate(const fs::path& session, const std::string& args) {
  const fs::path out = work / "result.json", log = work / "calibrate.log";
  const int rc = run(fmt::format("'{}' calibrate '{}' {} --json > '{}' 2> '{}'", hec_bin, session.string(), args,
                                 out.string(), log.string()));
  REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(log));
  Outcome o;
  o.result = read_json(out);
  const auto truth = read_json(session)["ground_truth"]["hand_T_camera"];
  const auto q = [](const nlohmann::json& v) {
    return Eigen::Quaterniond(v[0].get<double>(), v[1].get<double>(), v[2].get<double>(), v[3].get<double>());
  };
  const auto t = [](const nlohmann::json& v) {
    return Eigen::Vector3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
  };
  const auto& X = o.result["hand_T_camera"];
  o.rotation_error_deg = q(truth["q"]).angularDistance(q(X["q"])) * 180 / 3.14159265358979323846;
  o.translation_error = (t(truth["t"]) - t(X["t"])).norm();
  return o;
}

}  // namespace

// Whether the reported sigma is honest is a claim about many sessions: the 20-seed studies test
// it (tests/hw/test_image_criterion.cpp, tests/calib/test_accuracy.cpp). One real-time recording
// is a single draw whose usable frames vary from 7 to 24 with the machine's load (the simulated
// robot moves while the recorder reads it and renders the image; on a loaded machine 7 frames
// gave one sigma of 0.17 deg and errors of 0.22 and 0.27 deg). So the bound follows the
// recording: within 0.2 deg and 1 mm, or within 3 sigma where the frames give less, with the
// sigma itself capped so that a poor fit cannot excuse itself.
TEST_CASE(
    "both criteria land within 0.2 degrees and 1 mm of the truth, or 3 sigma; the image criterion reports its fit" *
    doctest::test_suite("study")) {
  const Outcome pose = calibrate(recording(), "--criterion pose");
  const Outcome image = calibrate(recording(), "--criterion image");
  CHECK(pose.result["criterion"] == "pose");
  CHECK(image.result["criterion"] == "image");
  CHECK_FALSE(pose.result.contains("image"));
  const auto& fit = image.result["image"];
  CHECK(fit["corners"].get<int>() == 54 * int(fit["frames"].size()));
  CHECK(fit["frames"].size() == image.result["frames_used"].get<std::size_t>());
  CHECK(fit["rms_px"].get<double>() < 0.2);  // the synthetic camera's detection noise
  // The robot's accuracy is estimated unless the held-out check took the hand poses as exact
  // (a single real-time draw: either may win; the rule is tested below).
  CHECK(fit["robot_accuracy"]["estimated"] ==
        (!fit["robot_accuracy"].contains("held_out") || fit["robot_accuracy"]["held_out"]["chosen"] == "corrections"));
  for (const Outcome* o : {&pose, &image}) {
    const double sr = o->result["uncertainty"]["rotation_deg"].get<double>(),
                 st = o->result["uncertainty"]["translation"].get<double>();
    MESSAGE(o->result["criterion"].get<std::string>()
            << ": error " << o->rotation_error_deg << " deg / " << o->translation_error << " mm, one sigma " << sr
            << " deg / " << st << " mm");
    CHECK(sr > 0);
    CHECK(st > 0);
    CHECK(sr < 0.4);
    CHECK(st < 3.0);
    CHECK(o->rotation_error_deg < std::max(0.2, 3 * sr));
    CHECK(o->translation_error < std::max(1.0, 3 * st));
  }
}

TEST_CASE("--refine-intrinsics recovers the simulator's camera from perturbed intrinsics") {
  nlohmann::json s = read_json(recording());
  const nlohmann::json truth_K = s["camera"]["K"], truth_d = s["camera"]["distortion"];
  s["camera"]["K"][0] = truth_K[0].get<double>() * 1.03;  // fx
  s["camera"]["K"][4] = truth_K[4].get<double>() * 0.98;  // fy
  s["camera"]["K"][2] = truth_K[2].get<double>() + 6;     // cx
  s["camera"]["K"][5] = truth_K[5].get<double>() - 4;     // cy
  s["camera"]["distortion"][0] = truth_d[0].get<double>() * 0.7;
  const fs::path perturbed = work / "rec" / "perturbed.json";  // next to frames/, like the original
  write_json(perturbed, s);
  const Outcome fixed = calibrate(perturbed, "--criterion image");
  const Outcome refined = calibrate(perturbed, "--criterion image --refine-intrinsics");
  const auto& in = refined.result["image"]["intrinsics"];
  REQUIRE(in.contains("K"));
  const double rms_fixed = fixed.result["image"]["rms_px"].get<double>(),
               rms_refined = refined.result["image"]["rms_px"].get<double>();
  MESSAGE("RMS reprojection: " << rms_fixed << " px with the perturbed intrinsics, " << rms_refined
                               << " px refined; fx " << in["K"][0] << " (truth " << truth_K[0] << "), cx " << in["K"][2]
                               << " (truth " << truth_K[2] << ")");
  CHECK(rms_fixed > 3 * rms_refined);
  CHECK(rms_refined < 0.2);
  for (const int k : {0, 2, 4, 5}) {
    CAPTURE(k);
    CHECK(std::abs(in["K"][k].get<double>() - truth_K[k].get<double>()) < 1.5);
  }
  CHECK(std::abs(in["sigma"]["fx"].get<double>()) < 1.5);
  // One real-time draw against its sigma (the length of a 3-vector error): 4 sigma, as 3 sigma is
  // passed by chance in a few per cent of draws (under the sanitizers, 0.44 mm at one sigma of
  // 0.11 mm on a recording of 15 frames).
  CHECK(refined.rotation_error_deg <= 4 * refined.result["uncertainty"]["rotation_deg"].get<double>());
  CHECK(refined.translation_error <= 4 * refined.result["uncertainty"]["translation"].get<double>());
  CHECK(in["distortion"].size() == 5);
  // The same camera written as OpenCV's rational model (k4 k5 k6 zero): twelve intrinsics refined
  // and reported, and the same lens found.
  for (int k = 0; k < 3; ++k) s["camera"]["distortion"].push_back(0.0);
  const fs::path rational = work / "rec" / "perturbed-rational.json";
  write_json(rational, s);
  const Outcome refined8 = calibrate(rational, "--criterion image --refine-intrinsics");
  const auto& in8 = refined8.result["image"]["intrinsics"];
  CHECK(in8["distortion"].size() == 8);
  CHECK(in8["sigma"]["distortion"].size() == 8);
  CHECK(refined8.result["image"]["rms_px"].get<double>() < 0.2);
  for (const int k : {0, 2, 4, 5}) {
    CAPTURE(k);
    CHECK(std::abs(in8["K"][k].get<double>() - truth_K[k].get<double>()) < 1.5);
  }
  CHECK(refined8.rotation_error_deg <= 4 * refined8.result["uncertainty"]["rotation_deg"].get<double>());
  CHECK(refined8.translation_error <= 4 * refined8.result["uncertainty"]["translation"].get<double>());
  // The robot's accuracy as estimated with the true intrinsics and after refining perturbed ones,
  // printed: one real-time recording is one draw, and on some (15 frames under load) the first
  // fit with the intrinsics free and the hand poses exact inflates the estimate (0.18 deg /
  // 1.3 mm against 0.027 / 0.056), so it is no pass/fail check here; the 20-seed study in
  // tests/hw/test_image_criterion.cpp is.
  const Outcome truth = calibrate(recording(), "--criterion image");
  MESSAGE("robot accuracy estimated: " << truth.result["image"]["robot_accuracy"] << " with the true intrinsics, "
                                       << refined.result["image"]["robot_accuracy"]
                                       << " refined from perturbed ones; one sigma of X " << truth.result["uncertainty"]
                                       << " and " << refined.result["uncertainty"]);
}

TEST_CASE("a session without corners falls back to the pose criterion with a note") {
  nlohmann::json s = read_json(recording());
  for (auto& f : s["frames"]) f.erase("corners");
  const fs::path bare = work / "rec" / "no-corners.json";
  write_json(bare, s);
  const Outcome o = calibrate(bare, "--criterion image");
  CHECK(o.result["criterion"] == "pose");
  CHECK(o.result["criterion_note"].get<std::string>().find("no frame has corners") != std::string::npos);
  // auto takes the pose criterion silently there (no choice to make); the default is the pose
  // criterion.
  const Outcome quiet = calibrate(bare, "--criterion auto");
  CHECK(quiet.result["criterion"] == "pose");
  CHECK_FALSE(quiet.result.contains("criterion_note"));
  CHECK_FALSE(quiet.result.contains("criterion_choice"));
  CHECK(calibrate(recording(), "").result["criterion"] == "pose");
}

namespace {
/// P(Binomial(n, 1/2) >= k), summed term by term.
double sign_test_p(int k, int n) {
  double p = 0, term = std::pow(0.5, n);  // C(n, 0) / 2^n
  for (int i = 0; i <= n; ++i) {
    if (i >= k) p += term;
    term = term * double(n - i) / double(i + 1);
  }
  return p;
}
}  // namespace

TEST_CASE("--criterion auto takes the criterion that predicts the session's held-out frames better") {
  // On the recording both predict a left-out frame's corners about equally (its own hand pose's
  // error dominates): the image criterion stays unless the pose criterion is both lower and
  // better in more frames than chance allows (sign test at 5 %), and the choice is reported.
  const Outcome automatic = calibrate(recording(), "--criterion auto");
  REQUIRE(automatic.result.contains("criterion_choice"));
  const auto& c = automatic.result["criterion_choice"];
  MESSAGE("the recording: " << c);
  const double pose_px = c["pose_px"].get<double>(), image_px = c["image_px"].get<double>();
  const double p = sign_test_p(c["pose_better"].get<int>(), c["frames"].get<int>());
  CHECK(c["p_value"].get<double>() == doctest::Approx(p).epsilon(1e-9));
  CHECK(c["chosen"] == (pose_px < image_px && p < 0.05 ? "pose" : "image"));
  CHECK(automatic.result["criterion"] == c["chosen"]);
  // The hand corrections were compared too (the robot's accuracy estimated). On a simulated robot
  // with random joint errors they are usually kept, but this is one real-time draw (on a loaded
  // machine 14 frames once favoured exact hand poses in 11): the choice must follow its own
  // numbers, exact only when lower and better in more frames than chance allows (sign test at
  // 5 %). Whether they are kept over many seeds is tests/hw/test_image_criterion.cpp's study.
  REQUIRE(c.contains("hand"));
  const double hand_p = sign_test_p(c["hand"]["exact_better"].get<int>(), c["frames"].get<int>());
  CHECK(c["hand"]["p_value"].get<double>() == doctest::Approx(hand_p).epsilon(1e-9));
  const std::string hand_rule =
      c["hand"]["exact_px"].get<double>() < c["hand"]["corrections_px"].get<double>() && hand_p < 0.05 ? "exact"
                                                                                                       : "corrections";
  CHECK(c["hand"]["chosen"] == hand_rule);
  CHECK(image_px == (c["hand"]["chosen"] == "exact" ? c["hand"]["exact_px"] : c["hand"]["corrections_px"]));
  // --robot-accuracy estimated keeps the corrections without the check.
  const Outcome estimated = calibrate(recording(), "--criterion image --robot-accuracy estimated");
  CHECK(estimated.result["image"]["robot_accuracy"]["estimated"] == true);
  CHECK_FALSE(estimated.result["image"]["robot_accuracy"].contains("held_out"));
  const Outcome image = calibrate(recording(), "--criterion image");
  REQUIRE(image.result["image"]["robot_accuracy"].contains("held_out"));
  CHECK(image.result["image"]["robot_accuracy"]["held_out"]["chosen"] == hand_rule);
  const nlohmann::json frames = read_json(recording())["frames"];
  const auto with_corners =
      std::count_if(frames.begin(), frames.end(), [](const nlohmann::json& f) { return f.contains("corners"); });
  CHECK(c["frames"].get<int>() == int(with_corners));  // each predicted once
  // Frames left out one at a time, or in 10 groups when there are more (calibrate.cpp's max_folds).
  CHECK(c["folds"].get<int>() == std::min<int>(int(with_corners), 10));
  CHECK(pose_px > 0);
  CHECK(pose_px < 1.0);  // the detection noise and the simulated robot's joint noise (median: spikes aside)

  // Intrinsics 2 % / k1 0.02 off: the image criterion with --refine-intrinsics predicts far
  // better than the pose criterion with the wrong intrinsics, and auto takes it.
  nlohmann::json s = read_json(recording());
  s["camera"]["K"][0] = s["camera"]["K"][0].get<double>() * 1.02;
  s["camera"]["K"][4] = s["camera"]["K"][4].get<double>() * 1.02;
  s["camera"]["distortion"][0] = s["camera"]["distortion"][0].get<double>() + 0.02;
  const fs::path wrong = work / "rec" / "wrong-intrinsics.json";
  write_json(wrong, s);
  const Outcome refined = calibrate(wrong, "--criterion auto --refine-intrinsics");
  REQUIRE(refined.result.contains("criterion_choice"));
  const auto& w = refined.result["criterion_choice"];
  MESSAGE("with wrong intrinsics: " << w);
  CHECK(w["chosen"] == "image");
  CHECK(refined.result["criterion"] == "image");
  CHECK(w["image_px"].get<double>() < 0.5 * w["pose_px"].get<double>());
  CHECK(refined.result["image"].contains("intrinsics"));
}

TEST_CASE("the image criterion falls back on corners the target cannot explain; bad options are named") {
  // Corners that the target cannot explain (each frame's in a scrambled order; a wrong square
  // size is no test of this: a board k times larger k times farther looks the same): the pose
  // criterion, and what to check.
  nlohmann::json wrong = read_json(recording());
  for (auto& f : wrong["frames"]) {
    if (!f.contains("corners")) continue;
    const nlohmann::json c = f["corners"];
    for (std::size_t k = 0; k < c.size(); ++k) f["corners"][k] = c[(k * 7) % c.size()];  // 7 is prime to 54
  }
  const fs::path wrong_path = work / "rec" / "scrambled.json";
  write_json(wrong_path, wrong);
  const Outcome w = calibrate(wrong_path, "--criterion image");
  CHECK(w.result["criterion"] == "pose");
  CHECK(w.result["criterion_note"].get<std::string>().find("check target.square and camera") != std::string::npos);

  const fs::path log = work / "bad.log";
  const auto fails_with = [&](const std::string& args, const std::string& text) {
    const int rc = std::system(
        fmt::format("'{}' calibrate '{}' {} > /dev/null 2> '{}'", hec_bin, recording().string(), args, log.string())
            .c_str());
    CHECK(WEXITSTATUS(rc) == 1);
    const std::string err = hec::testing::slurp(log);
    CHECK_MESSAGE(err.find(text) != std::string::npos, err);
  };
  fails_with("--criterion images", "--criterion: expected one of pose, image, auto, got \"images\"");
  fails_with("--criterion pose --refine-intrinsics",
             "--refine-intrinsics: needs the image criterion, not --criterion pose");
  fails_with("--criterion image --robot-accuracy 0.01",
             "--robot-accuracy: expected ROT_DEG,LENGTH (e.g. 0.1,1mm), got \"0.01\"");
  // A corner that is no pixel: the session is refused, naming it.
  nlohmann::json huge = read_json(recording());
  std::size_t with = 0;  // the first frame with corners
  while (with < huge["frames"].size() && !huge["frames"][with].contains("corners")) ++with;
  REQUIRE(with < huge["frames"].size());
  huge["frames"][with]["corners"][5] = {1e200, 3.0};
  const fs::path huge_path = work / "rec" / "huge-corner.json";
  write_json(huge_path, huge);
  const int rc = std::system(
      fmt::format("'{}' calibrate '{}' > /dev/null 2> '{}'", hec_bin, huge_path.string(), log.string()).c_str());
  CHECK(WEXITSTATUS(rc) == 2);
  const std::string refused = hec::testing::slurp(log);
  CHECK_MESSAGE(
      refused.find(fmt::format("frames[{}].corners[5]: is not a pixel of an image", with)) != std::string::npos,
      refused);
}
