// Tests of hec.simulate: the simulated sessions obey A X = X B exactly without noise, are
// deterministic, carry the requested noise and spikes, and have the axis structure the modes
// promise (near-parallel neighbouring axes for the endoscope, cones for the cone mode).

#include <doctest/doctest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numbers>
#include <vector>

import hec.check;
import hec.observation;
import hec.simulate;

using hec::deg;
using hec::Pose;
using hec::Setup;
using hec::SimulatedSession;
using hec::SimulationMode;
using hec::SimulationOptions;

namespace {

SimulationOptions noise_free(SimulationOptions o) {
  o.camera_rotation_noise_deg = o.camera_translation_noise = 0;
  o.robot_rotation_noise_deg = o.robot_translation_noise = 0;
  o.spike_fraction = 0;
  return o;
}

SimulationOptions cone_options(Setup setup, double half_angle_deg, int frames = 40) {
  SimulationOptions o;
  o.mode = SimulationMode::cone;
  o.setup = setup;
  o.cone_half_angle_deg = half_angle_deg;
  o.frames = frames;
  o.seed = 5;
  return o;
}

const Pose& camera_T_target(const SimulatedSession& s, std::size_t i) { return *s.frames[i].camera_T_target; }

/// Relative difference of two rigid transforms, from their 4x4 matrices: rotation block absolute
/// (it is O(1)), translation relative to the size of the translations involved.
double relative_difference(const Pose& a, const Pose& b, double scale) {
  const Eigen::Matrix4d d = a.to_matrix() - b.to_matrix();
  return std::max(d.topLeftCorner<3, 3>().cwiseAbs().maxCoeff(),
                  d.topRightCorner<3, 1>().norm() / std::max(1.0, scale));
}

/// Checks A X = X B for every pair i < k with the given motion builders; returns the worst error.
template <typename MakeA, typename MakeB>
double worst_axxb(const SimulatedSession& s, const Pose& X, MakeA make_a, MakeB make_b) {
  double worst = 0;
  const std::size_t n = s.frames.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = i + 1; k < n; ++k) {
      const Pose A = make_a(i, k), B = make_b(i, k);
      const double scale = A.t.norm() + B.t.norm() + X.t.norm();
      worst = std::max(worst, relative_difference(A * X, X * B, scale));
    }
  }
  return worst;
}

double median(std::vector<double> v) {
  REQUIRE(!v.empty());
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double axis_angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Direction change at frame i of a path: angle between the motions into and out of it, each as
/// the 6-vector (translation, 300 mm * rotation vector) in the base frame.
double direction_change(const std::vector<Pose>& path, std::size_t i) {
  auto motion = [&](std::size_t a, std::size_t b) {
    Eigen::Matrix<double, 6, 1> m;
    m.head<3>() = path[b].t - path[a].t;
    const Eigen::AngleAxisd aa((path[b].q * path[a].q.conjugate()).to_eigen());
    m.tail<3>() = aa.axis() * (aa.angle() * 300.0);
    return m;
  };
  const auto in = motion(i - 1, i), out = motion(i, i + 1);
  return std::acos(std::clamp(in.dot(out) / (in.norm() * out.norm()), -1.0, 1.0));
}

bool identical(const Pose& a, const Pose& b) { return a.q == b.q && a.t == b.t; }

}  // namespace

TEST_CASE("noise-free eye-in-hand sessions satisfy A X = X B for every pair") {
  SimulationOptions endoscope;
  endoscope.frames = 40;
  endoscope.seed = 3;
  for (const SimulationOptions& o : {noise_free(endoscope), noise_free(cone_options(Setup::eye_in_hand, 25))}) {
    CAPTURE(static_cast<int>(o.mode));
    const SimulatedSession s = simulate(o);
    REQUIRE(s.frames.size() == 40);
    REQUIRE(s.setup == Setup::eye_in_hand);
    const Pose& X = s.truth_X();
    // A = inverse(base_T_hand_i) * base_T_hand_k, B = camera_T_target_i * inverse(camera_T_target_k).
    const double worst = worst_axxb(
        s, X, [&](std::size_t i, std::size_t k) { return s.frames[i].base_T_hand.inverse() * s.frames[k].base_T_hand; },
        [&](std::size_t i, std::size_t k) { return camera_T_target(s, i) * camera_T_target(s, k).inverse(); });
    CHECK(worst < 1e-9);
    // Closing the chain through the truth: base_T_hand * hand_T_camera * camera_T_target = base_T_target.
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      const Pose Y = s.frames[i].base_T_hand * X * camera_T_target(s, i);
      CHECK(relative_difference(Y, s.truth_Y(), s.truth_Y().t.norm()) < 1e-12);
      CHECK(relative_difference(s.frames[i].base_T_hand, s.true_base_T_hand[i], 1000) < 1e-14);
    }
  }
}

