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

}  // namespace hec::testing::remount
