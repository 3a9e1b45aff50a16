// The re-mounted camera (hec.remount): the check of a stored calibration against a few new
// frames, and the accuracy at a working point, against simulated truth over many seeds. The
// stored calibration comes from hec's own calibrate on a simulated session; the new frames are
// drawn here, with the simulator's noise model, at a target placed anew, with the true X or a
// re-mounted one.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <vector>

#include "support/remount.hpp"
#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::mm_options;
using namespace hec::testing::remount;

namespace {

constexpr double rad = std::numbers::pi / 180;

}  // namespace

TEST_CASE(
    "check: the false-alarm rate stays at its nominal 5 % and re-mounts of 0.15 deg and 0.75 mm are found in 5 "
    "frames") {
  // 300 stored calibrations of 20 and 40 frames, each checked against 5 new frames of the same
  // camera and of a re-mounted one. (At 5 %, 300 trials put the rate within 0.025-0.075 with 95 %.)
  for (const int stored_frames : {20, 40}) {
    const Rates r = check_rates(Setup::eye_in_hand, stored_frames, 5, 150, 100);
    std::printf("eye-in-hand, stored %d frames, 5 new: false alarms %.3f, re-mounts found %.3f\n", stored_frames,
                r.false_alarms, r.detected);
    CHECK(r.false_alarms <= 0.09);
    CHECK(r.detected >= 0.9);
  }
  const Rates e = check_rates(Setup::eye_to_hand, 30, 5, 100, 700);
  std::printf("eye-to-hand, stored 30 frames, 5 new: false alarms %.3f, re-mounts found %.3f\n", e.false_alarms,
              e.detected);
  CHECK(e.false_alarms <= 0.1);
  CHECK(e.detected >= 0.9);
}

TEST_CASE("check: three frames are enough to test; a spike frame is left out and named") {
  const Rates three = check_rates(Setup::eye_in_hand, 30, 3, 100, 300);
  std::printf("eye-in-hand, stored 30 frames, 3 new: false alarms %.3f, re-mounts found %.3f\n", three.false_alarms,
              three.detected);
  CHECK(three.false_alarms <= 0.1);
  CHECK(three.detected >= 0.7);
  int named = 0, alarms = 0;
  const int trials = 60;
  for (int k = 0; k < trials; ++k) {
    const Stored s = stored_calibration(30, 500 + unsigned(k), Setup::eye_in_hand);
    const SimulatedSession spiked = new_frames(s, s.truth.truth_X(), 6, 60500 + unsigned(k), 1);
    REQUIRE(spiked.spike_frames.size() == 1);
    const CheckResult r = check_calibration(s.calibration, spiked.frames, {});
    named += r.frames_rejected == spiked.spike_frames;
    alarms += !r.consistent;
    CHECK(r.frames_used.size() + r.frames_rejected.size() == 6);
  }
  CHECK(named >= trials - 2);
  CHECK(alarms <= trials / 8);
  // Fewer than three frames: too few to tell.
  const Stored s = stored_calibration(20, 9, Setup::eye_in_hand);
  const auto two = new_frames(s, s.truth.truth_X(), 2, 9).frames;
  CHECK_THROWS_AS(check_calibration(s.calibration, two, {}), CalibrationError);
}

TEST_CASE("check: the change it reports is the re-mount within its sigma") {
  // 40 re-mounts of 0.5 deg and 2 mm checked with 8 frames: the reported change against the true
  // one, normalised by the reported sigma, RMS about 1.
  double z_rot = 0, z_trans = 0;
  const int trials = 40;
  for (int k = 0; k < trials; ++k) {
    const Stored s = stored_calibration(30, 800 + unsigned(k), Setup::eye_in_hand);
    const Pose moved = remounted(s.truth.truth_X(), 0.5, 2.0, 810 + unsigned(k));
    const CheckResult r = check_calibration(s.calibration, new_frames(s, moved, 8, 820 + unsigned(k)).frames, {});
    REQUIRE(r.X_new);
    CHECK_FALSE(r.consistent);
    const Vector3<double> true_rot = (moved.q * s.calibration.X.q.conjugate()).to_rotation_vector();
    const Vector3<double> true_trans = moved.t - s.calibration.X.t;
    z_rot += (r.change.rotation_vector - true_rot).squaredNorm() /
             (*r.change.rotation_sigma_deg * rad * *r.change.rotation_sigma_deg * rad);
    z_trans += (r.change.translation_vector - true_trans).squaredNorm() /
               (*r.change.translation_sigma * *r.change.translation_sigma);
  }
  const double rms_rot = std::sqrt(z_rot / trials), rms_trans = std::sqrt(z_trans / trials);
  std::printf("change against the true re-mount, in reported sigmas (RMS): rotation %.2f, translation %.2f\n", rms_rot,
              rms_trans);
  CHECK(rms_rot > 0.6);
  CHECK(rms_rot < 1.4);
  CHECK(rms_trans > 0.6);
  CHECK(rms_trans < 1.4);
}

