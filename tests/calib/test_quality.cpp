// The verdict on a result (hec.quality) against simulated sessions whose weakness is known:
// parallel axes, spikes, few frames, the noise on one sensor, tight tolerances.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::mm_options;
using hec::testing::start_frames;

namespace {

bool has(const QualityReport& q, const std::string& code, bool alarming) {
  return std::any_of(q.findings.begin(), q.findings.end(),
                     [&](const QualityFinding& f) { return f.code == code && f.alarming == alarming; });
}
bool has_code(const QualityReport& q, const std::string& code) {
  return std::any_of(q.findings.begin(), q.findings.end(), [&](const QualityFinding& f) { return f.code == code; });
}

/// Angle between two directions taken as lines (sign-free), degrees.
double line_angle_deg(const Vector3<double>& a, const Vector3<double>& b) {
  return std::acos(std::clamp(std::abs(a.normalized().dot(b.normalized())), 0.0, 1.0)) / deg;
}
}  // namespace

TEST_CASE("parallel camera axes: weak with a reason that names them; a well-spread session: good") {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    CAPTURE(seed);
    const auto g = guidance_scenario(GuidanceScenarioKind::free_robot, seed, 8);
    const auto weak = calibrate(start_frames(g), g.setup, mm_options());
    CHECK(weak.quality.verdict == Verdict::weak);
    CHECK(has(weak.quality, "parallel_axes", true));
    CHECK(weak.quality.axis_spread_deg < 15);
    const auto reasons = weak.quality.reasons();
    CHECK(std::any_of(reasons.begin(), reasons.end(), [](const std::string& r) {
      return r.find("camera rotation axes span only") != std::string::npos;
    }));

    SimulationOptions so;
    so.frames = 60;
    so.seed = seed;
    const auto s = simulate(so);
    const auto good = calibrate(s.frames, s.setup, mm_options());
    CHECK(good.quality.verdict == Verdict::good);
    CHECK(good.quality.reasons().empty());
    CHECK(good.quality.axis_spread_deg > 30);
  }
  // The simulator's narrow cone too.
  SimulationOptions so;
  so.mode = SimulationMode::cone;
  so.cone_half_angle_deg = 2;
  so.frames = 30;
  const auto s = simulate(so);
  CHECK(has(calibrate(s.frames, s.setup, mm_options()).quality, "parallel_axes", true));
}

TEST_CASE("spread_of_axes: the principal axis, the left-out direction and the cone angle of known axes") {
  // Axes on the rim of a 10-degree cone around a known direction, half of them with the sign
  // flipped (axes are lines): the principal axis is that direction, 95 % lie within 10 degrees.
  const Vector3<double> centre = Vector3<double>(0.3, -0.5, 0.8).normalized();
  const Vector3<double> u = centre.unitOrthogonal(), v = centre.cross(u);
  std::vector<Vector3<double>> axes;
  for (int k = 0; k < 40; ++k) {
    const double phi = 2 * std::numbers::pi * k / 40, c = 10 * deg;
    const Vector3<double> a = centre * std::cos(c) + (u * std::cos(phi) + v * std::sin(phi)) * std::sin(c);
    axes.push_back(k % 2 ? Vector3<double>(-a) : a);
  }
  const AxesSpread s = spread_of_axes(axes);
  CHECK(line_angle_deg(s.principal, centre) < 1e-6);
  CHECK(s.spread_deg == doctest::Approx(10).epsilon(1e-9));
  CHECK(std::abs(s.least.dot(centre)) < 1e-6);
  // Squashed in the v direction: the left-out direction is v.
  for (auto& a : axes) a = (a - v * (0.5 * a.dot(v))).normalized();
  CHECK(line_angle_deg(spread_of_axes(axes).least, v) < 1e-6);
  // No axes: the defaults.
  CHECK(spread_of_axes({}).spread_deg == 0);
}

