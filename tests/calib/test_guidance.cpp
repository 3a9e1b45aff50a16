// Next-pose guidance (hec.guidance) on simulated worlds with known truth: the suggestion keeps
// the constraints (target in view with the TRUE transforms, step limit, trocar), its predicted
// uncertainty is what recording it gives, and it beats random poses drawn under the same rules.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::mm_options;
using hec::testing::start_frames;

namespace {

GuidanceOptions options_for(const GuidanceScenario& g) {
  GuidanceOptions o;
  o.target_point = g.target_point;
  o.alternatives = 0;
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// Five frames added to the start session, each at the pose `next` picks; the robot reaches it
/// exactly and both sensors add their noise. Returns the calibration of all frames.
template <class Next>
CalibrationResult add_five(const GuidanceScenario& g, Next next) {
  auto frames = start_frames(g);
  std::vector<Pose> truth = g.start;
  for (int k = 0; k < 5; ++k) {
    truth.push_back(next(frames, truth.back(), k));
    frames.push_back(observe(g, truth.back(), static_cast<int>(frames.size())));
  }
  return calibrate(frames, g.setup, mm_options());
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (const double x : v) s += x * x;
  return std::sqrt(s / double(v.size()));
}
}  // namespace

TEST_CASE("a trocar point is found in endoscope poses, and none in free poses") {
  const auto g = guidance_scenario(GuidanceScenarioKind::trocar, 3, 8);
  const auto exact = find_fulcrum(g.start, 1.0);
  REQUIRE(exact);
  CHECK((exact->point - *g.fulcrum).norm() < 0.01);
  std::vector<Pose> measured;
  for (const auto& f : start_frames(g)) measured.push_back(f.base_T_hand);
  const auto noisy = find_fulcrum(measured, 2.0);
  REQUIRE(noisy);
  CHECK((noisy->point - *g.fulcrum).norm() < 1.0);
  // The simulator's endoscope paths pass through its trocar point too.
  SimulationOptions so;
  so.frames = 40;
  const auto s = simulate(so);
  std::vector<Pose> path;
  for (const auto& f : s.frames) path.push_back(f.base_T_hand);
  const auto sim = find_fulcrum(path, 2.0);
  REQUIRE(sim);
  CHECK((sim->point - Vector3<double>(600, 0, 300)).norm() < 1.0);
  // Random poses pass through no common point; nor do too few poses define one.
  const auto free = hec::testing::make_synthetic(20, 5);
  std::vector<Pose> hands;
  for (const auto& f : free.frames) hands.push_back(f.base_T_hand.scaled(100));
  CHECK_FALSE(find_fulcrum(hands, 2.0));
  CHECK_FALSE(find_fulcrum(std::span(g.start).first(3), 1.0));
}

TEST_CASE("next-pose keeps the target in view, the step limit and the trocar (checked with the truth)") {
  for (const auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar}) {
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      CAPTURE(int(kind));
      CAPTURE(seed);
      const auto g = guidance_scenario(kind, seed);
      const auto frames = start_frames(g);
      GuidanceOptions o = options_for(g);
      o.alternatives = 2;
      const NextPose n = suggest_next_pose(frames, g.setup, mm_options(), o);
      REQUIRE(n.basis == "information");
      REQUIRE(!n.suggestions.empty());
      double dmin = 1e300, dmax = 0, off = 0, tilt = 0;
      for (const auto& H : g.start) {
        const TargetView v = true_view(g, H);
        dmin = std::min(dmin, v.distance);
        dmax = std::max(dmax, v.distance);
        off = std::max(off, v.off_axis / deg);
        tilt = std::max(tilt, v.tilt / deg);
      }
      for (const auto& s : n.suggestions) {
        // In view, with the true X and Y: the margins of the options plus a little for the
        // difference between the estimate and the truth.
        const TargetView v = true_view(g, s.base_T_hand);
        CHECK(v.distance > 0.97 * dmin / (1 + o.distance_margin));
        CHECK(v.distance < 1.03 * dmax * (1 + o.distance_margin));
        CHECK(v.off_axis / deg < off + o.angle_margin_deg + 3);
        CHECK(v.tilt / deg < std::min(tilt + o.angle_margin_deg, 80.0) + 3);
        // Within the step limit of some recorded pose.
        bool near = false;
        for (const auto& f : frames)
          near |= angle_between(f.base_T_hand.q, s.base_T_hand.q) / deg <= n.step_limit.rotation_deg + 1e-9 &&
                  (f.base_T_hand.t - s.base_T_hand.t).norm() <= n.step_limit.translation + 1e-9;
        CHECK(near);
        if (kind == GuidanceScenarioKind::trocar) {
          // Through the true trocar point: within the 2 mm that tissue tolerates (the options aim
          // at 1 mm, `trocar_tolerance`, at 3 sigma of an estimate from 6 frames).
          CHECK(trocar_offset(g, s.base_T_hand) < 2.0);
        }
      }
      REQUIRE(n.fulcrum.has_value() == (kind == GuidanceScenarioKind::trocar || n.fulcrum.has_value()));
      // A given step limit holds too.
      o.max_step = StepLimit{8, 40};
      const NextPose m = suggest_next_pose(frames, g.setup, mm_options(), o);
      for (const auto& s : m.suggestions) {
        bool near = false;
        for (const auto& f : frames)
          near |= angle_between(f.base_T_hand.q, s.base_T_hand.q) / deg <= 8 + 1e-9 &&
                  (f.base_T_hand.t - s.base_T_hand.t).norm() <= 40 + 1e-9;
        CHECK(near);
      }
    }
  }
}