TEST_CASE("accuracy at a point: the sigma there is the realised error of X carried to it") {
  // 40 calibrations of 15 frames (poorly determined, so the lever arm matters): the position of a
  // point 200 mm in front of the camera, through the estimated and the true X, against its sigma.
  const Vector3<double> point(0, 0, 200), off_axis(40, -30, 150);
  for (const Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    double err2 = 0, sigma2 = 0, err2_off = 0, sigma2_off = 0;
    const int trials = 40;
    for (int k = 0; k < trials; ++k) {
      SimulationOptions o;
      o.mode = SimulationMode::cone;
      o.setup = setup;
      o.frames = 15;
      o.seed = 1000 + unsigned(k);
      o.cone_half_angle_deg = 20;
      const SimulatedSession s = simulate(o);
      CalibrationOptions co = mm_options();
      co.points = {point, off_axis};
      const CalibrationResult r = calibrate(s.frames, setup, co);
      REQUIRE(r.point_uncertainty.size() == 2);
      err2 += (r.X * point - s.truth_X() * point).squaredNorm();
      sigma2 += r.point_uncertainty[0].sigma * r.point_uncertainty[0].sigma;
      err2_off += (r.X * off_axis - s.truth_X() * off_axis).squaredNorm();
      sigma2_off += r.point_uncertainty[1].sigma * r.point_uncertainty[1].sigma;
      // The sigma at the point is the covariance carried by first order: a Monte-Carlo draw of X
      // from its covariance gives the same spread at the point.
      if (k == 0) {
        std::mt19937 rng(3);
        std::normal_distribution<double> n;
        const Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(*r.X_covariance);
        double mc = 0;
        const int draws = 20000;
        for (int d = 0; d < draws; ++d) {
          Eigen::Matrix<double, 6, 1> z;
          for (int i = 0; i < 6; ++i) z[i] = n(rng);
          const Eigen::Matrix<double, 6, 1> delta = llt.matrixL() * z;
          const Pose Xd{(Quat::from_rotation_vector(delta.head<3>()) * r.X.q).normalized(), r.X.t + delta.tail<3>()};
          mc += (Xd * point - r.X * point).squaredNorm() / draws;
        }
        CHECK(std::sqrt(mc) == doctest::Approx(r.point_uncertainty[0].sigma).epsilon(0.03));
        const Vector3<double> xyz = r.point_uncertainty[0].sigma_xyz;
        CHECK(xyz.norm() == doctest::Approx(r.point_uncertainty[0].sigma).epsilon(1e-9));
      }
    }
    const double ratio = std::sqrt(err2 / sigma2), ratio_off = std::sqrt(err2_off / sigma2_off);
    std::printf("%s: realised error / sigma at the point (RMS over 40): %.2f on the axis, %.2f off it\n",
                setup == Setup::eye_in_hand ? "eye-in-hand" : "eye-to-hand", ratio, ratio_off);
    CHECK(ratio > 0.7);
    CHECK(ratio < 1.4);
    CHECK(ratio_off > 0.7);
    CHECK(ratio_off < 1.4);
  }
}

