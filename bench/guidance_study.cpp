// Guidance study (see guidance_study.hpp): guided against random next poses, many seeds.
#include "guidance_study.hpp"
#include "stats.hpp"

#include <fmt/core.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

import hec;

namespace hec::bench {
namespace {

/// One run: the start session, then frames at the strategy's poses.
struct Run {
  int frames_to_target = -1;  ///< added frames until the one-sigma target is met; -1: not within max_added
  double rot_err_after = std::numeric_limits<double>::quiet_NaN(), trans_err_after = rot_err_after;
  std::vector<double> predicted_over_obtained_rot, predicted_over_obtained_trans;
  int generic = 0;  ///< suggestions that were generic (no estimate yet)
};

Run run_one(const GuidanceScenario& g, bool guided, const GuidanceStudyOptions& o) {
  std::vector<Observation> frames;
  for (std::size_t i = 0; i < g.start.size(); ++i) frames.push_back(observe(g, g.start[i], static_cast<int>(i)));
  CalibrationOptions cal;
  cal.tolerance = {o.target_rotation_deg * 3, o.target_translation_mm * 3, "mm", {}};
  GuidanceOptions go;
  go.target_point = g.target_point;
  go.candidates = o.candidates;
  go.random = !guided;
  go.alternatives = 0;
  Run run;
  for (int k = 1; k <= o.max_added; ++k) {
    go.seed = static_cast<unsigned>(g.seed * 1000 + std::uint64_t(k));
    const NextPose n = suggest_next_pose(frames, g.setup, cal, go);
    if (n.basis != "information") ++run.generic;
    const PoseSuggestion& s = n.suggestions.front();
    // The robot goes to the suggested pose; what it reads there and what the camera sees carry noise.
    frames.push_back(observe(g, s.base_T_hand, static_cast<int>(frames.size())));
    std::optional<CalibrationResult> r;
    try {
      r = calibrate(frames, g.setup, cal);
    } catch (const CalibrationError&) {
    }
    if (r && r->uncertainty && s.predicted) {
      run.predicted_over_obtained_rot.push_back(s.predicted->rotation_deg / r->uncertainty->rotation_deg);
      run.predicted_over_obtained_trans.push_back(s.predicted->translation / r->uncertainty->translation);
    }
    if (k == o.error_after && r) {
      run.rot_err_after = angle_between(r->X.q, g.hand_T_camera.q) / deg;
      run.trans_err_after = (r->X.t - g.hand_T_camera.t).norm();
    }
    if (run.frames_to_target < 0 && r && r->uncertainty && r->uncertainty->rotation_deg <= o.target_rotation_deg &&
        r->uncertainty->translation <= o.target_translation_mm)
      run.frames_to_target = k;
    if (run.frames_to_target > 0 && k >= o.error_after) break;
  }
  return run;
}

/// Five frames added to an endoscope start session at the pose `next` picks (the robot reaches it
/// exactly); the calibration of all frames.
template <class Next>
CalibrationResult add_frames(const GuidanceScenario& g, int added, Next next) {
  std::vector<Observation> frames;
  for (std::size_t i = 0; i < g.start.size(); ++i) frames.push_back(observe(g, g.start[i], static_cast<int>(i)));
  Pose now = g.start.back();
  for (int k = 0; k < added; ++k) {
    now = next(frames, now, k);
    frames.push_back(observe(g, now, static_cast<int>(frames.size())));
  }
  CalibrationOptions cal;
  cal.tolerance = {0.1, 1.0, "mm", {}};
  return calibrate(frames, g.setup, cal);
}

/// The paper's setting against the strongest control: endoscope sessions in a 10-degree cone,
/// five frames at the suggestions (the trocar point found, or given exactly) or at random pivots
/// of 10-40 degrees about the true point.
void trocar_against_pivots(const GuidanceStudyOptions& o, GuidanceStudyResult& out) {
  constexpr int added = 5;
  const int seeds = 2 * o.seeds;
  std::vector<double> er[3], et[3], offsets;
  for (int seed = 1; seed <= seeds; ++seed) {
    const GuidanceScenario g =
        guidance_scenario(GuidanceScenarioKind::trocar, static_cast<std::uint64_t>(1000 + seed), 6, 10.0);
    for (int strategy = 0; strategy < 3; ++strategy) {
      const CalibrationResult r =
          add_frames(g, added, [&](const std::vector<Observation>& frames, const Pose& now, int k) {
            if (strategy == 2) return random_trocar_pivot(g, now, static_cast<std::uint64_t>(k));
            GuidanceOptions go;
            go.target_point = g.target_point;
            go.candidates = o.candidates;
            go.alternatives = 0;
            go.seed = static_cast<unsigned>(seed * 1000 + k);
            if (strategy == 1) {
              go.fulcrum_mode = GuidanceOptions::FulcrumMode::given;
              go.fulcrum_point = *g.fulcrum;
            }
            CalibrationOptions cal;
            cal.tolerance = {0.1, 1.0, "mm", {}};
            const Pose H = suggest_next_pose(frames, g.setup, cal, go).suggestions.front().base_T_hand;
            if (strategy == 0) offsets.push_back(trocar_offset(g, H));
            return H;
          });
      er[strategy].push_back(angle_between(r.X.q, g.hand_T_camera.q) / deg);
      et[strategy].push_back((r.X.t - g.hand_T_camera.t).norm());
    }
    std::fprintf(stderr,
                 "  trocar pivots seed %d: found %.4f deg %.4f mm, given %.4f deg %.4f mm, pivots %.4f deg %.4f mm\n",
                 seed, er[0].back(), et[0].back(), er[1].back(), et[1].back(), er[2].back(), et[2].back());
  }
  std::string& md = out.markdown;
  md += fmt::format(
      "### At the trocar, against random pivots about the true point\n\n"
      "Endoscope start sessions of 6 frames whose camera rotation axes lie within a 10-degree cone (seeds 1001..{}),\n"
      "then {} frames at the best suggestion, with the trocar point found in the session or given exactly, or at "
      "random\n"
      "pivots of 10-40 deg about a random axis through the TRUE trocar point, insertion changed by up to 5 mm, the\n"
      "target in view (`hec::random_trocar_pivot`, the strongest control). The robot reaches every pose exactly, so a\n"
      "suggestion off the real point is tissue damage: the distance of the suggested shaft from the true point is\n"
      "measured for every suggestion. Error of X after the {} frames, RMS over the seeds.\n\n"
      "| strategy | rotation error (deg) | translation error (mm) | over random pivots |\n|---|---|---|---|\n",
      1000 + seeds, added, added);
  const char* names[3] = {"guided, trocar point found in the session", "guided, trocar point given exactly",
                          "random pivots about the true point"};
  for (int k = 0; k < 3; ++k)
    md += fmt::format(
        "| {} | {:.4f} | {:.4f} | {} |\n", names[k], rms(er[k]), rms(et[k]),
        k == 2 ? std::string("—") : fmt::format("{:.2f}, {:.2f}", rms(er[k]) / rms(er[2]), rms(et[k]) / rms(et[2])));
  std::sort(offsets.begin(), offsets.end());
  md += fmt::format(
      "\nShaft of the {} suggestions (point found) from the true trocar point: median {:.2f} mm, largest {:.2f} "
      "mm.\n\n",
      offsets.size(), median(offsets), offsets.back());
  out.targets.push_back({"guidance at the trocar: every suggestion's shaft within 2 mm of the true point",
                         fmt::format("largest {:.2f} mm over {} suggestions", offsets.back(), offsets.size()),
                         offsets.back() <= 2.0});
  for (int k = 0; k < 2; ++k)
    out.targets.push_back(
        {fmt::format("guidance at the trocar ({}): error at most 0.7x random pivots about the true point",
                     k == 0 ? "point found" : "point given"),
         fmt::format("rotation {:.2f}x, translation {:.2f}x", rms(er[k]) / rms(er[2]), rms(et[k]) / rms(et[2])),
         rms(er[k]) <= 0.7 * rms(er[2]) && rms(et[k]) <= 0.7 * rms(et[2])});
}

}  // namespace

GuidanceStudyResult run_guidance_study(const GuidanceStudyOptions& o) {
  GuidanceStudyResult out;
  std::string& md = out.markdown;
  md += fmt::format(
      "## Guidance: next-pose suggestions against random poses\n\n"
      "A poor start session of 6 frames whose camera rotation axes lie within a narrow cone (free robot: the camera\n"
      "swings about the board centre about axes within 3 deg of one direction; trocar: the endoscope pans in one\n"
      "plane about the trocar point, tilt and roll wobbling by 1 deg), default noise (camera 0.03 deg / 0.1 mm,\n"
      "robot 0.02 deg / 0.1 mm). Then up to {} frames are added one at a time, either at the best `hec next-pose`\n"
      "suggestion (**guided**) or at a random pose drawn by the same sampler under the same constraints (target in\n"
      "view, step limit, trocar) (**random**); the robot reaches the pose and both sensors add their noise\n"
      "(`hec::observe`). Both find the trocar point in the frames and keep the shaft within 1 mm (`trocar_tolerance`)\n"
      "of wherever the frames that found it allow the point to be (motions about one axis leave it free to slide "
      "along\n"
      "that axis: turning about that axis costs nothing, turning the shaft about others is limited).\n"
      "Seeds 1..{} per scenario. Target: one-sigma uncertainty of X within {} deg and {} mm.\n"
      "Frames needed: added frames until the reported uncertainty meets the target ({}+ when not within {}).\n"
      "Error after {}: the error of X against the truth after {} added frames, RMS over the seeds. Prediction:\n"
      "the uncertainty next-pose predicted before the frame was recorded over the one reported after it, median\n"
      "over every guided step.\n\n",
      o.max_added, o.seeds, o.target_rotation_deg, o.target_translation_mm, o.max_added + 1, o.max_added, o.error_after,
      o.error_after);
  md +=
      "| scenario | strategy | frames needed (median) | reached | rotation error after 5 (deg) | translation error "
      "after 5 "
      "(mm) | predicted / obtained (rotation, translation) |\n|---|---|---|---|---|---|---|\n";
  for (const auto kind : {GuidanceScenarioKind::free_robot, GuidanceScenarioKind::trocar}) {
    const std::string name = kind == GuidanceScenarioKind::free_robot ? "free robot" : "endoscope through a trocar";
    double needed[2] = {0, 0}, rot_err[2] = {0, 0}, trans_err[2] = {0, 0};
    std::vector<double> ratio_r, ratio_t;
    for (int strategy = 0; strategy < 2; ++strategy) {
      const bool guided = strategy == 0;
      std::vector<double> need, er, et;
      int reached = 0, generic = 0;
      for (int seed = 1; seed <= o.seeds; ++seed) {
        const GuidanceScenario g = guidance_scenario(kind, static_cast<std::uint64_t>(seed));
        const Run r = run_one(g, guided, o);
        need.push_back(r.frames_to_target > 0 ? r.frames_to_target : o.max_added + 1);
        reached += r.frames_to_target > 0 ? 1 : 0;
        er.push_back(r.rot_err_after);
        et.push_back(r.trans_err_after);
        generic += r.generic;
        if (guided) {
          ratio_r.insert(ratio_r.end(), r.predicted_over_obtained_rot.begin(), r.predicted_over_obtained_rot.end());
          ratio_t.insert(ratio_t.end(), r.predicted_over_obtained_trans.begin(), r.predicted_over_obtained_trans.end());
        }
        std::fprintf(stderr, "  guidance %s %s seed %d: frames %d, error after %d: %.4f deg %.4f mm\n", name.c_str(),
                     guided ? "guided" : "random", seed, r.frames_to_target, o.error_after, r.rot_err_after,
                     r.trans_err_after);
      }
      needed[strategy] = median(need);
      rot_err[strategy] = rms(er);
      trans_err[strategy] = rms(et);
      md += fmt::format("| {} | {} | {:g} | {}/{} | {:.4f} | {:.4f} | {} |\n", name, guided ? "guided" : "random",
                        needed[strategy], reached, o.seeds, rot_err[strategy], trans_err[strategy],
                        guided ? fmt::format("{:.2f}, {:.2f}", median(ratio_r), median(ratio_t)) : std::string("—"));
      (void)generic;
    }
    out.targets.push_back({fmt::format("guidance, {}: guided needs at most half the frames of random", name),
                           fmt::format("{:g} vs {:g} frames (median)", needed[0], needed[1]),
                           needed[0] <= 0.5 * needed[1]});
    out.targets.push_back({fmt::format("guidance, {}: error after 5 added frames at most half of random's", name),
                           fmt::format("rotation {:.4f} vs {:.4f} deg, translation {:.4f} vs {:.4f} mm", rot_err[0],
                                       rot_err[1], trans_err[0], trans_err[1]),
                           rot_err[0] <= 0.5 * rot_err[1] && trans_err[0] <= 0.5 * trans_err[1]});
    const double mr = median(ratio_r), mt = median(ratio_t);
    out.targets.push_back({fmt::format("guidance, {}: predicted / obtained uncertainty, median within 0.7-1.4", name),
                           fmt::format("rotation {:.2f}, translation {:.2f}", mr, mt),
                           mr >= 0.7 && mr <= 1.4 && mt >= 0.7 && mt <= 1.4});
  }
  md += "\n";
  trocar_against_pivots(o, out);
  return out;
}

}  // namespace hec::bench