TEST_CASE("a high condition number is a note, not a reason; well-spread motions have none") {
  int noted = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    CAPTURE(seed);
    SimulationOptions so;
    so.mode = SimulationMode::cone;
    so.cone_half_angle_deg = 0.5;
    so.frames = 12;
    so.seed = seed;
    const auto narrow = simulate(so);
    const auto r = calibrate(narrow.frames, narrow.setup, mm_options());
    // Whatever the condition number, the finding follows it.
    CHECK(has_code(r.quality, "ill_conditioned") == (r.condition_number > high_condition_number));
    CHECK_FALSE(has(r.quality, "ill_conditioned", true));
    noted += has_code(r.quality, "ill_conditioned");

    SimulationOptions wide;
    wide.frames = 60;
    wide.seed = seed;
    const auto s = simulate(wide);
    const auto good = calibrate(s.frames, s.setup, mm_options());
    CHECK(good.condition_number < high_condition_number);
    CHECK_FALSE(has_code(good.quality, "ill_conditioned"));
  }
  // A 0.5-degree cone with 12 frames is ill-conditioned (condition numbers near 100).
  CHECK(noted >= 8);
}

TEST_CASE("the least-determined directions are the cone axis, and their sigma matches the error along it") {
  // Free-robot start sessions swing the camera about axes near the base's x axis, pivoting about
  // the board: in the hand frame the motion axis is R_hand0^T x. About it the rotation of X is
  // least determined. The errors of X along the reported least-determined directions, in units
  // of their reported sigma, must have an RMS near 1 over many seeds.
  double sum_sq = 0, sum_sq_t = 0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    CAPTURE(seed);
    const auto g = guidance_scenario(GuidanceScenarioKind::free_robot, seed, 10);
    const Vector3<double> axis_hand = g.start.front().q.conjugate().rotate(Vector3<double>::UnitX());
    const auto r = calibrate(start_frames(g), g.setup, mm_options());
    REQUIRE(r.quality.least_determined);
    const auto& ld = *r.quality.least_determined;
    CHECK(line_angle_deg(ld.rotation_axis, axis_hand) < 10);
    CHECK(line_angle_deg(r.quality.principal_camera_axis, r.X.q.conjugate().rotate(axis_hand)) < 10);
    // The error of X's rotation along that axis, in units of the reported sigma.
    const Vector3<double> err = (r.X.q * g.hand_T_camera.q.conjugate()).to_rotation_vector();
    sum_sq += std::pow(err.dot(ld.rotation_axis) / (ld.rotation_deg * deg), 2);
    sum_sq_t += std::pow((r.X.t - g.hand_T_camera.t).dot(ld.translation_direction) / ld.translation, 2);
    ++n;
  }
  const double rms = std::sqrt(sum_sq / n), rms_t = std::sqrt(sum_sq_t / n);
  MESSAGE("error along the least-determined directions / reported sigma, RMS over 40 seeds: rotation "
          << rms << ", translation " << rms_t);
  CHECK(rms > 0.5);
  CHECK(rms < 1.6);
  CHECK(rms_t > 0.5);
  CHECK(rms_t < 1.6);
}

TEST_CASE("pose spikes: a note when few, a reason when many") {
  SimulationOptions so;
  so.frames = 60;
  so.seed = 2;
  so.spike_fraction = 0.1;
  auto r = calibrate(simulate(so).frames, Setup::eye_in_hand, mm_options());
  REQUIRE_FALSE(r.frames_rejected.empty());
  CHECK(has(r.quality, "pose_spikes", false));
  so.spike_fraction = 0.3;
  r = calibrate(simulate(so).frames, Setup::eye_in_hand, mm_options());
  CHECK(double(r.frames_rejected.size()) > 0.2 * 60);
  CHECK(has(r.quality, "pose_spikes", true));
  CHECK(r.quality.verdict == Verdict::weak);
  const auto reasons = r.quality.reasons();
  CHECK(std::any_of(reasons.begin(), reasons.end(), [&](const std::string& t) {
    return t.find(std::to_string(r.frames_rejected.size()) + " of 60 frames were rejected") != std::string::npos;
  }));
}

