// Re-mount study (see remount_study.hpp).
#include "remount_study.hpp"
#include "stats.hpp"
#include "text.hpp"
#include "support/remount.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <optional>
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

/// A guided re-calibration of the simulated endoscope (trocar scenario) after a re-mount: its
/// poor start frames, then frames at the suggestions until the reported one-sigma uncertainty
/// meets the target, with or without the stored X as a prior.
struct Recalibration {
  int frames_added = -1;  ///< -1: not within max_added
  double rot_err = 0, tr_err = 0, rot_sigma = 0, tr_sigma = 0;
  bool prior_used = false;
};

Recalibration guided_recalibration(const GuidanceScenario& g, const std::optional<CalibrationOptions::Prior>& prior,
                                   const RecalibrationTarget& target, unsigned seed) {
  std::vector<Observation> frames;
  for (std::size_t i = 0; i < g.start.size(); ++i) frames.push_back(observe(g, g.start[i], static_cast<int>(i)));
  CalibrationOptions cal;
  cal.tolerance = {target.rotation_deg * 3, target.translation_mm * 3, "mm", {}};
  cal.prior = prior;
  GuidanceOptions go;
  go.target_point = g.target_point;
  go.candidates = target.candidates;
  go.alternatives = 0;
  Recalibration out;
  for (int k = 0; k <= target.max_added; ++k) {
    try {
      const CalibrationResult r = calibrate(frames, g.setup, cal);
      if (r.uncertainty && r.uncertainty->rotation_deg <= target.rotation_deg &&
          r.uncertainty->translation <= target.translation_mm) {
        out.frames_added = k;
        out.rot_err = angle_between(r.X.q, g.hand_T_camera.q) / deg;
        out.tr_err = (r.X.t - g.hand_T_camera.t).norm();
        out.rot_sigma = r.uncertainty->rotation_deg;
        out.tr_sigma = r.uncertainty->translation;
        out.prior_used = r.prior && r.prior->used;
        return out;
      }
    } catch (const CalibrationError&) {
    }
    if (k == target.max_added) break;
    go.seed = seed * 1000 + unsigned(k);
    const NextPose n = suggest_next_pose(frames, g.setup, cal, go);
    frames.push_back(observe(g, n.suggestions.front().base_T_hand, static_cast<int>(frames.size())));
  }
  return out;
}

/// One guided recording on the simulated AESOP, calibrated as hec calibrate would (with the
/// prior when given): frames recorded, and the error of X over its reported sigma.
struct AesopRun {
  bool ok = false;
  int frames = 0;
  double rot_err = 0, tr_err = 0, rot_sigma = 0, tr_sigma = 0;
};

AesopRun aesop_outcome(const std::string& dir, const std::string& prior_text) {
  AesopRun out;
  try {
    const Session s = parse_session(slurp(dir + "/session.json"));
    if (!s.ground_truth) return out;
    const std::string request_text =
        prior_text.empty() ? "{}" : "{\"prior\": " + prior_text + ", \"prior_spread\": \"0.15,0.75mm\"}";
    const CalibrationResult r = calibrate_session(s, calibration_request_from_json(request_text));
    if (!r.uncertainty) return out;
    out.ok = true;
    out.frames = int(s.frames.size());
    out.rot_err = angle_between(r.X.q, s.ground_truth->X.q) / deg;
    out.tr_err = (r.X.t - s.ground_truth->X.t).norm();
    out.rot_sigma = r.uncertainty->rotation_deg;
    out.tr_sigma = r.uncertainty->translation;
  } catch (const std::exception&) {
  }
  return out;
}