TEST_CASE("noise-free eye-to-hand cone session satisfies A X = X B with X = base_T_camera") {
  const SimulatedSession s = simulate(noise_free(cone_options(Setup::eye_to_hand, 25)));
  REQUIRE(s.setup == Setup::eye_to_hand);
  // camera_T_target_i = inverse(X) * base_T_hand_i * Y, X = base_T_camera, Y = hand_T_target, so
  // camera_T_target_i * inverse(camera_T_target_k) = inverse(X) * base_T_hand_i * inverse(base_T_hand_k) * X:
  // A = base_T_hand_i * inverse(base_T_hand_k), B = camera_T_target_i * inverse(camera_T_target_k).
  const double worst_x = worst_axxb(
      s, s.truth_X(),
      [&](std::size_t i, std::size_t k) { return s.frames[i].base_T_hand * s.frames[k].base_T_hand.inverse(); },
      [&](std::size_t i, std::size_t k) { return camera_T_target(s, i) * camera_T_target(s, k).inverse(); });
  CHECK(worst_x < 1e-9);
  // And the by-product Y = hand_T_target with A = inverse(base_T_hand_i) * base_T_hand_k,
  // B = inverse(camera_T_target_i) * camera_T_target_k.
  const double worst_y = worst_axxb(
      s, s.truth_Y(),
      [&](std::size_t i, std::size_t k) { return s.frames[i].base_T_hand.inverse() * s.frames[k].base_T_hand; },
      [&](std::size_t i, std::size_t k) { return camera_T_target(s, i).inverse() * camera_T_target(s, k); });
  CHECK(worst_y < 1e-9);
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    const Pose base_T_camera = s.frames[i].base_T_hand * s.truth_Y() * camera_T_target(s, i).inverse();
    CHECK(relative_difference(base_T_camera, s.truth_X(), s.truth_X().t.norm()) < 1e-12);
    CHECK(camera_T_target(s, i).t.z() > 300);  // the target on the hand stays in front of the fixed camera
  }
}

TEST_CASE("a seed determines the session") {
  SimulationOptions o = hec::alf_like_options(55, 42);
  const SimulatedSession a = simulate(o), b = simulate(o);
  o.seed = 43;
  const SimulatedSession c = simulate(o);
  REQUIRE(a.frames.size() == 55);
  bool all_same = true, any_differs = false;
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    all_same = all_same && identical(a.frames[i].base_T_hand, b.frames[i].base_T_hand) &&
               identical(camera_T_target(a, i), camera_T_target(b, i)) &&
               identical(a.true_base_T_hand[i], b.true_base_T_hand[i]);
    any_differs = any_differs || !identical(a.frames[i].base_T_hand, c.frames[i].base_T_hand);
  }
  CHECK(all_same);
  CHECK(a.spike_frames == b.spike_frames);
  CHECK(identical(a.truth_X(), b.truth_X()));
  CHECK(identical(a.truth_Y(), b.truth_Y()));
  CHECK(any_differs);

  SimulationOptions cone = cone_options(Setup::eye_to_hand, 10);
  const SimulatedSession d = simulate(cone), e = simulate(cone);
  cone.seed += 1;
  const SimulatedSession f = simulate(cone);
  CHECK(identical(d.frames.back().base_T_hand, e.frames.back().base_T_hand));
  CHECK(!identical(d.frames.back().base_T_hand, f.frames.back().base_T_hand));
}