TEST_CASE("the predicted uncertainty is what recording the pose gives" * doctest::test_suite("study")) {
  std::vector<double> ratio_r, ratio_t;
  for (const auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar}) {
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      const auto g = guidance_scenario(kind, seed);
      auto frames = start_frames(g);
      for (int step = 0; step < 3; ++step) {
        const NextPose n = suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
        const PoseSuggestion& s = n.suggestions.front();
        REQUIRE(s.predicted);
        REQUIRE(n.current->uncertainty);
        CHECK(s.predicted->rotation_deg < n.current->uncertainty->rotation_deg);
        frames.push_back(observe(g, s.base_T_hand, static_cast<int>(frames.size())));
        const auto r = calibrate(frames, g.setup, mm_options());
        REQUIRE(r.uncertainty);
        ratio_r.push_back(s.predicted->rotation_deg / r.uncertainty->rotation_deg);
        ratio_t.push_back(s.predicted->translation / r.uncertainty->translation);
      }
    }
  }
  MESSAGE("predicted / obtained one sigma, median of 60 steps: rotation " << median(ratio_r) << ", translation "
                                                                          << median(ratio_t));
  CHECK(median(ratio_r) > 0.7);
  CHECK(median(ratio_r) < 1.4);
  CHECK(median(ratio_t) > 0.7);
  CHECK(median(ratio_t) < 1.4);
}

