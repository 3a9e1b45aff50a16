// Daniilidis' linear solver and the relative motions: exact recovery, unit invariance,
// degenerate data.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::make_synthetic;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

TEST_CASE("relative motions satisfy A X = X B on exact data (both setups)") {
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    const auto s = make_synthetic(12, 5, setup);
    const auto motions = build_motions(s.frames, setup, MotionGraph::all_pairs, 0, 3.2);
    CHECK(motions.size() == 66);
    for (const auto& m : motions) {
      const Pose ax = m.A * s.X, xb = s.X * m.B;
      CHECK(angle_between(ax.q, xb.q) < 1e-9);
      CHECK((ax.t - xb.t).norm() < 1e-9);
      CHECK(m.A.q.w >= 0);
      CHECK(m.B.q.w >= 0);
      const auto r = motion_residual(s.X, m);
      CHECK(r.rotation < 1e-9);
      CHECK(r.translation < 1e-9);
    }
    const auto consecutive = build_motions(s.frames, setup, MotionGraph::consecutive, 0, 3.2);
    CHECK(consecutive.size() == 11);
  }
}

TEST_CASE("the residual stand-ins map back to the motion residuals, at tiny and large errors") {
  // MotionResidualSquaresOf against motion_residual (angle of conj(A X) (X B), translation
  // length): an X off the truth by 1e-10 to 1 rad and 1e-9 to 100 length units, both setups.
  // Exact data, so that the smallest offsets give residuals of that size: both computations
  // then agree to rounding of the unit-sized products, about 1e-15 absolute.
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    const auto s = make_synthetic(10, 3, setup);
    const auto motions = build_motions(s.frames, setup, MotionGraph::all_pairs, 0, 3.2);
    std::mt19937 rng(7);
    std::size_t compared = 0;
    for (const double off : {1e-10, 1e-6, 1e-3, 0.3, 1.0}) {
      const Pose X = s.X * hec::testing::random_pose(rng, off, off * 100);
      const MotionResidualSquaresOf residual_of(X);
      for (const auto& m : motions) {
        const auto e = residual_of(m);
        const auto r = motion_residual(X, m);
        CHECK(std::abs(MotionResidualSquares::angle_of(e.rotation_half_sin2) - r.rotation) <=
              1e-9 * r.rotation + 1e-14);
        CHECK(std::abs(std::sqrt(e.translation2) - r.translation) <= 1e-9 * r.translation + 1e-13);
        compared += r.rotation > 0.1 * off;  // the offset shows in the residual
      }
    }
    CHECK(compared > 100);
  }
}

TEST_CASE("the residual table gives the residual stand-ins of each listed motion") {
  // MotionResidualTable (RANSAC's scoring over a fixed motion list) against
  // MotionResidualSquaresOf motion by motion, for a scrambled subset with a repeat, both setups.
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    const auto s = make_synthetic(10, 4, setup, 1e-3, 1e-3);
    const auto motions = build_motions(s.frames, setup, MotionGraph::all_pairs, 0, 3.2);
    std::vector<std::uint32_t> use;
    for (std::uint32_t j = 0; j < motions.size(); j += 3) use.push_back(std::uint32_t(motions.size()) - 1 - j);
    use.push_back(use.front());
    const MotionResidualTable table(motions, use);
    CHECK(table.size() == use.size());
    std::mt19937 rng(3);
    std::vector<double> r, t;
    for (const double off : {0.0, 1e-6, 0.3, 2.0}) {
      const Pose X = s.X * hec::testing::random_pose(rng, off, off * 100);
      table.evaluate(X, r, t);
      REQUIRE(r.size() == use.size());
      REQUIRE(t.size() == use.size());
      const MotionResidualSquaresOf residual_of(X);
      for (std::size_t j = 0; j < use.size(); ++j) {
        const auto e = residual_of(motions[use[j]]);
        CHECK(r[j] == doctest::Approx(e.rotation_half_sin2).epsilon(1e-12).scale(1e-15));
        CHECK(t[j] == doctest::Approx(e.translation2).epsilon(1e-12).scale(1e-15));
      }
    }
  }
  const MotionResidualTable empty({}, {});
  std::vector<double> r{1.0}, t{1.0};
  empty.evaluate(Pose{}, r, t);
  CHECK(r.empty());
  CHECK(t.empty());
}

