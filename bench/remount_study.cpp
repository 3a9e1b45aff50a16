// Re-mount study (see remount_study.hpp).
#include "remount_study.hpp"
#include "stats.hpp"
#include "support/remount.hpp"

#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

import hec;

namespace hec::bench {
namespace {

using namespace hec::testing::remount;

std::string pct(double v) { return fmt::format("{:.1f} %", 100 * v); }

/// The realised error of X at a camera-frame point over its reported sigma (RMS over the seeds),
/// on calibrations of `frames` frames of a free robot with axes in a 20-degree cone.
double point_ratio(Setup setup, const Vector3<double>& point, int seeds, int frames) {
  std::vector<double> err, sigma;
  for (int k = 0; k < seeds; ++k) {
    SimulationOptions o;
    o.mode = SimulationMode::cone;
    o.setup = setup;
    o.frames = frames;
    o.seed = 20000 + unsigned(k);
    o.cone_half_angle_deg = 20;
    const SimulatedSession s = simulate(o);
    CalibrationOptions co = hec::testing::mm_options();
    co.points = {point};
    const CalibrationResult r = calibrate(s.frames, setup, co);
    if (r.point_uncertainty.empty()) continue;
    err.push_back((r.X * point - s.truth_X() * point).norm());
    sigma.push_back(r.point_uncertainty[0].sigma);
  }
  return rms(err) / rms(sigma);
}

}  // namespace

RemountStudyResult run_remount_study(const RemountStudyOptions& opt) {
  RemountStudyResult out;
  const int n = opt.trials;
  CheckOptions plain;
  plain.residuals_only = true;
  struct Row {
    std::string what;
    Setup setup;
    int stored, frames;
    double rot, trans;
  };
  const std::vector<Row> rows = {
      {"eye-in-hand, stored 20 frames, 5 new", Setup::eye_in_hand, 20, 5, 0.15, 0.75},
      {"eye-in-hand, stored 40 frames, 5 new", Setup::eye_in_hand, 40, 5, 0.15, 0.75},
      {"eye-in-hand, stored 30 frames, 3 new", Setup::eye_in_hand, 30, 3, 0.15, 0.75},
      {"eye-in-hand, stored 30 frames, 5 new, re-mount 0.05 deg / 0.25 mm", Setup::eye_in_hand, 30, 5, 0.05, 0.25},
      {"eye-to-hand, stored 30 frames, 5 new", Setup::eye_to_hand, 30, 5, 0.15, 0.75},
  };
  std::string md =
      "## Re-mounted camera: `hec check` and the accuracy at a point\n\n"
      "A stored calibration (hec calibrate on a simulated free-robot session, cone mode, default noise) checked "
      "against new frames of a free robot at a target placed anew (moved by up to 100 mm and 10 deg), of the same "
      "camera (false alarms at alpha = 0.05) and of a camera re-mounted by the stated rotation and translation in "
      "random directions (found). `hec check` (the change of X, F test; docs/cli.md) beside the plain chi-square "
      "test of the target-pose residuals with the stored X. " +
      std::to_string(n) + " stored calibrations per row (at 5 %, the rate of " + std::to_string(n) +
      " trials lies within +-" + fmt::format("{:.1f}", 196 * std::sqrt(0.05 * 0.95 / n)) +
      " points with 95 %).\n\n"
      "The last two columns compare the tests at equal size: the share of re-mounts each finds at the threshold "
      "that gives it 5 % false alarms on this row's own same-camera checks.\n\n"
      "| case | re-mount | false alarms: check | plain | found: check | plain | at equal size: check | plain "
      "|\n|---|---|---|---|---|---|---|---|\n";
  double worst_fa = 0, power_main = 1;
  for (const auto& r : rows) {
    fmt::print("  check study: {}\n", r.what);
    const Rates c = check_rates(r.setup, r.stored, r.frames, n, 40000, r.rot, r.trans);
    const Rates p = check_rates(r.setup, r.stored, r.frames, n, 40000, r.rot, r.trans, plain);
    md += fmt::format("| {} | {:g} deg, {:g} mm | {} | {} | {} | {} | {} | {} |\n", r.what, r.rot, r.trans,
                      pct(c.false_alarms), pct(p.false_alarms), pct(c.detected), pct(p.detected),
                      pct(power_at_size(c, 0.05)), pct(power_at_size(p, 0.05)));
    worst_fa = std::max(worst_fa, c.false_alarms);
    if (r.frames == 5 && r.rot == 0.15) power_main = std::min(power_main, c.detected);
  }
  // Time of one check of 5 frames (median).
  std::vector<double> times;
  {
    const Stored s = stored_calibration(30, 1, Setup::eye_in_hand);
    const auto frames = new_frames(s, s.truth.truth_X(), 5, 2).frames;
    for (int k = 0; k < 50; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      (void)check_calibration(s.calibration, frames, {});
      times.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  md += fmt::format("\nOne check of 5 frames takes {:.2f} ms (median of 50).\n\n", median(times) * 1e3);
  const Vector3<double> on_axis(0, 0, 200), off_axis(40, -30, 150);
  const int point_seeds = std::max(20, n / 4);
  const double in_on = point_ratio(Setup::eye_in_hand, on_axis, point_seeds, 15);
  const double in_off = point_ratio(Setup::eye_in_hand, off_axis, point_seeds, 15);
  const double to_on = point_ratio(Setup::eye_to_hand, on_axis, point_seeds, 15);
  md += fmt::format(
      "Accuracy at a working point (`--point`): the realised error of X carried to a camera-frame point, over the "
      "reported sigma there (RMS over {} calibrations of 15 frames, axes in a 20-degree cone; 1 is honest): "
      "eye-in-hand {:.2f} at (0, 0, 200) mm and {:.2f} at (40, -30, 150) mm, eye-to-hand {:.2f} at (0, 0, 200) mm.\n",
      point_seeds, in_on, in_off, to_on);
  out.markdown = md;
  out.targets.push_back({"check: false alarms at alpha 0.05 (worst row)", pct(worst_fa), worst_fa <= 0.065});
  out.targets.push_back(
      {"check: re-mounts of 0.15 deg and 0.75 mm found with 5 frames (worst row)", pct(power_main), power_main >= 0.9});
  const double worst_point =
      std::max({std::abs(std::log(in_on)), std::abs(std::log(in_off)), std::abs(std::log(to_on))});
  out.targets.push_back({"point sigma honest: realised / reported within 0.8-1.25",
                         fmt::format("{:.2f}, {:.2f}, {:.2f}", in_on, in_off, to_on), worst_point <= std::log(1.25)});
  return out;
}

}  // namespace hec::bench