TEST_CASE("accuracy at a point: a tolerance stated there decides the verdict") {
  SimulationOptions o;
  o.mode = SimulationMode::cone;
  o.frames = 20;
  o.seed = 4;
  const SimulatedSession s = simulate(o);
  CalibrationOptions co = mm_options();
  co.points = {Vector3<double>(0, 0, 200)};
  const CalibrationResult plain = calibrate(s.frames, s.setup, co);
  REQUIRE(plain.point_uncertainty.size() == 1);
  const double three_sigma = 3 * plain.point_uncertainty[0].sigma;
  auto has = [](const CalibrationResult& r, const std::string& code) {
    for (const auto& f : r.quality.findings)
      if (f.code == code) return f.alarming;
    return false;
  };
  co.tolerance.at_point = three_sigma * 0.5;
  const CalibrationResult tight = calibrate(s.frames, s.setup, co);
  CHECK(tight.quality.verdict == Verdict::weak);
  CHECK(has(tight, "point_uncertain"));
  co.tolerance.at_point = three_sigma * 2;
  co.tolerance.translation = 1e-6;  // the translation's own condition is replaced by the point's
  const CalibrationResult loose = calibrate(s.frames, s.setup, co);
  CHECK_FALSE(has(loose, "point_uncertain"));
  CHECK_FALSE(has(loose, "translation_uncertain"));
}

TEST_CASE("check: a long session of new frames is checked too, its spikes named") {
  const Stored s = stored_calibration(30, 31, Setup::eye_in_hand);
  const SimulatedSession many = new_frames(s, s.truth.truth_X(), 60, 32, 3);
  REQUIRE(many.spike_frames.size() == 3);
  const CheckResult r = check_calibration(s.calibration, many.frames, {});
  CHECK(r.frames_rejected == many.spike_frames);
  CHECK(r.consistent);
  const SimulatedSession moved = new_frames(s, remounted(s.truth.truth_X(), 0.1, 0.5, 33), 60, 34, 3);
  CHECK_FALSE(check_calibration(s.calibration, moved.frames, {}).consistent);
}

TEST_CASE(
    "prior: a short, poorly spread session after a re-mount is better with the stored X than without, sigma honest") {
  // 30 re-mounts drawn from a spread of 0.15 deg and 0.75 mm per axis; each new session 6 frames
  // about axes in a 5-degree cone. Errors against the new truth: the frames alone, the stored X
  // alone, and both.
  const PriorBenefit b = prior_benefit(30, 2000);
  std::printf(
      "prior: rotation error RMS frames alone %.4f, stored X %.4f, both %.4f deg; translation %.3f, %.3f, %.3f mm; "
      "error / sigma %.2f, %.2f; prior used %d of %d\n",
      b.rot_data, b.rot_stored, b.rot_fused, b.tr_data, b.tr_stored, b.tr_fused, b.z_rot, b.z_tr, b.used, b.trials);
  CHECK(b.used >= b.trials - 1);
  CHECK(b.rot_fused <= 1.05 * std::min(b.rot_data, b.rot_stored));
  CHECK(b.tr_fused <= 1.05 * std::min(b.tr_data, b.tr_stored));
  CHECK(b.tr_fused < 0.8 * b.tr_data);
  CHECK(b.z_rot > 0.6);
  CHECK(b.z_rot < 1.5);
  CHECK(b.z_tr > 0.6);
  CHECK(b.z_tr < 1.5);
}

TEST_CASE("prior: a wrong prior is named and not followed") {
  // The camera moved by 2 deg and 10 mm while the spread says 0.15 deg and 0.75 mm.
  int named = 0;
  const int trials = 20;
  for (int k = 0; k < trials; ++k) {
    const Stored s = stored_calibration(30, 2300 + unsigned(k), Setup::eye_in_hand);
    const Pose X_now = remounted(s.truth.truth_X(), 2, 10, 2400 + unsigned(k));
    const SimulatedSession fresh = short_session(X_now, 2500 + unsigned(k));
    const CalibrationResult alone = calibrate(fresh.frames, fresh.setup, mm_options());
    const CalibrationResult r = calibrate(fresh.frames, fresh.setup, with_prior(s.calibration, 0.15, 0.75));
    REQUIRE(r.prior);
    if (!r.prior->used) {
      ++named;
      CHECK(r.X.t.isApprox(alone.X.t, 1e-12));
      CHECK(r.prior->rotation_deg > 1);
      bool finding = false;
      for (const auto& f : r.quality.findings) finding |= f.code == "prior_inconsistent";
      CHECK(finding);
    }
  }
  CHECK(named >= trials - 1);
}