TEST_CASE("pre-selection keeps the camera rotation angle range") {
  const auto s = make_synthetic(20, 9);
  const double lo = 30 * 3.141592653589793 / 180, hi = 120 * 3.141592653589793 / 180;
  const auto motions = build_motions(s.frames, Setup::eye_in_hand, MotionGraph::all_pairs, lo, hi);
  CHECK(motions.size() > 10);
  CHECK(motions.size() < 190);
  for (const auto& m : motions) {
    CHECK(m.camera_angle >= lo);
    CHECK(m.camera_angle <= hi);
  }
}

TEST_CASE("linear solve recovers X exactly from noise-free motions") {
  for (unsigned seed = 1; seed <= 20; ++seed) {
    for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
      CAPTURE(seed);
      const auto s = make_synthetic(6, seed, setup);
      const auto motions = build_motions(s.frames, setup, MotionGraph::all_pairs, 0.05, 3.1);
      const auto sol = solve_daniilidis(motions);
      REQUIRE(sol.has_value());
      CHECK(rotation_error_deg(sol->X, s.X) < 1e-7);
      CHECK(translation_error(sol->X, s.X) < 1e-8);
      // Singular values come from the normal matrix: zero ones resolve to sqrt(eps) ~ 1e-8.
      CHECK(sol->singular_values[7] < 3e-7 * sol->singular_values[0]);
      CHECK(sol->singular_values[6] < 3e-7 * sol->singular_values[0]);
      CHECK(sol->singular_values[5] > 1e-4 * sol->singular_values[0]);
      CHECK(sol->condition_number < 1e4);
      // The minimal case: the two motions with the most nearly orthogonal axes.
      std::vector<Eigen::Vector3d> axes;
      for (const auto& m : motions) axes.push_back(m.camera_axis);
      const auto best = select_pairs_brute_force(axes, 1);
      const std::uint32_t two[2] = {best[0].first, best[0].second};
      const auto sol2 = solve_daniilidis(motions, two);
      REQUIRE(sol2.has_value());
      CHECK(rotation_error_deg(sol2->X, s.X) < 1e-6);
      CHECK(translation_error(sol2->X, s.X) < 1e-7);
    }
  }
}

TEST_CASE("parallel rotation axes leave the system singular") {
  // Rotations about one axis only: sigma_6 collapses.
  std::vector<Observation> frames;
  const Pose X{Quat::from_axis_angle({1, 2, 3}, 0.4), {0.1, 0.2, 0.3}};
  const Pose Y{Quat::from_axis_angle({0, 1, 0}, 0.3), {1, 0, 2}};
  for (int i = 0; i < 8; ++i) {
    const Pose H{Quat::from_axis_angle({0, 0, 1}, 0.5 * i), {0.1 * i, 0.2, -0.05 * i * i}};
    frames.push_back({i, H, (H * X).inverse() * Y});
  }
  const auto motions = build_motions(frames, Setup::eye_in_hand, MotionGraph::all_pairs, 0.1, 3.1);
  CHECK(axis_spread(motions) < 1e-7);  // sqrt of an eigenvalue that is zero up to rounding
  // The solve may still return a combination, but its system must show the degeneracy.
  const auto sol = solve_daniilidis(motions);
  REQUIRE(sol);
  CHECK(sol->singular_values[5] < 3e-7 * sol->singular_values[0]);
  CHECK(sol->condition_number > degenerate_condition_number);
}

// The two roots of the unit constraints give one solution and one spurious combination whose
// rotation part vanishes without noise. Which of v7, v8 carries the rotation depends on the
// noise and on the length unit, so the choice is checked over many noisy data sets and units:
// every solve must land near the truth, never on the spurious root (up to 180 degrees off).
TEST_CASE("linear solve picks the right root in every length unit (noisy 8-frame sets)") {
  int solved = 0, wrong = 0;
  double worst = 0;
  for (unsigned seed = 0; seed < 300; ++seed) {
    for (double unit : {0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0}) {
      auto s = make_synthetic(8, seed, Setup::eye_in_hand, 2e-3, 1e-5, 0, 0, 2.5);
      for (auto& f : s.frames) {
        f.base_T_hand.t /= unit;
        f.camera_T_target->t /= unit;
      }
      const auto motions = build_motions(s.frames, Setup::eye_in_hand, MotionGraph::all_pairs, 0.2, 2.9);
      if (motions.size() < 10) continue;
      const auto sol = solve_daniilidis(motions);
      if (!sol) continue;
      ++solved;
      const double e = rotation_error_deg(sol->X, s.X);
      worst = std::max(worst, e);
      if (e > 2) ++wrong;
    }
  }
  MESSAGE("solved " << solved << ", " << wrong << " on the wrong root, worst rotation error " << worst << " deg");
  CHECK(solved > 1500);
  CHECK(wrong == 0);
}

