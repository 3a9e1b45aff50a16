// The re-mount scenario of tests/calib/test_remount.cpp and hec_bench's check study: a stored
// calibration from hec's calibrate on a simulated free-robot session (cone mode), and new frames
// of the same camera or of a re-mounted one at a target placed anew.
#pragma once
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <vector>
#include <algorithm>

#include "support/synthetic.hpp"

namespace hec::testing::remount {

struct Stored {
  StoredCalibration calibration;
  SimulatedSession truth;
};

/// A stored calibration: hec calibrate on a simulated session of a free robot (cone mode).
inline Stored stored_calibration(int frames, unsigned seed, Setup setup) {
  SimulationOptions o;
  o.mode = SimulationMode::cone;
  o.setup = setup;
  o.frames = frames;
  o.seed = seed;
  Stored s{{}, simulate(o)};
  const CalibrationResult r = calibrate(s.truth.frames, setup, mm_options());
  if (!r.X_covariance || !r.frame_noise) throw std::runtime_error("no covariance: the refinement did not run");
  s.calibration = {setup, r.X, *r.X_covariance, *r.frame_noise, "mm", ""};
  return s;
}

/// New frames of a free robot at the camera X_now, the target placed anew (moved by up to 100 mm
/// and 10 degrees; on the hand for eye-to-hand by up to 20 mm), the simulator's noise; with
/// `spikes`, that many frames get a robot pose spike (2 degrees, 5 mm; SimulatedSession's
/// spike_frames).
inline SimulatedSession new_frames(const Stored& old, const Pose& X_now, int n, unsigned seed, int spikes = 0) {
  std::mt19937 rng(seed);
  SimulationOptions o;
  o.mode = SimulationMode::cone;
  o.setup = old.truth.setup;
  o.frames = n;
  o.seed = seed;
  o.hand_T_camera = X_now;
  o.target_moved =
      hec::testing::random_pose(rng, 10 * std::numbers::pi / 180, o.setup == Setup::eye_in_hand ? 100 : 20);
  o.spike_fraction = double(spikes) / n;
  return simulate(o);
}

struct Rates {
  double false_alarms = 0, detected = 0;
  std::vector<double> p_same, p_moved;  ///< the checks' p-values, same camera and re-mounted
};

/// Over `trials` stored calibrations (seeds from first_seed): the share of checks against new
/// frames of the same camera that are not consistent (false alarms), and of checks against a
/// camera re-mounted by (rotation_deg, translation) that are not (detections).
inline Rates check_rates(Setup setup, int stored_frames, int new_frame_count, int trials, unsigned first_seed,
                         double rotation_deg = 0.15, double translation = 0.75, const CheckOptions& options = {}) {
  Rates r;
  int alarms = 0, detections = 0;
  for (int k = 0; k < trials; ++k) {
    const unsigned seed = first_seed + unsigned(k);
    const Stored s = stored_calibration(stored_frames, seed, setup);
    const CheckResult same = check_calibration(
        s.calibration, new_frames(s, s.truth.truth_X(), new_frame_count, seed + 50000).frames, options);
    const Pose X_moved = remounted(s.truth.truth_X(), rotation_deg, translation, seed + 70000);
    const CheckResult moved =
        check_calibration(s.calibration, new_frames(s, X_moved, new_frame_count, seed + 90000).frames, options);
    alarms += !same.consistent;
    detections += !moved.consistent;
    r.p_same.push_back(same.p_value);
    r.p_moved.push_back(moved.p_value);
  }
  r.false_alarms = double(alarms) / trials;
  r.detected = double(detections) / trials;
  return r;
}

/// The share of re-mounts found at the threshold that gives the same cameras a false-alarm rate
/// of `alpha` (the alpha-quantile of their p-values): the power of tests compared at equal size.
inline double power_at_size(const Rates& r, double alpha) {
  std::vector<double> p = r.p_same;
  std::sort(p.begin(), p.end());
  const double threshold = p[std::min(p.size() - 1, std::size_t(alpha * double(p.size())))];
  return double(std::count_if(r.p_moved.begin(), r.p_moved.end(), [&](double v) { return v < threshold; })) /
         double(r.p_moved.size());
}

/// X moved by a re-mount drawn from the spread: per axis N(0, rotation_sigma_deg) of the rotation
/// vector and N(0, translation_sigma) of the translation, in X's parent frame.
inline Pose remount_drawn(const Pose& X, double rotation_sigma_deg, double translation_sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n;
  const Vector3<double> r(n(rng), n(rng), n(rng)), t(n(rng), n(rng), n(rng));
  return {(Quat::from_rotation_vector(r * rotation_sigma_deg * (std::numbers::pi / 180)) * X.q).normalized(),
          X.t + t * translation_sigma};
}

/// A short, poorly spread session after the re-mount: 6 frames, rotation axes in a 5-degree cone.
inline SimulatedSession short_session(const Pose& X_now, unsigned seed) {
  SimulationOptions o;
  o.mode = SimulationMode::cone;
  o.frames = 6;
  o.seed = seed;
  o.cone_half_angle_deg = 5;
  o.hand_T_camera = X_now;
  return simulate(o);
}

inline CalibrationOptions with_prior(const StoredCalibration& stored, double spread_deg, double spread_mm) {
  CalibrationOptions o = mm_options();
  Eigen::Matrix<double, 6, 6> C = stored.X_covariance;
  for (int k = 0; k < 3; ++k) {
    C(k, k) += (spread_deg * (std::numbers::pi / 180)) * (spread_deg * (std::numbers::pi / 180));
    C(3 + k, 3 + k) += spread_mm * spread_mm;
  }
  o.prior = CalibrationOptions::Prior{XPrior{stored.X, C}, stored.noise, 0.01};
  return o;
}

/// The stored calibration of an endoscope with the camera X, before a re-mount: hec calibrate on
/// 40 frames of the simulator's endoscope mode, as a prior with a re-mount's spread (per axis).
inline CalibrationOptions::Prior endoscope_prior(const Pose& X, unsigned seed, double spread_deg, double spread_mm) {
  SimulationOptions o;
  o.mode = SimulationMode::endoscope;
  o.frames = 40;
  o.seed = seed;
  o.hand_T_camera = X;
  const SimulatedSession s = simulate(o);
  const CalibrationResult r = calibrate(s.frames, s.setup, mm_options());
  if (!r.X_covariance || !r.frame_noise) throw std::runtime_error("the stored calibration has no covariance");
  return with_prior({Setup::eye_in_hand, r.X, *r.X_covariance, *r.frame_noise, "mm", ""}, spread_deg, spread_mm)
      .prior.value();
}

/// The prior's benefit: over `trials` stored calibrations (30 frames; seeds from first_seed),
/// re-mounts drawn from a spread of (spread_deg, spread_mm) per axis, each followed by a short,
/// poorly spread session (short_session). RMS errors against the new truth of the frames alone,
/// the stored X alone and both, the RMS of the fused error over its sigma, and how often the
/// prior was used.
struct PriorBenefit {
  double rot_data = 0, rot_stored = 0, rot_fused = 0, tr_data = 0, tr_stored = 0, tr_fused = 0;
  double z_rot = 0, z_tr = 0;  ///< RMS of error / reported sigma of the fused X
  int used = 0, trials = 0;
};

inline PriorBenefit prior_benefit(int trials, unsigned first_seed, double spread_deg = 0.15, double spread_mm = 0.75) {
  std::vector<double> rd, rs, rf, td, ts, tf, zr, zt;
  PriorBenefit b;
  b.trials = trials;
  for (int k = 0; k < trials; ++k) {
    const unsigned seed = first_seed + unsigned(k);
    const Stored s = stored_calibration(30, seed, Setup::eye_in_hand);
    const Pose X_now = remount_drawn(s.truth.truth_X(), spread_deg, spread_mm, seed + 100);
    const SimulatedSession fresh = short_session(X_now, seed + 200);
    const CalibrationResult alone = calibrate(fresh.frames, fresh.setup, mm_options());
    const CalibrationResult fused =
        calibrate(fresh.frames, fresh.setup, with_prior(s.calibration, spread_deg, spread_mm));
    if (!fused.prior || !fused.uncertainty) throw std::runtime_error("the prior was not tested");
    b.used += fused.prior->used;
    rd.push_back(rotation_error_deg(alone.X, X_now));
    rs.push_back(rotation_error_deg(s.calibration.X, X_now));
    rf.push_back(rotation_error_deg(fused.X, X_now));
    td.push_back(translation_error(alone.X, X_now));
    ts.push_back(translation_error(s.calibration.X, X_now));
    tf.push_back(translation_error(fused.X, X_now));
    zr.push_back(rf.back() / fused.uncertainty->rotation_deg);
    zt.push_back(tf.back() / fused.uncertainty->translation);
  }
  const auto rms = [](const std::vector<double>& v) {
    double sum = 0;
    for (double x : v) sum += x * x;
    return std::sqrt(sum / double(v.size()));
  };
  b.rot_data = rms(rd), b.rot_stored = rms(rs), b.rot_fused = rms(rf);
  b.tr_data = rms(td), b.tr_stored = rms(ts), b.tr_fused = rms(tf);
  b.z_rot = rms(zr), b.z_tr = rms(zt);
  return b;
}

}  // namespace hec::testing::remount