TEST_CASE("session layout: indices, times, default truth of a 30-degree endoscope") {
  const SimulatedSession s = simulate(hec::alf_like_options(100, 7));
  REQUIRE(s.frames.size() == 100);
  REQUIRE(s.times.size() == 100);
  REQUIRE(s.true_base_T_hand.size() == 100);
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    CHECK(s.frames[i].index == static_cast<int>(i));
    CHECK(s.frames[i].camera_T_target.has_value());
    CHECK(s.times[i] == doctest::Approx(0.2 * static_cast<double>(i)));
  }
  CHECK(s.spike_frames.size() == 10);  // 10 % of 100
  CHECK(s.cone_axis.norm() == 0.0);
  // The camera sits at the tip, ~300 mm along the shaft from the plug; its viewing direction is
  // tilted 30 degrees from the shaft. The shaft direction in the hand frame is the direction to
  // the tip (the lateral offset of a few mm changes it by < 1 degree).
  const Pose& X = s.truth_X();
  CHECK(X.t.norm() == doctest::Approx(300).epsilon(0.02));
  const Eigen::Vector3d view = X.q.rotate(Eigen::Vector3d::UnitZ());
  CHECK(axis_angle_between(view, X.t) / deg == doctest::Approx(30).epsilon(0.04));
  // Generic, not axis-aligned: no tiny translation component, rotation not about a coordinate axis.
  CHECK(X.t.cwiseAbs().minCoeff() > 5);
  const Eigen::Vector3d axis = X.q.to_axis_angle().axis;
  CHECK(axis.cwiseAbs().minCoeff() > 0.05);
}

TEST_CASE("noise statistics match the requested standard deviations") {
  SimulationOptions o;
  o.frames = 4000;
  o.seed = 11;
  o.robot_rotation_noise_deg = 0.5;
  o.robot_translation_noise = 1.5;
  o.camera_rotation_noise_deg = 0.2;
  o.camera_translation_noise = 0.7;
  const SimulatedSession s = simulate(o);
  REQUIRE(s.spike_frames.empty());
  auto check_noise = [](const std::vector<Pose>& errors, double rotation_sigma_deg, double translation_sigma) {
    double angle2 = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero(), t2 = Eigen::Vector3d::Zero();
    Eigen::Vector3d axis_mean = Eigen::Vector3d::Zero();
    for (const Pose& e : errors) {
      const double angle = e.q.angle();
      angle2 += angle * angle;
      mean += e.t;
      t2 += e.t.cwiseProduct(e.t);
      axis_mean += e.q.to_axis_angle().axis;
    }
    const double n = static_cast<double>(errors.size());
    // Rotation: the angle about a random axis has standard deviation sigma (RMS of |angle|).
    CHECK(std::sqrt(angle2 / n) / deg == doctest::Approx(rotation_sigma_deg).epsilon(0.05));
    CHECK((axis_mean / n).norm() < 0.1);  // axes spread over the sphere
    // Translation: each axis N(0, sigma).
    for (int a = 0; a < 3; ++a) {
      CHECK(std::abs(mean[a] / n) < 0.1 * translation_sigma);
      CHECK(std::sqrt(t2[a] / n) == doctest::Approx(translation_sigma).epsilon(0.05));
    }
  };
  std::vector<Pose> robot_errors, camera_errors;
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    const Pose& true_base_T_hand = s.true_base_T_hand[i];
    const Pose true_camera_T_target = s.truth_X().inverse() * true_base_T_hand.inverse() * s.truth_Y();
    robot_errors.push_back(true_base_T_hand.inverse() * s.frames[i].base_T_hand);
    camera_errors.push_back(true_camera_T_target.inverse() * camera_T_target(s, i));
  }
  SUBCASE("robot") { check_noise(robot_errors, 0.5, 1.5); }
  SUBCASE("camera") { check_noise(camera_errors, 0.2, 0.7); }
}