// The null space comes from an SVD of the stacked system's triangular factor, not from the
// eigenvalues of T^T T, so a small sigma_6 is resolved down to rounding of T: the condition
// number keeps growing as the axes close in (it levelled off near 1e8 with the normal matrix),
// and exactly parallel axes give one beyond the degeneracy threshold.
TEST_CASE("condition number of nearly parallel axes is resolved to rounding") {
  const Pose X{Quat::from_axis_angle({1, 2, 3}, 0.4), {0.1, 0.2, 0.3}};
  const Pose Y{Quat::from_axis_angle({0, 1, 0}, 0.3), {1, 0, 2}};
  auto condition = [&](double spread) {
    std::vector<Observation> frames;
    for (int i = 0; i < 10; ++i) {
      const double phi = 2.1 * i;  // axes on a cone of half-angle `spread` about z
      const Vector3<double> axis(std::sin(spread) * std::cos(phi), std::sin(spread) * std::sin(phi), std::cos(spread));
      const Pose H = Pose{Quat::from_axis_angle(axis, 0.3 + 0.25 * i), {0.1 * i, 0.2, -0.05 * i * i}};
      frames.push_back({i, H, (H * X).inverse() * Y});
    }
    const auto motions = build_motions(frames, Setup::eye_in_hand, MotionGraph::all_pairs, 0.1, 3.1);
    const auto sol = solve_daniilidis(motions);
    return sol ? sol->condition_number : std::numeric_limits<double>::infinity();
  };
  // Without noise sigma_6 is proportional to the spread: condition * spread stays put over ten
  // decades (the normal matrix lost it below a spread of about 1e-8).
  const double reference = condition(1e-2) * 1e-2;
  for (double spread = 1e-3; spread > 1e-13; spread /= 10) {
    CAPTURE(spread);
    CHECK(condition(spread) * spread == doctest::Approx(reference).epsilon(0.05));
  }
  // Exactly parallel: sigma_6 is rounding, far beyond the threshold at which solves are refused.
  CHECK(condition(0) > 100 * degenerate_condition_number);
  CHECK(condition(1e-10) < degenerate_condition_number);
}

// RANSAC's samples are solved from the normal matrix of their 12 x 8 system: the same X as the
// SVD-based solve of those two motions (to far below the noise), on noisy and on exact pairs.
TEST_CASE("the movement-pair solve agrees with the general solve on the same two motions") {
  int compared = 0;
  double worst_rot = 0, worst_trans = 0;
  for (unsigned seed = 0; seed < 40; ++seed) {
    for (double noise : {0.0, 1e-3}) {
      const auto s = make_synthetic(6, seed, Setup::eye_in_hand, noise, noise, 0, 0, 2.5);
      const auto motions = build_motions(s.frames, Setup::eye_in_hand, MotionGraph::all_pairs, 0.2, 2.9);
      for (std::uint32_t a = 0; a + 1 < motions.size(); ++a) {
        const std::uint32_t b = a + 1, use[2] = {a, b};
        const auto general = solve_daniilidis(motions, use);
        const auto pair = solve_daniilidis_pair(motions[a], motions[b]);
        // Well-conditioned pairs only: there both must solve, and alike.
        if (!general || general->condition_number > 1e4) continue;
        REQUIRE(pair);
        ++compared;
        worst_rot = std::max(worst_rot, rotation_error_deg(*pair, general->X));
        worst_trans = std::max(worst_trans, translation_error(*pair, general->X));
      }
    }
  }
  MESSAGE(compared << " pairs compared, worst difference " << worst_rot << " deg, " << worst_trans);
  CHECK(compared > 300);
  CHECK(worst_rot < 1e-6);
  CHECK(worst_trans < 1e-6);
}