/// Re-calibrations of the simulated AESOP after a re-mount: a stored calibration from a guided
/// recording of 25 frames, then the camera head re-mounted (0.2 deg, 1 mm) and a new guided
/// recording until --until 0.05,0.3, with and without the stored result as the prior (the two
/// run side by side). The markdown section, and the median frames with and without.
std::string aesop_recalibration(const RemountStudyOptions& o, double& frames_with, double& frames_without) {
  namespace fs = std::filesystem;
  std::vector<double> need[2], zr[2], zt[2], saved;
  int failed = 0;
  const std::string common = "record --simulate --guided --joint-speed 300 --frames 40";
  for (int k = 1; k <= o.aesop_seeds; ++k) {
    const std::string stored = fmt::format("{}/aesop-stored-{}", o.work, k);
    const std::string runs[2] = {fmt::format("{}/aesop-plain-{}", o.work, k),
                                 fmt::format("{}/aesop-prior-{}", o.work, k)};
    for (const auto& d : {stored, runs[0], runs[1]}) fs::remove_all(d);
    const std::string first = fmt::format(
        "'{0}' record --simulate --guided --joint-speed 300 --frames 25 --seed {1} -o '{2}' > '{2}.log' 2>&1 && "
        "'{0}' calibrate '{2}/session.json' -o '{2}.json' > /dev/null 2>&1",
        o.cli, k, stored);
    if (std::system(first.c_str()) != 0) {
      ++failed;
      continue;
    }
    const std::string again = fmt::format(
        "'{0}' {1} --remount 0.2,1 --until 0.05,0.3 --seed {2} -o '{3}' > '{3}.log' 2>&1 & "
        "'{0}' {1} --remount 0.2,1 --until 0.05,0.3 --seed {2} --prior '{4}.json' --prior-spread 0.15,0.75 -o '{5}' "
        "> '{5}.log' 2>&1 & wait",
        o.cli, common, 100 + k, runs[0], stored, runs[1]);
    if (std::system(again.c_str()) != 0) {
      ++failed;
      continue;
    }
    const std::string prior_text = slurp(stored + ".json");
    const AesopRun r[2] = {aesop_outcome(runs[0], ""), aesop_outcome(runs[1], prior_text)};
    if (!r[0].ok || !r[1].ok) {
      ++failed;
      continue;
    }
    for (int with = 0; with < 2; ++with) {
      need[with].push_back(r[with].frames);
      zr[with].push_back(r[with].rot_err / r[with].rot_sigma);
      zt[with].push_back(r[with].tr_err / r[with].tr_sigma);
    }
    saved.push_back(r[0].frames - r[1].frames);
    fmt::print("  AESOP re-calibration seed {}: {} frames without the prior, {} with it\n", k, r[0].frames,
               r[1].frames);
  }
  frames_without = median(need[0]);
  frames_with = median(need[1]);
  return fmt::format(
      "\nOn the simulated AESOP (`hec record --simulate --guided`: the DH model driven over its serial protocol, the "
      "synthetic camera's images, chessboard detection and PnP): a stored calibration from a guided recording of 25 "
      "frames (seed k), then the camera head re-mounted by 0.2 deg and 1 mm (`--remount 0.2,1`) and a new guided "
      "recording (seed 100 + k) until `--until 0.05,0.3`, without and with `--prior STORED --prior-spread "
      "0.15,0.75`; {} re-mounts{}. The recorder runs in real time, so a rerun differs frame by frame. Frames "
      "recorded (including those before the first estimate):\n\n"
      "| | frames (median) | mean | error / sigma of the final calibration (RMS): rotation | translation |\n"
      "|---|---|---|---|---|\n"
      "| without the prior | {:g} | {:.1f} | {:.2f} | {:.2f} |\n"
      "| with the prior | {:g} | {:.1f} | {:.2f} | {:.2f} |\n\n"
      "Frames saved per re-mount: mean {:.2f} (paired sign-flip p = {:.3g}).\n",
      need[0].size(), failed ? fmt::format(" ({} runs failed and are left out)", failed) : "", frames_without,
      mean(need[0]), rms(zr[0]), rms(zt[0]), frames_with, mean(need[1]), rms(zr[1]), rms(zt[1]), mean(saved),
      sign_flip_p(saved));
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
      "## Re-mounted camera: `hec check`, the prior and the accuracy at a point\n\n"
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

  // The prior's benefit with a short, poorly spread session (fresh seeds; the test uses 2000 on).
  const PriorBenefit b = prior_benefit(std::max(30, n / 4), 60000);
  md += fmt::format(
      "\nThe prior (`--prior`, `--prior-spread 0.15,0.75mm`): {} stored calibrations (30 frames), re-mounts drawn "
      "from that spread per axis, each new session 6 frames about axes in a 5-degree cone. RMS error against the "
      "new truth:\n\n"
      "| | frames alone | stored X alone | both (hec) |\n|---|---|---|---|\n"
      "| rotation [deg] | {:.4f} | {:.4f} | {:.4f} |\n| translation [mm] | {:.3f} | {:.3f} | {:.3f} |\n\n"
      "The prior was used in {} of {}; its error over the reported sigma (RMS; 1 is honest): rotation {:.2f}, "
      "translation {:.2f}.\n",
      b.trials, b.rot_data, b.rot_stored, b.rot_fused, b.tr_data, b.tr_stored, b.tr_fused, b.used, b.trials, b.z_rot,
      b.z_tr);

  // Guided re-calibration of the simulated endoscope with and without the prior.
  const RecalibrationTarget target{opt.recalibration_max_added, opt.recalibration_candidates, 0.05, 0.3};
  std::vector<double> need[2], zr[2], zt[2];
  int reached[2] = {0, 0}, used = 0;
  for (int k = 0; k < opt.recalibration_seeds; ++k) {
    const unsigned seed = 3000 + unsigned(k);
    GuidanceScenario g = guidance_scenario(GuidanceScenarioKind::trocar, seed, 6, 10.0);
    const CalibrationOptions::Prior prior = endoscope_prior(g.hand_T_camera, seed + 100, 0.15, 0.75);
    g.hand_T_camera = remount_drawn(g.hand_T_camera, 0.15, 0.75, seed + 200);
    for (int with = 0; with < 2; ++with) {
      const Recalibration r = guided_recalibration(g, with ? std::optional(prior) : std::nullopt, target, seed);
      need[with].push_back(r.frames_added >= 0 ? r.frames_added : target.max_added + 1);
      if (r.frames_added >= 0) {
        ++reached[with];
        zr[with].push_back(r.rot_err / r.rot_sigma);
        zt[with].push_back(r.tr_err / r.tr_sigma);
        used += with && r.prior_used;
      }
    }
    fmt::print("  guided re-calibration seed {}: {} frames without the prior, {} with it\n", seed, need[0].back(),
               need[1].back());
  }
  const double frames_without = median(need[0]), frames_with = median(need[1]);
  std::vector<double> saved;
  for (std::size_t k = 0; k < need[0].size(); ++k) saved.push_back(need[0][k] - need[1][k]);
  md += fmt::format(
      "\nGuided re-calibration of the simulated endoscope (in-process: the robot reaches each suggestion exactly, "
      "frames drawn with the simulator's noise): "
      "{} re-mounts (spread 0.15 deg, 0.75 mm per axis) of the trocar scenario's camera, stored from 40 frames of "
      "the endoscope simulator; the new session starts with 6 frames tilted in one plane (axes in a 10-degree cone), "
      "then adds frames at `next-pose`'s suggestion until the reported one sigma is within 0.05 deg and 0.3 mm "
      "(at most {} added).\n\n"
      "| | frames added (median) | mean | reached | error / sigma at the end (RMS): rotation | translation |\n"
      "|---|---|---|---|---|---|\n"
      "| without the prior | {:g} | {:.1f} | {} of {} | {:.2f} | {:.2f} |\n"
      "| with the prior | {:g} | {:.1f} | {} of {} | {:.2f} | {:.2f} |\n\n"
      "The prior was used in {} of the {} runs that reached the target with it; frames saved per re-mount: mean "
      "{:.2f} (paired sign-flip p = {:.3g}).\n",
      opt.recalibration_seeds, target.max_added, frames_without, mean(need[0]), reached[0], opt.recalibration_seeds,
      rms(zr[0]), rms(zt[0]), frames_with, mean(need[1]), reached[1], opt.recalibration_seeds, rms(zr[1]), rms(zt[1]),
      used, reached[1], mean(saved), sign_flip_p(saved));
  double aesop_with = 0, aesop_without = 0;
  if (opt.aesop_seeds > 0 && !opt.cli.empty()) md += aesop_recalibration(opt, aesop_with, aesop_without);
  out.markdown = md;
  out.targets.push_back({"check: false alarms at alpha 0.05 (worst row)", pct(worst_fa), worst_fa <= 0.065});
  out.targets.push_back(
      {"check: re-mounts of 0.15 deg and 0.75 mm found with 5 frames (worst row)", pct(power_main), power_main >= 0.9});
  const double worst_point =
      std::max({std::abs(std::log(in_on)), std::abs(std::log(in_off)), std::abs(std::log(to_on))});
  out.targets.push_back({"point sigma honest: realised / reported within 0.8-1.25",
                         fmt::format("{:.2f}, {:.2f}, {:.2f}", in_on, in_off, to_on), worst_point <= std::log(1.25)});
  out.targets.push_back(
      {"prior: a short session better with the stored X than both alone, sigma honest (0.6-1.5)",
       fmt::format("{:.4f} deg, {:.3f} mm (alone {:.4f}, {:.3f}; stored {:.4f}, {:.3f}); {:.2f}, {:.2f}", b.rot_fused,
                   b.tr_fused, b.rot_data, b.tr_data, b.rot_stored, b.tr_stored, b.z_rot, b.z_tr),
       b.rot_fused <= std::min(b.rot_data, b.rot_stored) * 1.05 &&
           b.tr_fused <= std::min(b.tr_data, b.tr_stored) * 1.05 && b.z_rot > 0.6 && b.z_rot < 1.5 && b.z_tr > 0.6 &&
           b.z_tr < 1.5});
  out.targets.push_back(
      {"guided re-calibration: fewer frames to 0.05 deg, 0.3 mm with the prior (median)",
       fmt::format("{:g} with, {:g} without (mean saved {:.2f})", frames_with, frames_without, mean(saved)),
       frames_with < frames_without && mean(saved) > 0});
  if (opt.aesop_seeds > 0 && !opt.cli.empty())
    out.targets.push_back({"guided re-calibration of the simulated AESOP: fewer frames with the prior (median)",
                           fmt::format("{:g} with, {:g} without", aesop_with, aesop_without),
                           aesop_with < aesop_without});
  return out;
}

}  // namespace hec::bench