TEST_CASE("spikes: exact magnitudes, robot poses only, where the motion direction changes") {
  SimulationOptions o = noise_free(SimulationOptions{});
  o.frames = 100;
  o.seed = 9;
  o.spike_fraction = 0.08;
  o.spike_rotation_deg = 3.0;
  o.spike_translation = 7.0;
  const SimulatedSession s = simulate(o);
  REQUIRE(s.spike_frames.size() == 8);
  CHECK(std::is_sorted(s.spike_frames.begin(), s.spike_frames.end()));
  CHECK(std::adjacent_find(s.spike_frames.begin(), s.spike_frames.end()) == s.spike_frames.end());

  std::vector<bool> is_spike(s.frames.size(), false);
  for (int i : s.spike_frames) is_spike[static_cast<std::size_t>(i)] = true;
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    CAPTURE(i);
    const Pose error = s.true_base_T_hand[i].inverse() * s.frames[i].base_T_hand;
    const Pose true_camera_T_target = s.truth_X().inverse() * s.true_base_T_hand[i].inverse() * s.truth_Y();
    CHECK(relative_difference(camera_T_target(s, i), true_camera_T_target, 100) < 1e-12);  // camera is fine
    if (is_spike[i]) {
      CHECK(error.q.angle() / deg == doctest::Approx(3.0).epsilon(1e-9));
      CHECK(error.t.norm() == doctest::Approx(7.0).epsilon(1e-9));
    } else {
      CHECK(error.q.angle() < 1e-12);
      CHECK(error.t.norm() < 1e-9);
    }
  }

  // Spikes sit at the sharpest turns of the path: every spike frame turns more than every other
  // frame, and clearly more than the typical frame does.
  std::vector<double> turn_spike, turn_other;
  for (std::size_t i = 1; i + 1 < s.frames.size(); ++i)
    (is_spike[i] ? turn_spike : turn_other).push_back(direction_change(s.true_base_T_hand, i));
  REQUIRE(turn_spike.size() == 8);  // never an end frame while interior frames are left
  const double weakest_spike = *std::min_element(turn_spike.begin(), turn_spike.end());
  CHECK(weakest_spike >= *std::max_element(turn_other.begin(), turn_other.end()));
  CHECK(weakest_spike > 2 * median(turn_other));

  // Spikes change nothing else: same seed without spikes, with noise, gives the same camera poses
  // and the same robot poses away from the spike frames.
  SimulationOptions noisy = hec::alf_like_options(60, 4);
  const SimulatedSession with = simulate(noisy);
  noisy.spike_fraction = 0;
  const SimulatedSession without = simulate(noisy);
  REQUIRE(with.spike_frames.size() == 6);
  for (std::size_t i = 0; i < with.frames.size(); ++i) {
    const bool spiked =
        std::find(with.spike_frames.begin(), with.spike_frames.end(), static_cast<int>(i)) != with.spike_frames.end();
    CHECK(identical(camera_T_target(with, i), camera_T_target(without, i)));
    CHECK(identical(with.frames[i].base_T_hand, without.frames[i].base_T_hand) == !spiked);
  }

  // All frames when the fraction is 1.
  o.spike_fraction = 1;
  CHECK(simulate(o).spike_frames.size() == 100);
}

TEST_CASE("endoscope: neighbouring motions have near-parallel rotation axes") {
  SimulationOptions o = noise_free(SimulationOptions{});
  o.frames = 100;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    o.seed = seed;
    const SimulatedSession s = simulate(o);
    std::vector<Eigen::Vector3d> axes;
    for (std::size_t i = 0; i + 1 < s.frames.size(); ++i) {
      const Pose A = s.frames[i].base_T_hand.inverse() * s.frames[i + 1].base_T_hand;
      axes.push_back(A.q.to_axis_angle().axis);
    }
    std::vector<double> neighbours, far_apart;
    for (std::size_t i = 0; i + 1 < axes.size(); ++i) neighbours.push_back(axis_angle_between(axes[i], axes[i + 1]));
    for (std::size_t i = 0; i + 25 < axes.size(); ++i) far_apart.push_back(axis_angle_between(axes[i], axes[i + 25]));
    CAPTURE(seed);
    CHECK(median(neighbours) < 6 * deg);
    CHECK(median(far_apart) > 20 * deg);  // yet the whole path does span different axes
  }
}