TEST_CASE("guided poses shrink the error of X faster than random poses under the same constraints" *
          doctest::test_suite("study")) {
  for (const auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar}) {
    std::vector<double> err[2], sigma[2];
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      for (int random = 0; random < 2; ++random) {
        const auto g = guidance_scenario(kind, seed);
        auto frames = start_frames(g);
        GuidanceOptions o = options_for(g);
        o.random = random == 1;
        for (int k = 0; k < 4; ++k) {
          o.seed = static_cast<unsigned>(seed * 100 + std::uint64_t(k));
          const auto n = suggest_next_pose(frames, g.setup, mm_options(), o);
          frames.push_back(observe(g, n.suggestions.front().base_T_hand, static_cast<int>(frames.size())));
        }
        const auto r = calibrate(frames, g.setup, mm_options());
        err[random].push_back(angle_between(r.X.q, g.hand_T_camera.q) / deg * 100 + (r.X.t - g.hand_T_camera.t).norm());
        sigma[random].push_back(r.uncertainty->rotation_deg * 100 + r.uncertainty->translation);
      }
    }
    CAPTURE(int(kind));
    MESSAGE(
        "after 4 added frames, median over 10 seeds of (100 x rotation error in deg + translation error in mm): guided "
        << median(err[0]) << ", random " << median(err[1]) << "; of the same for one sigma: guided " << median(sigma[0])
        << ", random " << median(sigma[1]));
    // At a trocar known only from its 3-degree cone both strategies may turn the shaft only
    // where the trocar's uncertainty allows, which leaves the guidance less to choose from.
    CHECK(median(err[0]) < (kind == GuidanceScenarioKind::free_robot ? 0.7 : 1.0) * median(err[1]));
    CHECK(median(sigma[0]) < 0.6 * median(sigma[1]));
  }
}

TEST_CASE("at a trocar every suggestion keeps the shaft within the trocar tolerance of the true point") {
  // Fresh endoscope sessions whose camera rotation axes lie in a 1-, 3- or 10-degree cone (the
  // trocar point is then free by millimetres along the pan axis), five frames added one after
  // the other at the suggestions, the robot going exactly where it is told. Frames placed at a
  // suggestion pass the estimate of the point whether it is right or not: the guidance must not
  // take them for evidence (before, the shaft passed up to 8-27 mm from the true point).
  const double tolerance = GuidanceOptions{}.trocar_tolerance;
  double worst = 0;
  int suggestions = 0;
  for (const double cone : {1.0, 3.0, 10.0})
    for (std::uint64_t seed = 301; seed <= 310; ++seed) {
      CAPTURE(cone);
      CAPTURE(seed);
      const auto g = guidance_scenario(GuidanceScenarioKind::trocar, seed, 6, cone);
      add_five(g, [&](const std::vector<Observation>& frames, const Pose&, int k) {
        GuidanceOptions o = options_for(g);
        o.seed = static_cast<unsigned>(seed * 10 + std::uint64_t(k));
        const NextPose n = suggest_next_pose(frames, g.setup, mm_options(), o);
        const Pose& H = n.suggestions.front().base_T_hand;
        const double off = trocar_offset(g, H);
        CHECK(off <= tolerance);
        worst = std::max(worst, off);
        ++suggestions;
        if (n.fulcrum && n.basis == "information") {
          CHECK(n.fulcrum->reference_frames == 6);
          CHECK(n.fulcrum->reference_point_sigma > 0);
        }
        return H;
      });
    }
  MESSAGE("worst offset of ", suggestions, " suggestions from the true trocar point: ", worst, " mm");
}

TEST_CASE("at a trocar known exactly, guided frames beat random pivots about it" * doctest::test_suite("study")) {
  // The same sessions (10-degree cone), five frames at the suggestions with the trocar point given
  // against five random pivots of 10-40 degrees about the true point: the strongest control.
  std::vector<double> er[2], et[2];
  for (std::uint64_t seed = 401; seed <= 416; ++seed) {
    const auto g = guidance_scenario(GuidanceScenarioKind::trocar, seed, 6, 10);
    for (int strategy = 0; strategy < 2; ++strategy) {
      const CalibrationResult r = add_five(g, [&](const std::vector<Observation>& frames, const Pose& now, int k) {
        if (strategy == 1) return random_trocar_pivot(g, now, std::uint64_t(k));
        GuidanceOptions o = options_for(g);
        o.seed = static_cast<unsigned>(seed * 10 + std::uint64_t(k));
        o.fulcrum_mode = GuidanceOptions::FulcrumMode::given;
        o.fulcrum_point = *g.fulcrum;
        return suggest_next_pose(frames, g.setup, mm_options(), o).suggestions.front().base_T_hand;
      });
      er[strategy].push_back(hec::testing::rotation_error_deg(r.X, g.hand_T_camera));
      et[strategy].push_back(hec::testing::translation_error(r.X, g.hand_T_camera));
    }
  }
  MESSAGE("guided / random pivots, RMS over 16 seeds: rotation ", rms(er[0]) / rms(er[1]), ", translation ",
          rms(et[0]) / rms(et[1]));
  CHECK(rms(er[0]) <= 0.7 * rms(er[1]));
  CHECK(rms(et[0]) <= 0.7 * rms(et[1]));
}