TEST_CASE("too few frames, no refinement, tight tolerances") {
  SimulationOptions so;
  so.frames = 5;
  so.seed = 4;
  so.waypoints = 5;
  const auto s = simulate(so);
  const auto few = calibrate(s.frames, s.setup, mm_options());
  CHECK(has(few.quality, "too_few_frames", true));
  CHECK(few.quality.verdict == Verdict::weak);

  so.frames = 60;
  const auto s60 = simulate(so);
  CalibrationOptions o = mm_options();
  o.refine = false;
  const auto linear = calibrate(s60.frames, s60.setup, o);
  CHECK(has(linear.quality, "no_uncertainty", true));
  CHECK(linear.quality.verdict == Verdict::weak);

  o.refine = true;
  o.tolerance = {1e-4, 1e-3, "mm", {}};
  const auto tight = calibrate(s60.frames, s60.setup, o);
  CHECK(has(tight.quality, "rotation_uncertain", true));
  CHECK(has(tight.quality, "translation_uncertain", true));
  REQUIRE(tight.uncertainty);
  CHECK(*tight.quality.rotation_3sigma_deg == doctest::Approx(3 * tight.uncertainty->rotation_deg));
  CHECK(*tight.quality.translation_3sigma == doctest::Approx(3 * tight.uncertainty->translation));
  o.tolerance = {1.0, 10.0, "mm", {}};
  CHECK(calibrate(s60.frames, s60.setup, o).quality.verdict == Verdict::good);
  // A tolerance far below any uncertainty (found by fuzz_calibrate: the count of frames that
  // would do overflowed): weak, with the reasons, and no count.
  o.tolerance = {1e-300, 1e-300, "mm", {}};
  const auto absurd = calibrate(s60.frames, s60.setup, o);
  CHECK(absurd.quality.verdict == Verdict::weak);
  for (const auto& r : absurd.quality.reasons()) CHECK(r.find("like these in all would do") == std::string::npos);
}

TEST_CASE("the noise split points at the sensor that carries the noise") {
  for (bool camera : {true, false}) {
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      CAPTURE(camera);
      CAPTURE(seed);
      SimulationOptions so;
      so.frames = 60;
      so.seed = seed;
      if (camera) {
        so.robot_rotation_noise_deg = so.robot_translation_noise = 0;
      } else {
        so.camera_rotation_noise_deg = so.camera_translation_noise = 0;
      }
      const auto r = calibrate(simulate(so).frames, Setup::eye_in_hand, mm_options());
      REQUIRE(r.quality.noise);
      CHECK((camera ? r.quality.noise->camera_share : r.quality.noise->robot_share) >= 0.75);
      CHECK(has_code(r.quality, camera ? "camera_noise" : "robot_noise"));
    }
  }
}

TEST_CASE("the verdict does not depend on the length unit") {
  SimulationOptions so;
  so.frames = 40;
  so.seed = 6;
  so.spike_fraction = 0.1;
  const auto s = simulate(so);
  std::vector<Observation> metres = s.frames;
  for (auto& f : metres) {
    f.base_T_hand.t /= 1000;
    f.camera_T_target->t /= 1000;
  }
  for (const ResultTolerance& tol : {ResultTolerance{0.1, 1, "mm", {}}, ResultTolerance{0.01, 0.05, "mm", {}}}) {
    CalibrationOptions o_mm, o_m;
    o_mm.tolerance = tol;
    o_m.tolerance = {tol.rotation_deg, tol.translation / 1000, "m", {}};
    const auto a = calibrate(s.frames, s.setup, o_mm), b = calibrate(metres, s.setup, o_m);
    CHECK(a.quality.verdict == b.quality.verdict);
    REQUIRE(a.quality.findings.size() == b.quality.findings.size());
    for (std::size_t i = 0; i < a.quality.findings.size(); ++i)
      CHECK(a.quality.findings[i].code == b.quality.findings[i].code);
    CHECK(*a.quality.translation_3sigma == doctest::Approx(*b.quality.translation_3sigma * 1000).epsilon(1e-6));
  }
}
