// The target study of hec_bench (target_study.hpp).
#include "target_study.hpp"
#include "stats.hpp"
#include "text.hpp"

#include <fmt/core.h>

#include <array>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <vector>

import hec;

namespace hec::bench {
namespace {

namespace fs = std::filesystem;
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

/// The three targets, of about one size (225 x 175-186 mm), as `hec record` takes them.
struct StudiedTarget {
  const char* name;
  const char* slug;
  const char* record_args;  ///< the recorder's target options
};
constexpr std::array<StudiedTarget, 3> studied{{
    {"chessboard, 8 x 6 inner corners, 25 mm squares", "chessboard", "--cols 8 --rows 6 --square 25"},
    {"ChArUco board, 9 x 7 squares of 25 mm, DICT_5X5_100", "charuco",
     R"(--target '{"type": "charuco", "squares_x": 9, "squares_y": 7, "square": 25, "marker": 18, )"
     R"("dictionary": "DICT_5X5_100"}')"},
    {"AprilGrid, 6 x 5 tags of 30 mm, spacing 0.25, tag36h11", "aprilgrid",
     R"(--target '{"type": "aprilgrid", "tags_x": 6, "tags_y": 5, "tag": 30, "spacing": 0.25, )"
     R"("family": "tag36h11"}')"},
}};

/// One recording: the frames its target was posed in (and of them the partial views), and the
/// error of X from `hec calibrate`'s defaults against the simulator's truth (NaN: no calibration).
struct Recording {
  bool made = false;
  int posed = 0, partial = 0;
  double rot_deg = nan_v, trans_mm = nan_v;
};

Recording evaluate(const std::string& session_path) {
  Recording out;
  Session s;
  try {
    s = parse_session(slurp(session_path));
  } catch (const SessionError&) {
    return out;
  }
  if (!s.ground_truth || !s.target) return out;
  out.made = true;
  const std::size_t all = target_point_count(*s.target);
  for (const SessionFrame& f : s.frames) {
    if (!f.camera_T_target) continue;
    ++out.posed;
    out.partial += !f.corner_ids.empty() && f.corner_ids.size() < all ? 1 : 0;
  }
  try {
    const CalibrationResult r = calibrate_session(s, CalibrationRequest{});
    out.rot_deg = angle_between(r.X.q, s.ground_truth->X.q) * 180 / std::numbers::pi;
    out.trans_mm = (r.X.t - s.ground_truth->X.t).norm() * metres_per_unit(s.length_unit) / metres_per_unit("mm");
  } catch (const CalibrationError&) {
  }
  return out;
}

}  // namespace

TargetStudyResult run_target_study(const TargetStudyOptions& o) {
  TargetStudyResult out;
  fs::create_directories(o.work);
  // Every (seed, target) recording, two at a time (one per core): each runs in real time.
  std::vector<std::array<Recording, studied.size()>> by_seed(std::size_t(o.seeds));
  std::vector<std::pair<int, std::size_t>> jobs;
  for (int seed = 1; seed <= o.seeds; ++seed)
    for (std::size_t t = 0; t < studied.size(); ++t) jobs.emplace_back(seed, t);
  for (std::size_t j = 0; j < jobs.size(); j += 2) {
    std::string cmd;
    std::vector<std::pair<std::size_t, std::string>> made;
    for (std::size_t k = j; k < std::min(jobs.size(), j + 2); ++k) {
      const auto [seed, t] = jobs[k];
      const std::string dir = fmt::format("{}/{}-{}", o.work, studied[t].slug, seed);
      fs::remove_all(dir);
      cmd += fmt::format(
          "'{}' record --simulate --frames {} --interval {:g} --period {:g} --no-advice --seed {} {} -o '{}' > "
          "'{}.log' 2>&1 & ",
          o.cli, o.frames, o.interval, o.period, seed, studied[t].record_args, dir, dir);
      made.emplace_back(k, dir + "/session.json");
    }
    cmd += "wait";
    if (std::system(cmd.c_str()) != 0) continue;
    for (const auto& [k, path] : made) by_seed[std::size_t(jobs[k].first - 1)][jobs[k].second] = evaluate(path);
  }

  // Per target: frames posed and partial views (medians over the recordings), calibrations made,
  // and X's error over the seeds where every target gave one (paired, so the ratios compare like
  // with like).
  std::array<std::vector<double>, studied.size()> posed, partial, rot, trans;
  std::array<int, studied.size()> recorded{}, calibrated{};
  for (const auto& seed : by_seed) {
    bool all_calibrated = true;
    for (std::size_t t = 0; t < studied.size(); ++t) {
      if (!seed[t].made) {
        all_calibrated = false;
        continue;
      }
      ++recorded[t];
      posed[t].push_back(seed[t].posed);
      partial[t].push_back(seed[t].partial);
      calibrated[t] += std::isfinite(seed[t].rot_deg) ? 1 : 0;
      all_calibrated = all_calibrated && std::isfinite(seed[t].rot_deg);
    }
    if (!all_calibrated) continue;
    for (std::size_t t = 0; t < studied.size(); ++t) {
      rot[t].push_back(seed[t].rot_deg);
      trans[t].push_back(seed[t].trans_mm);
    }
  }
  std::string& md = out.markdown;
  md += fmt::format(
      "## Coded targets larger than the view\n\n"
      "`hec record --simulate --frames {} --interval {:g} --period {:g} --no-advice --seed S` with each target: the "
      "simulated AESOP on its own path, whose views take a board of this size (about 225 x 180 mm) partly out of "
      "the image at many poses; the synthetic camera renders the target's real bitmaps, and the recorder detects "
      "and poses it as `hec detect` does. A chessboard counts only where it is whole; a coded board wherever "
      "enough of it is seen (partial views). Seeds 1-{}; the recordings run in real time, so which poses a seed "
      "captures varies a little between targets and runs. Frames: medians over the recordings. Error of X: "
      "`hec calibrate` with its defaults against the simulator's truth, RMS over the {} seeds where every target "
      "gave a calibration; the ratio's 95 % interval is a bootstrap over those seeds.\n\n"
      "| target | recordings | frames posed (of {}) | of them partial views | calibrated | X error (deg / mm) | "
      "over the chessboard's (rotation, translation) | 95 % interval (rotation; translation) |\n"
      "|---|---|---|---|---|---|---|---|\n",
      o.frames, o.interval, o.period, o.seeds, rot[0].size(), o.frames);
  for (std::size_t t = 0; t < studied.size(); ++t) {
    const auto [lo_r, hi_r] = rms_ratio_interval(rot[0], rot[t]);
    const auto [lo_t, hi_t] = rms_ratio_interval(trans[0], trans[t]);
    md += fmt::format(
        "| {} | {} | {} | {} | {} | {} / {} | {} | {} |\n", studied[t].name, recorded[t], fixed(median(posed[t]), 1),
        fixed(median(partial[t]), 1), calibrated[t], fixed(rms(rot[t]), 4), fixed(rms(trans[t]), 3),
        t == 0 ? "—"
               : fmt::format("{}, {}", fixed(rms(rot[t]) / rms(rot[0]), 2), fixed(rms(trans[t]) / rms(trans[0]), 2)),
        t == 0 || !std::isfinite(lo_r)
            ? "—"
            : fmt::format("{}-{}; {}-{}", fixed(lo_r, 2), fixed(hi_r, 2), fixed(lo_t, 2), fixed(hi_t, 2)));
  }
  for (std::size_t t = 1; t < studied.size(); ++t) {
    const std::string what = studied[t].slug == std::string("charuco") ? "ChArUco board" : "AprilGrid";
    out.targets.push_back({what + " larger than the view: posed in more frames than a whole-view chessboard on the "
                                  "same path (median over the recordings)",
                           fmt::format("{} frames; chessboard {} ({} recordings)", fixed(median(posed[t]), 1),
                                       fixed(median(posed[0]), 1), recorded[t]),
                           median(posed[t]) > median(posed[0])});
    const double ratio_r = rms(rot[t]) / rms(rot[0]), ratio_t = rms(trans[t]) / rms(trans[0]);
    out.targets.push_back({what + " larger than the view: error of X at most the whole-view chessboard's on the "
                                  "same path (RMS over seeds, rotation and translation)",
                           fmt::format("{}x, {}x ({} seeds)", fixed(ratio_r, 2), fixed(ratio_t, 2), rot[t].size()),
                           rot[t].size() >= 2 && ratio_r <= 1 && ratio_t <= 1});
  }
  return out;
}

}  // namespace hec::bench