TEST_CASE("too little data: a generic suggestion about a new axis; no usable frame: an error") {
  const auto g = guidance_scenario(GuidanceScenarioKind::free_robot, 2);
  auto frames = start_frames(g);
  frames.resize(1);
  const NextPose one = suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
  CHECK(one.basis == "generic");
  REQUIRE(one.suggestions.size() == 1);
  CHECK(angle_between(one.suggestions[0].base_T_hand.q, frames[0].base_T_hand.q) / deg ==
        doctest::Approx(30).epsilon(1e-6));
  CHECK_FALSE(one.suggestions[0].predicted);

  frames = start_frames(g);
  frames.resize(2);
  const NextPose two = suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
  CHECK(two.basis == "generic");
  // The hand's rotation axes, recorded and suggested: perpendicular.
  const Quat recorded = frames[0].base_T_hand.q.conjugate() * frames[1].base_T_hand.q;
  const Quat suggested = frames[1].base_T_hand.q.conjugate() * two.suggestions[0].base_T_hand.q;
  const double cosine =
      std::abs(recorded.canonical().to_axis_angle().axis.dot(suggested.canonical().to_axis_angle().axis));
  CHECK(cosine < 0.05);

  for (auto& f : frames) f.camera_T_target.reset();
  try {
    suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
    FAIL("expected a CalibrationError");
  } catch (const CalibrationError& e) {
    CHECK(e.kind() == CalibrationError::Kind::too_few_frames);
    CHECK(std::string(e.what()).find("no usable frame") != std::string::npos);
  }
}

TEST_CASE("a generic step the robot cannot reach: another axis or a smaller turn that it can") {
  const auto g = guidance_scenario(GuidanceScenarioKind::free_robot, 2);
  auto frames = start_frames(g);
  frames.resize(2);
  GuidanceOptions o = options_for(g);
  const NextPose free = suggest_next_pose(frames, g.setup, mm_options(), o);
  REQUIRE(free.basis == "generic");
  const Pose first = free.suggestions.front().base_T_hand;
  // A robot that cannot reach the first choice, nor anything turned 20 degrees or more from now.
  const Pose now = frames.back().base_T_hand;
  int asked = 0;
  o.reachable = [&](const Pose& H) {
    ++asked;
    return angle_between(H.q, first.q) > 1 * deg && angle_between(H.q, now.q) < 20 * deg;
  };
  const NextPose limited = suggest_next_pose(frames, g.setup, mm_options(), o);
  REQUIRE(limited.suggestions.size() == 1);
  const PoseSuggestion& s = limited.suggestions.front();
  CHECK(asked > 1);
  CHECK(o.reachable(s.base_T_hand));
  CHECK(s.step_rotation_deg == doctest::Approx(15));
  CHECK(angle_between(s.base_T_hand.q, now.q) / deg == doctest::Approx(15).epsilon(1e-6));
  // Nothing reachable: the first choice stays, for the caller to report.
  o.reachable = [](const Pose&) { return false; };
  const NextPose none = suggest_next_pose(frames, g.setup, mm_options(), o);
  CHECK(angle_between(none.suggestions.front().base_T_hand.q, first.q) < 1e-9);
}

