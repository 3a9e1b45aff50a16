// Accuracy of the pipeline on simulated endoscope sessions with known truth (Schmidt et al.
// 2003, section 5): clean data, pose spikes against the oracle, temporal order vs best pairs,
// and the cone of rotation axes down to parallel.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

namespace {
struct Errors {
  double rot_deg = 0, trans = 0;
};
Errors errors_of(const CalibrationResult& r, const SimulatedSession& s) {
  return {rotation_error_deg(r.X, s.truth_X()), translation_error(r.X, s.truth_X())};
}
/// The same solver told the true inlier frames: drop the spike frames, best pairs + refinement.
CalibrationResult oracle(const SimulatedSession& s, CalibrationOptions o) {
  std::vector<Observation> clean;
  for (const auto& f : s.frames)
    if (!std::binary_search(s.spike_frames.begin(), s.spike_frames.end(), f.index)) clean.push_back(f);
  o.method = Method::best_pairs;
  return calibrate(clean, s.setup, o);
}
}  // namespace

TEST_CASE("clean endoscope session at endoscope-scale noise") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    CAPTURE(seed);
    SimulationOptions so;
    so.frames = 60;
    so.seed = seed;
    so.camera_rotation_noise_deg = 0.03;
    so.camera_translation_noise = 0.1;
    so.robot_rotation_noise_deg = 0.02;
    so.robot_translation_noise = 0.1;
    const auto s = simulate(so);
    const auto r = calibrate(s.frames, s.setup, {});
    const auto e = errors_of(r, s);
    CHECK(e.rot_deg < 0.05);
    CHECK(e.trans < 0.5);
    CHECK(r.frames_rejected.size() <= 1);
  }
}

TEST_CASE("15-30 % spike frames: near the oracle, spikes found") {
  for (double fraction : {0.15, 0.2, 0.3}) {
    double robust_rot = 0, robust_t = 0, oracle_rot = 0, oracle_t = 0;
    std::size_t found = 0, reported = 0, spikes = 0;
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      SimulationOptions so;
      so.frames = 60;
      so.seed = seed;
      so.spike_fraction = fraction;
      so.spike_rotation_deg = 2;
      so.spike_translation = 5;
      const auto s = simulate(so);
      const auto r = calibrate(s.frames, s.setup, {});
      const auto o = oracle(s, {});
      const auto er = errors_of(r, s), eo = errors_of(o, s);
      robust_rot += er.rot_deg;
      robust_t += er.trans;
      oracle_rot += eo.rot_deg;
      oracle_t += eo.trans;
      const std::set<int> truth(s.spike_frames.begin(), s.spike_frames.end());
      for (int f : r.frames_rejected) found += truth.count(f);
      reported += r.frames_rejected.size();
      spikes += truth.size();
    }
    CAPTURE(fraction);
    CAPTURE(robust_rot);
    CAPTURE(oracle_rot);
    CAPTURE(robust_t);
    CAPTURE(oracle_t);
    CHECK(robust_rot <= 1.25 * oracle_rot);
    CHECK(robust_t <= 1.25 * oracle_t);
    CHECK(double(found) >= 0.8 * double(spikes));    // recall
    CHECK(double(found) >= 0.8 * double(reported));  // precision
  }
}

TEST_CASE("ALF-like sequences: temporal order is far worse than best pairs") {
  for (int frames : {55, 100}) {
    double temporal_t = 0, best_t = 0, temporal_r = 0, best_r = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const auto s = simulate(alf_like_options(frames, seed));
      CalibrationOptions o;
      o.refine = false;  // the paper's linear method
      o.method = Method::temporal;
      const auto t = errors_of(calibrate(s.frames, s.setup, o), s);
      o.method = Method::best_pairs;
      const auto b = errors_of(calibrate(s.frames, s.setup, o), s);
      temporal_t += t.trans;
      best_t += b.trans;
      temporal_r += t.rot_deg;
      best_r += b.rot_deg;
    }
    CAPTURE(frames);
    CAPTURE(temporal_t);
    CAPTURE(best_t);
    CAPTURE(temporal_r);
    CAPTURE(best_r);
    CHECK(temporal_t >= 5 * best_t);
  }
}

