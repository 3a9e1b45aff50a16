// The whole pipeline on synthetic data with known truth: accuracy, unit invariance, refusal of
// degenerate data, determinism.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::make_synthetic;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

TEST_CASE("every method recovers X from noise-free data, both setups") {
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    for (Method m : {Method::robust, Method::best_pairs, Method::all_pairs, Method::temporal}) {
      CAPTURE(to_string(m));
      const auto s = make_synthetic(15, 21, setup);
      CalibrationOptions o;
      o.method = m;
      const auto r = calibrate(s.frames, setup, o);
      CHECK(rotation_error_deg(r.X, s.X) < 1e-6);
      CHECK(translation_error(r.X, s.X) < 1e-6);
      CHECK(rotation_error_deg(r.Y, s.Y) < 1e-6);
      CHECK(translation_error(r.Y, s.Y) < 1e-6);
      CHECK(r.frames_rejected.empty());
      CHECK(r.frames_used.size() == 15);
    }
  }
}

TEST_CASE("noisy data: refinement lowers the rotation error, keeps the translation error, both small") {
  // Over 12 seeds, against the same pipeline without the refinement (medians: one seed could go
  // either way).
  std::vector<double> rot_refined, rot_linear, trans_refined, trans_linear;
  for (unsigned seed = 0; seed < 12; ++seed) {
    const auto s = make_synthetic(30, seed, Setup::eye_in_hand, 0.002, 0.005, 0.001, 0.001);
    CalibrationOptions o;
    const auto r = calibrate(s.frames, Setup::eye_in_hand, o);
    o.refine = false;
    const auto linear = calibrate(s.frames, Setup::eye_in_hand, o);
    rot_refined.push_back(rotation_error_deg(r.X, s.X));
    trans_refined.push_back(translation_error(r.X, s.X));
    rot_linear.push_back(rotation_error_deg(linear.X, s.X));
    trans_linear.push_back(translation_error(linear.X, s.X));
    CHECK(r.condition_number > 1);
    CHECK(r.singular_values.size() == 8);
    CHECK(r.motions_inlier > r.motions_selected / 2);
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  MESSAGE("median rotation error " << median(rot_refined) << " deg refined, " << median(rot_linear)
                                   << " linear; translation " << median(trans_refined) << " refined, "
                                   << median(trans_linear) << " linear");
  CHECK(median(rot_refined) < median(rot_linear));
  // With robot noise as large as the camera's, translation gains nothing (the refinement weighs
  // camera residuals); it must not lose more than a tenth.
  CHECK(median(trans_refined) < 1.1 * median(trans_linear));
  CHECK(median(rot_refined) < 0.05);
  CHECK(median(trans_refined) < 0.005);
}

TEST_CASE("the result does not depend on the length unit") {
  auto s = make_synthetic(25, 8, Setup::eye_in_hand, 0.001, 0.002, 0.001, 0.002);
  auto mm = s.frames;
  for (auto& f : mm) {
    f.base_T_hand.t *= 1000;
    f.camera_T_target->t *= 1000;
  }
  for (Method m : {Method::robust, Method::best_pairs, Method::temporal}) {
    CAPTURE(to_string(m));
    CalibrationOptions o;
    o.method = m;
    const auto a = calibrate(s.frames, Setup::eye_in_hand, o);
    const auto b = calibrate(mm, Setup::eye_in_hand, o);
    CHECK((a.X.q.wxyz() - b.X.q.wxyz()).norm() < 1e-9);
    CHECK((a.X.t * 1000 - b.X.t).norm() < 1e-9 * b.X.t.norm());
    CHECK(a.frames_rejected == b.frames_rejected);
    CHECK(a.motions_inlier == b.motions_inlier);
  }
}

TEST_CASE("same seed, same result") {
  const auto s = make_synthetic(20, 2, Setup::eye_in_hand, 0.002, 0.005, 0.001, 0.001);
  const auto a = calibrate(s.frames, Setup::eye_in_hand, {});
  const auto b = calibrate(s.frames, Setup::eye_in_hand, {});
  CHECK(a.X.q == b.X.q);
  CHECK(a.X.t == b.X.t);
}

TEST_CASE("degenerate data and too few frames are refused") {
  // Parallel axes.
  std::vector<Observation> frames;
  const Pose X{Quat::from_axis_angle({1, 2, 3}, 0.4), {0.1, 0.2, 0.3}};
  const Pose Y{Quat::from_axis_angle({0, 1, 0}, 0.3), {1, 0, 2}};
  for (int i = 0; i < 10; ++i) {
    const Pose H{Quat::from_axis_angle({0, 0, 1}, 0.45 * i), {0.1 * i, 0.2, -0.05 * i * i}};
    frames.push_back({i, H, (H * X).inverse() * Y});
  }
  for (Method m : {Method::robust, Method::best_pairs, Method::all_pairs, Method::temporal}) {
    CAPTURE(to_string(m));
    CalibrationOptions o;
    o.method = m;
    try {
      calibrate(frames, Setup::eye_in_hand, o);
      FAIL("parallel axes must be refused");
    } catch (const CalibrationError& e) {
      CHECK(e.kind() == CalibrationError::Kind::degenerate);
      CHECK(std::string(e.what()).find("parallel") != std::string::npos);
    }
  }
  // Two frames; frames without camera pose are skipped and reported.
  auto s = make_synthetic(5, 3);
  s.frames[1].camera_T_target.reset();
  s.frames[3].camera_T_target.reset();
  s.frames[4].camera_T_target.reset();
  CHECK_THROWS_AS(calibrate(s.frames, Setup::eye_in_hand, {}), CalibrationError);
  auto s2 = make_synthetic(8, 3);
  s2.frames[2].camera_T_target.reset();
  const auto r = calibrate(s2.frames, Setup::eye_in_hand, {});
  CHECK(r.frames_skipped == std::vector<int>{2});
  CHECK(r.frames_used.size() == 7);
  // Non-finite numbers.
  auto s3 = make_synthetic(8, 3);
  s3.frames[5].base_T_hand.t.x() = std::nan("");
  CHECK_THROWS_WITH_AS(calibrate(s3.frames, Setup::eye_in_hand, {}), "frame 5: non-finite pose", CalibrationError);
}

TEST_CASE("non-unit quaternions are refused as invalid input") {
  // Found by fuzz_calibrate (tests/fuzz/corpus/calibrate/regression-overflowing-quaternion.bin):
  // a quaternion whose norm overflows normalised to zero and failed a precondition deep inside.
  const auto s = make_synthetic(10, 4, Setup::eye_in_hand, 0, 0, 0, 0);
  const auto refused = [](const std::vector<Observation>& frames, const std::string& message) {
    try {
      (void)calibrate(frames, Setup::eye_in_hand, {});
      FAIL("accepted: ", message);
    } catch (const CalibrationError& e) {
      CHECK(e.kind() == CalibrationError::Kind::invalid_input);
      CHECK(std::string(e.what()) == message);
    }
  };
  auto huge = s.frames;
  huge[2].base_T_hand.q = Quat{1e308, 1e308, 0, 0};
  refused(huge, "frame 2: base_T_hand.q has norm inf, not a unit quaternion");
  auto zero = s.frames;
  zero[4].camera_T_target->q = Quat{0, 0, 0, 0};
  refused(zero, "frame 4: camera_T_target.q has norm 0, not a unit quaternion");
}

TEST_CASE("robust method rejects spike frames of synthetic data") {
  auto s = make_synthetic(30, 12, Setup::eye_in_hand, 0.001, 0.002, 0.0005, 0.001);
  const std::vector<int> spikes = {3, 11, 17, 25};
  std::mt19937 rng(5);
  for (int j : spikes)
    s.frames[std::size_t(j)].base_T_hand =
        s.frames[std::size_t(j)].base_T_hand * hec::testing::small_noise(rng, 0.05, 0.05);
  // Every frame pair as a motion, and a motion graph subsampled to a fifth of them (as for
  // thousands of frames): after the spike frames are dropped, the second keeps its own motions
  // less theirs.
  for (std::size_t max_motions : {std::size_t(0), std::size_t(90)}) {
    CAPTURE(max_motions);
    CalibrationOptions opt;
    opt.max_motions = max_motions;
    const auto r = calibrate(s.frames, Setup::eye_in_hand, opt);
    CHECK(r.frames_rejected == spikes);
    CHECK(r.motions_total == 435);
    CHECK(rotation_error_deg(r.X, s.X) < 0.05);
    CHECK(translation_error(r.X, s.X) < 0.005);
    if (max_motions) CHECK(r.motions_preselected < max_motions);
  }
}

TEST_CASE("calibrate from 4x4 matrices: the same result as from poses, bad matrices named") {
  const auto s = make_synthetic(15, 3, Setup::eye_in_hand, 0.001, 0.001, 0.0005, 0.0005);
  std::vector<Eigen::Matrix4d> hand, camera;
  for (const auto& f : s.frames) {
    hand.push_back(f.base_T_hand.to_matrix());
    camera.push_back(f.camera_T_target->to_matrix());
  }
  const auto from_matrices = calibrate(hand, camera, Setup::eye_in_hand);
  std::vector<Observation> frames = s.frames;
  for (std::size_t i = 0; i < frames.size(); ++i) frames[i].index = static_cast<int>(i);
  const auto from_poses = calibrate(frames, Setup::eye_in_hand, {});
  CHECK(rotation_error_deg(from_matrices.X, from_poses.X) < 1e-9);
  CHECK(translation_error(from_matrices.X, from_poses.X) < 1e-9);
  CHECK(rotation_error_deg(from_matrices.X, s.X) < 0.1);

  auto refused = [&](std::vector<Eigen::Matrix4d> h, std::vector<Eigen::Matrix4d> c) -> std::string {
    try {
      calibrate(h, c, Setup::eye_in_hand);
    } catch (const CalibrationError& e) {
      CHECK(e.kind() == CalibrationError::Kind::invalid_input);
      return e.what();
    }
    return "";
  };
  CHECK(refused(hand, std::vector<Eigen::Matrix4d>(camera.begin(), camera.end() - 1)) ==
        "base_T_hand has 15 poses but camera_T_target 14");
  auto sheared = hand;
  sheared[4](0, 1) += 0.01;
  CHECK(refused(sheared, camera) ==
        "base_T_hand[4]: the upper-left 3x3 block is not a rotation (|R^T R - I| = 0.00927: a scale or a shear, more "
        "than "
        "rounding explains)");
  auto mirrored = camera;
  mirrored[6].col(0).head<3>() *= -1;
  CHECK(refused(hand, mirrored) ==
        "camera_T_target[6]: the upper-left 3x3 block is not a rotation (determinant -1: a reflection)");
  // Rounding (6 decimals, as exports print them) is not refused: the nearest rotations, with a note.
  auto rounded = hand;
  for (auto& m : rounded) m = (m.array() * 1e6).round() / 1e6;
  const CalibrationResult r_rounded = calibrate(rounded, camera, Setup::eye_in_hand);
  CHECK(std::any_of(r_rounded.quality.findings.begin(), r_rounded.quality.findings.end(),
                    [](const QualityFinding& f) { return f.code == "rotations_projected" && !f.alarming; }));
  auto projective = camera;
  projective[2](3, 0) = 0.5;
  CHECK(refused(hand, projective) == "camera_T_target[2]: the last row is not 0 0 0 1");
  auto nan = hand;
  nan[9](1, 3) = std::numeric_limits<double>::quiet_NaN();
  CHECK(refused(nan, camera) == "base_T_hand[9]: non-finite entries");
}