TEST_CASE(
    "generic first steps at a trocar: a tilt about the trocar point found, no larger than keeps the shaft within the "
    "trocar tolerance of the real point") {
  // Six poses through the trocar in a narrow cone, two of them with the target seen: too little
  // for an estimate. The step is a 30-degree tilt about the trocar point found, or less when the
  // point is known too poorly for the shaft to stay within the trocar tolerance of the real one
  // (a recorder that drives the robot takes this step too); then a note says why.
  int capped = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    CAPTURE(seed);
    const auto g = guidance_scenario(GuidanceScenarioKind::trocar, seed, 6, seed <= 10 ? 1.0 : 40.0);
    auto frames = start_frames(g);
    for (std::size_t i = 0; i < 4; ++i) frames[i].camera_T_target.reset();
    const GuidanceOptions o = options_for(g);
    const NextPose n = suggest_next_pose(frames, g.setup, mm_options(), o);
    REQUIRE(n.basis == "generic");
    REQUIRE(n.fulcrum);
    const PoseSuggestion& s = n.suggestions.front();
    // Turning by theta about a point 3 sigma off moves the shaft by 2 (3 sigma) sin(theta / 2).
    const double allowed_deg = 2 * std::asin(std::min(1.0, o.trocar_tolerance / (6 * n.fulcrum->point_sigma))) / deg;
    const bool poor = allowed_deg < 30;
    CHECK(s.step_rotation_deg == doctest::Approx(std::min(30.0, allowed_deg)));
    CHECK(angle_between(s.base_T_hand.q, frames.back().base_T_hand.q) / deg == doctest::Approx(s.step_rotation_deg));
    // The suggested shaft passes the trocar point found as closely as the recorded ones do ...
    const Vector3<double> u = s.base_T_hand.q.rotate(n.fulcrum->line_direction);
    const Vector3<double> v = n.fulcrum->point - s.base_T_hand * n.fulcrum->line_point;
    CHECK((v - u * u.dot(v)).norm() < 3 * n.fulcrum->rms_distance + 1e-6);
    // ... and the real one within the tolerance, beyond where the current pose passes it.
    CHECK(trocar_offset(g, s.base_T_hand) < trocar_offset(g, frames.back().base_T_hand) + o.trocar_tolerance);
    if (s.step_rotation_deg >= 1) CHECK(s.instruction.find("deg about the trocar point") != std::string::npos);
    CHECK((s.instruction.find("(3 sigma) only: the turn is kept to") != std::string::npos) == poor);
    capped += poor ? 1 : 0;
  }
  MESSAGE("tilts kept smaller than 30 degrees: " << capped << " of 20");
  CHECK(capped > 0);   // a 1-degree cone leaves the point poorly known
  CHECK(capped < 20);  // a 40-degree one, not always
}

TEST_CASE("same seed, same suggestion; eye-to-hand sessions get one too") {
  const auto g = guidance_scenario(GuidanceScenarioKind::trocar, 4);
  const auto frames = start_frames(g);
  const auto a = suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
  const auto b = suggest_next_pose(frames, g.setup, mm_options(), options_for(g));
  CHECK(a.suggestions.front().base_T_hand.t == b.suggestions.front().base_T_hand.t);
  CHECK(a.suggestions.front().instruction == b.suggestions.front().instruction);

  SimulationOptions so;
  so.mode = SimulationMode::cone;
  so.setup = Setup::eye_to_hand;
  so.frames = 12;
  so.cone_half_angle_deg = 8;
  const auto s = simulate(so);
  const auto n = suggest_next_pose(s.frames, s.setup, mm_options());
  REQUIRE(n.basis == "information");
  const Pose& H = n.suggestions.front().base_T_hand;
  // With the true transforms the target origin is in front of the camera.
  const Pose C = s.truth_X().inverse() * H * s.truth_Y();
  CHECK(C.t.z() > 0);
  CHECK(n.suggestions.front().predicted->translation < n.current->uncertainty->translation);
}