TEST_CASE("cone of rotation axes: parallel is refused, wider cones get better") {
  SimulationOptions so;
  so.mode = SimulationMode::cone;
  so.frames = 30;
  so.cone_half_angle_deg = 0;
  const auto s0 = simulate(so);
  CHECK_THROWS_AS(calibrate(s0.frames, s0.setup, {}), CalibrationError);
  std::vector<double> errs;
  for (double cone : {2.0, 20.0, 60.0}) {
    so.cone_half_angle_deg = cone;
    double err = 0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      so.seed = seed;
      const auto s = simulate(so);
      CalibrationOptions o;
      o.method = Method::best_pairs;
      err += errors_of(calibrate(s.frames, s.setup, o), s).trans;
    }
    errs.push_back(err);
  }
  CAPTURE(errs[0]);
  CAPTURE(errs[1]);
  CAPTURE(errs[2]);
  CHECK(errs[0] > 3 * errs[1]);  // a narrow cone is much worse...
  CHECK(errs[0] > 3 * errs[2]);
}

TEST_CASE("eye-to-hand simulated session") {
  SimulationOptions so;
  so.mode = SimulationMode::cone;
  so.setup = Setup::eye_to_hand;
  so.frames = 30;
  so.cone_half_angle_deg = 60;
  const auto s = simulate(so);
  const auto r = calibrate(s.frames, s.setup, {});
  CHECK(rotation_error_deg(r.X, s.truth_X()) < 0.1);
  CHECK(translation_error(r.X, s.truth_X()) < 1.0);
}

// The reported one-sigma uncertainty must match the actual spread of the estimate: over many
// noisy data sets, the mean squared error against the truth divided by the mean reported
// variance is about 1 (it would be far below 1 if the uncertainty were inflated, far above if
// it were optimistic). Checked for small (8 frames, as in the ViSP sets) and larger sessions,
// in both setups, with the noise on the camera poses (as the refinement's weights assume) and
// on the robot poses (where they are wrong).
TEST_CASE("reported uncertainty matches the spread of the estimate" * doctest::test_suite("study")) {
  for (bool robot_noise : {false, true}) {
    for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
      for (int n : {8, 30}) {
        double err_r = 0, var_r = 0, err_t = 0, var_t = 0;
        for (unsigned seed = 0; seed < 150; ++seed) {
          const double cam = robot_noise ? 0 : 2e-3, rob = robot_noise ? 2e-3 : 0;
          const auto s = hec::testing::make_synthetic(n, 1000 + seed, setup, cam, cam, rob, rob);
          const auto r = calibrate(s.frames, setup);
          REQUIRE(r.uncertainty);
          err_r += std::pow(rotation_error_deg(r.X, s.X), 2);
          var_r += std::pow(r.uncertainty->rotation_deg, 2);
          err_t += std::pow(translation_error(r.X, s.X), 2);
          var_t += std::pow(r.uncertainty->translation, 2);
        }
        const double ratio_r = err_r / var_r, ratio_t = err_t / var_t;
        MESSAGE(std::string(robot_noise ? "robot" : "camera")
                << " noise, " << to_string(setup) << ", " << n
                << " frames: squared error / reported variance: rotation " << ratio_r << ", translation " << ratio_t);
        CHECK(ratio_r > 0.5);
        CHECK(ratio_r < 1.6);
        CHECK(ratio_t > 0.5);
        CHECK(ratio_t < 1.6);
      }
    }
  }
}

TEST_CASE("the camera's depth noise 4x its lateral noise: the weighted refinement's uncertainty stays honest" *
          doctest::test_suite("study")) {
  // hec.refine's estimate_frame_noise and frame_noise_weights at work (55 frames, the endoscope).
  double err_r = 0, var_r = 0, err_t = 0, var_t = 0;
  for (std::uint64_t seed = 0; seed < 80; ++seed) {
    SimulationOptions o;
    o.frames = 55;
    o.seed = 5000 + seed;
    o.camera_depth_noise_factor = 4;
    const auto s = simulate(o);
    const auto r = calibrate(s.frames, s.setup, hec::testing::mm_options());
    REQUIRE(r.uncertainty);
    err_r += std::pow(rotation_error_deg(r.X, s.truth_X()), 2);
    var_r += std::pow(r.uncertainty->rotation_deg, 2);
    err_t += std::pow(translation_error(r.X, s.truth_X()), 2);
    var_t += std::pow(r.uncertainty->translation, 2);
  }
  MESSAGE("squared error / reported variance: rotation " << err_r / var_r << ", translation " << err_t / var_t);
  CHECK(err_r / var_r > 0.5);
  CHECK(err_r / var_r < 1.6);
  CHECK(err_t / var_t > 0.5);
  CHECK(err_t / var_t < 1.6);
}

TEST_CASE("no uncertainty without refinement") {
  const auto s = hec::testing::make_synthetic(10, 3, Setup::eye_in_hand, 1e-3, 1e-3, 0, 0);
  CalibrationOptions o;
  o.refine = false;
  CHECK_FALSE(calibrate(s.frames, Setup::eye_in_hand, o).uncertainty);
  CHECK(calibrate(s.frames, Setup::eye_in_hand).uncertainty);
}