TEST_CASE("cone mode: consecutive motion axes within the half-angle, parallel for 0") {
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    CAPTURE(hec::to_string(setup));
    for (double h : {0.0, 5.0, 30.0}) {
      CAPTURE(h);
      const SimulatedSession s = simulate(noise_free(cone_options(setup, h, 60)));
      REQUIRE(s.cone_axis.norm() == doctest::Approx(1.0));
      double widest = 0;
      for (std::size_t k = 0; k + 1 < s.frames.size(); ++k) {
        const Pose& h0 = s.frames[k].base_T_hand;
        const Pose& h1 = s.frames[k + 1].base_T_hand;
        // Eye-in-hand: motion in the hand frame; eye-to-hand: in the base frame.
        const Pose M = setup == Setup::eye_in_hand ? h0.inverse() * h1 : h1 * h0.inverse();
        const auto aa = M.q.to_axis_angle();
        CHECK(aa.angle / deg >= 20 - 1e-9);
        CHECK(aa.angle / deg <= 90 + 1e-9);
        widest = std::max(widest, axis_angle_between(aa.axis, s.cone_axis));
      }
      CHECK(widest <= h * deg + 1e-9);
      if (h > 0) CHECK(widest > 0.7 * h * deg);  // the cone is actually used
    }
    // Half-angle 0: every pair of frames, robot and camera alike, rotates about parallel axes.
    const SimulatedSession s = simulate(noise_free(cone_options(setup, 0, 30)));
    Eigen::Vector3d first_a = Eigen::Vector3d::Zero(), first_b = Eigen::Vector3d::Zero();
    double worst = 0;
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      for (std::size_t k = i + 1; k < s.frames.size(); ++k) {
        const Pose& hi = s.frames[i].base_T_hand;
        const Pose& hk = s.frames[k].base_T_hand;
        const Pose A = setup == Setup::eye_in_hand ? hi.inverse() * hk : hi * hk.inverse();
        const Pose B = camera_T_target(s, i) * camera_T_target(s, k).inverse();
        if (A.q.angle() < 1e-3) continue;  // axis of a (numerically) zero rotation is undefined
        const Eigen::Vector3d a = A.q.to_axis_angle().axis, b = B.q.to_axis_angle().axis;
        if (first_a.norm() == 0) {
          first_a = a;
          first_b = b;
        }
        worst = std::max({worst, a.cross(first_a).norm(), b.cross(first_b).norm()});
      }
    }
    CHECK(worst < 1e-9);
  }
}

TEST_CASE("endoscope: the target is in front of the camera, 40-200 mm away, in every frame") {
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const SimulatedSession s = simulate(noise_free(hec::alf_like_options(100, seed)));
    double nearest = std::numeric_limits<double>::infinity(), farthest = 0, min_z = nearest;
    std::vector<double> off_axis;
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      const Eigen::Vector3d& t = camera_T_target(s, i).t;
      min_z = std::min(min_z, t.z());
      nearest = std::min(nearest, t.norm());
      farthest = std::max(farthest, t.norm());
      off_axis.push_back(std::acos(t.z() / t.norm()));
    }
    CAPTURE(seed);
    CHECK(min_z > 20);
    CHECK(median(off_axis) < 45 * deg);  // mostly near the viewing direction
    CHECK(nearest > 40);
    CHECK(farthest < 200);
  }
}

TEST_CASE("broken preconditions are reported") {
  auto fails = [](auto change) {
    SimulationOptions o;
    change(o);
    CHECK_THROWS_AS(simulate(o), hec::PreconditionError);
  };
  fails([](SimulationOptions& o) { o.frames = 1; });
  fails([](SimulationOptions& o) { o.camera_rotation_noise_deg = -0.1; });
  fails([](SimulationOptions& o) { o.robot_translation_noise = std::numeric_limits<double>::quiet_NaN(); });
  fails([](SimulationOptions& o) { o.spike_fraction = 1.5; });
  fails([](SimulationOptions& o) { o.spike_fraction = -0.01; });
  fails([](SimulationOptions& o) { o.spike_translation = -1; });
  fails([](SimulationOptions& o) { o.waypoints = 1; });
  fails([](SimulationOptions& o) { o.waypoints = o.frames + 1; });
  fails([](SimulationOptions& o) { o.setup = Setup::eye_to_hand; });  // endoscope is eye-in-hand
  fails([](SimulationOptions& o) {
    o.mode = SimulationMode::cone;
    o.cone_half_angle_deg = 91;
  });
  fails([](SimulationOptions& o) { o.hand_T_camera = Pose{{2, 0, 0, 0}, Eigen::Vector3d::Zero()}; });
  SimulationOptions ok;
  ok.frames = 2;
  ok.waypoints = 2;
  CHECK(simulate(ok).frames.size() == 2);
}