TEST_CASE("next pose with a prior: the predicted uncertainty, and at the working point, is what recording it gives" *
          doctest::test_suite("study")) {
  // The simulated endoscope re-mounted (spread 0.15 deg, 0.75 mm per axis), its stored X as the
  // prior; three steps from the poor start session, each suggestion recorded and calibrated.
  std::vector<double> ratio_r, ratio_t, ratio_p;
  int used = 0, steps = 0;
  const Vector3<double> point(0, 0, 100);
  for (unsigned seed = 1; seed <= 10; ++seed) {
    GuidanceScenario g = guidance_scenario(GuidanceScenarioKind::trocar, 5000 + seed, 6, 10.0);
    CalibrationOptions cal = mm_options();
    cal.prior = endoscope_prior(g.hand_T_camera, 5100 + seed, 0.15, 0.75);
    cal.points = {point};
    g.hand_T_camera = remount_drawn(g.hand_T_camera, 0.15, 0.75, 5200 + seed);
    auto frames = hec::testing::start_frames(g);
    GuidanceOptions go;
    go.target_point = g.target_point;
    go.alternatives = 0;
    go.candidates = 500;
    for (int step = 0; step < 3; ++step) {
      const NextPose n = suggest_next_pose(frames, g.setup, cal, go);
      REQUIRE(n.current);
      REQUIRE(n.current->prior);
      const PoseSuggestion& s = n.suggestions.front();
      REQUIRE(s.predicted);
      REQUIRE(s.predicted_points.size() == 1);
      frames.push_back(observe(g, s.base_T_hand, static_cast<int>(frames.size())));
      const CalibrationResult r = calibrate(frames, g.setup, cal);
      REQUIRE(r.uncertainty);
      REQUIRE(r.point_uncertainty.size() == 1);
      ++steps;
      used += n.current->prior->used && r.prior && r.prior->used;
      ratio_r.push_back(s.predicted->rotation_deg / r.uncertainty->rotation_deg);
      ratio_t.push_back(s.predicted->translation / r.uncertainty->translation);
      ratio_p.push_back(s.predicted_points[0].sigma / r.point_uncertainty[0].sigma);
    }
  }
  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  std::printf(
      "next pose with a prior: predicted / obtained, median of %d steps: rotation %.3f, translation %.3f, "
      "at the point %.3f; prior used in %d\n",
      steps, median(ratio_r), median(ratio_t), median(ratio_p), used);
  CHECK(used >= steps - 2);
  for (const auto* v : {&ratio_r, &ratio_t, &ratio_p}) {
    CHECK(median(*v) > 0.8);
    CHECK(median(*v) < 1.25);
  }
}

TEST_CASE("next pose at a working point: the sigma it predicts there is what recording the pose gives" *
          doctest::test_suite("study")) {
  // Without a prior the prediction scales the calibration's covariance at the point by the model's
  // shrinking; after recording, the calibration's own sigma there (its residuals' scale).
  std::vector<double> ratio;
  for (const auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar}) {
    for (unsigned seed = 1; seed <= 10; ++seed) {
      const GuidanceScenario g = guidance_scenario(kind, 5300 + seed);
      CalibrationOptions cal = mm_options();
      cal.points = {Vector3<double>(0, 0, 150), Vector3<double>(30, -20, 400)};
      GuidanceOptions go;
      go.target_point = g.target_point;
      go.alternatives = 0;
      go.candidates = 500;
      auto frames = hec::testing::start_frames(g);
      for (int step = 0; step < 3; ++step) {
        const PoseSuggestion s = suggest_next_pose(frames, g.setup, cal, go).suggestions.front();
        REQUIRE(s.predicted_points.size() == 2);
        frames.push_back(observe(g, s.base_T_hand, static_cast<int>(frames.size())));
        const CalibrationResult r = calibrate(frames, g.setup, cal);
        REQUIRE(r.point_uncertainty.size() == 2);
        for (std::size_t k = 0; k < 2; ++k) {
          CHECK(s.predicted_points[k].point == cal.points[k]);
          ratio.push_back(s.predicted_points[k].sigma / r.point_uncertainty[k].sigma);
        }
      }
    }
  }
  std::sort(ratio.begin(), ratio.end());
  std::printf(
      "next pose at working points: predicted / obtained sigma there, median of %zu: %.3f (quartiles %.3f, "
      "%.3f)\n",
      ratio.size(), ratio[ratio.size() / 2], ratio[ratio.size() / 4], ratio[3 * ratio.size() / 4]);
  CHECK(ratio[ratio.size() / 2] > 0.7);
  CHECK(ratio[ratio.size() / 2] < 1.4);
}
