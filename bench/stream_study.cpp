// Stream study (see stream_study.hpp).
#include "stream_study.hpp"
#include "stats.hpp"
#include "text.hpp"
#include "support/ethz_asl.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

import hec;

namespace hec::bench {
namespace {

constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

/// The nearest stream sample within max_dt (what pairing by time stamp gives), or none.
std::optional<Pose> nearest_sample(const std::vector<StreamSample>& stream, double t, double max_dt) {
  const auto it =
      std::lower_bound(stream.begin(), stream.end(), t, [](const StreamSample& s, double v) { return s.time < v; });
  std::optional<Pose> best;
  double best_dt = max_dt;
  for (auto c = (it == stream.begin() ? it : it - 1); c != stream.end() && c <= it; ++c)
    if (std::abs(c->time - t) <= best_dt) {
      best_dt = std::abs(c->time - t);
      best = c->base_T_hand;
    }
  return best;
}

struct Prediction {
  double rotation_deg = nan_v, translation = nan_v;  ///< medians over the held-out frames
  double offset = nan_v;
  bool ok = false;
};

/// Calibrates on the training blocks and predicts the camera poses of the held-out blocks
/// (alternate blocks of 60 frames), the hand poses given by `hand_at` (a method's pairing).
template <class HandAt>
Prediction held_out(const Session& s, const std::vector<bool>& train, HandAt hand_at,
                    const std::optional<double>& estimate_offset_from) {
  Prediction p;
  std::vector<TimedFrame> timed = timed_frames(s);
  std::vector<TimedFrame> train_frames;
  for (std::size_t i = 0; i < timed.size(); ++i)
    if (train[i]) train_frames.push_back(timed[i]);
  double offset = 0;
  CalibrationResult r;
  try {
    if (estimate_offset_from) {
      r = calibrate_stream(s.robot_stream, train_frames, s.setup);
      offset = r.time_offset->seconds;
    } else {
      std::vector<Observation> obs;
      for (const auto& f : train_frames) {
        const auto H = hand_at(f.time, 0.0);
        obs.push_back({f.index, H.value_or(Pose::identity()), H ? f.camera_T_target : std::nullopt});
      }
      r = calibrate(obs, s.setup);
    }
  } catch (const CalibrationError&) {
    return p;
  }
  std::vector<double> rot, trans;
  for (std::size_t i = 0; i < timed.size(); ++i) {
    if (train[i] || !timed[i].camera_T_target) continue;
    const auto H = hand_at(timed[i].time, offset);
    if (!H) continue;
    const Pose pred = predicted_camera_T_target(*H, r.X, r.Y, s.setup);
    const Pose e = timed[i].camera_T_target->inverse() * pred;
    rot.push_back(e.q.canonical().to_axis_angle().angle / deg);
    trans.push_back(e.t.norm());
  }
  p.rotation_deg = median(rot);
  p.translation = median(trans);
  p.offset = offset;
  p.ok = !rot.empty();
  return p;
}

}  // namespace

StreamStudyResult run_stream_study(const StreamStudyOptions& o) {
  StreamStudyResult out;
  std::string& md = out.markdown;
  md += "## Unsynchronised streams: the time offset\n\n";
  md += fmt::format(
      "Simulated continuous recordings (`hec simulate --stream`: {:g} s of endoscope motion through random waypoints, "
      "robot poses at 100 Hz, images at 25 Hz, default noise), {} seeds per offset. `hec calibrate` estimates the "
      "offset "
      "(angular-speed correlation, then the offset as a 13th unknown of the joint refinement); the error of X is "
      "`100 x rotation error [deg] + translation error [mm]` against the truth, compared with calibrating at the true "
      "offset and at zero offset (the same interpolated streams).\n\n",
      o.duration, o.seeds);
  md +=
      "| true offset [ms] | offset error, median / max [ms] | RMS (error / 1 sigma) | X error: estimated / true offset "
      "(median) | X error at zero offset / true offset (median) |\n|---|---|---|---|---|\n";
  double worst = 0;
  std::vector<double> all_z, all_ratio;
  int row = 0;
  for (double offset : {-0.2, -0.1, -0.03, 0.0, 0.05, 0.1, 0.2}) {
    std::vector<double> err, z, ratio, zero_ratio;
    ++row;
    for (int seed = 1; seed <= o.seeds; ++seed) {
      StreamSimulationOptions so;
      so.seed = std::uint64_t(100 * row + seed);  // other paths and noise in every row
      so.duration = o.duration;
      so.time_offset = offset;
      const SimulatedStream sim = simulate_stream(so);
      auto x_error = [&](const CalibrationResult& r) {
        return 100 * angle_between(r.X.q, sim.hand_T_camera.q) / deg + (r.X.t - sim.hand_T_camera.t).norm();
      };
      try {
        const CalibrationResult r = calibrate_stream(sim.robot_stream, sim.frames, Setup::eye_in_hand);
        StreamOptions at_truth, at_zero;
        at_truth.time_offset = offset;
        at_zero.time_offset = 0.0;
        const CalibrationResult t = calibrate_stream(sim.robot_stream, sim.frames, Setup::eye_in_hand, {}, at_truth);
        const double e = std::abs(r.time_offset->seconds - offset);
        err.push_back(e * 1e3);
        worst = std::max(worst, e);
        if (r.time_offset->uncertainty) z.push_back((r.time_offset->seconds - offset) / *r.time_offset->uncertainty);
        ratio.push_back(x_error(r) / x_error(t));
        try {
          zero_ratio.push_back(
              x_error(calibrate_stream(sim.robot_stream, sim.frames, Setup::eye_in_hand, {}, at_zero)) / x_error(t));
        } catch (const CalibrationError&) {
          zero_ratio.push_back(std::numeric_limits<double>::infinity());
        }
      } catch (const CalibrationError& ex) {
        err.push_back(std::numeric_limits<double>::infinity());
        worst = std::numeric_limits<double>::infinity();
        fmt::print(stderr, "stream study: offset {} seed {}: {}\n", offset, seed, ex.what());
      }
    }
    all_z.insert(all_z.end(), z.begin(), z.end());
    all_ratio.insert(all_ratio.end(), ratio.begin(), ratio.end());
    md += fmt::format("| {:g} | {} / {} | {} | {} | {} |\n", offset * 1e3, fixed(median(err), 3),
                      fixed(*std::max_element(err.begin(), err.end()), 3), fixed(rms(z), 2), fixed(median(ratio), 3),
                      fixed(median(zero_ratio), 2));
  }
  out.targets.push_back({"stream: the time offset within 1 ms (every simulated recording, offsets -200..200 ms)",
                         fmt::format("worst {} ms", fixed(worst * 1e3, 3)), worst < 1e-3});
  out.targets.push_back({"stream: X within 1.1x of the error at the true offset (median)", fixed(median(all_ratio), 3),
                         median(all_ratio) <= 1.1});
  out.targets.push_back({"stream: the offset's one sigma honest (RMS of error / sigma in 0.5..2)", fixed(rms(all_z), 2),
                         rms(all_z) > 0.5 && rms(all_z) < 2});

  // ---- the ethz-asl example sets ----
  md +=
      "\nThe ethz-asl example sets (tests/data/ethz-asl, BSD 3-Clause; Furrer et al., FSR 2017), imported with "
      "`hec import csv` as a robot stream and timed camera frames. The frames are split into alternate blocks of 60 "
      "(about 2 s); X is calibrated on one half and predicts the camera poses of the other (median rotation and "
      "translation error of the held-out frames), with: the offset estimated on the training half; the same "
      "interpolation at zero offset; and pairs by nearest time stamp (within 10 ms, what `--pairing nearest` and "
      "most tools do). The ethz-asl tools report no offsets for these sets that we could compare with.\n\n";
  md +=
      "| set | frames | offset found [ms] | held-out error, estimated offset | zero offset | nearest-time pairs "
      "|\n|---|---|---|---|---|---|\n";
  int better = 0, sets = 0;
  for (const auto& set : hec::testing::ethz_asl_sets) {
    const std::string d = o.datasets + "/ethz-asl/";
    const std::string path = o.work + "/ethz-" + set.name + ".json";
    const std::string cmd = fmt::format("'{}' import csv '{}' '{}' -o '{}' --session-unit mm 2>/dev/null", o.cli,
                                        d + set.hand, d + set.camera, path);
    if (std::system(cmd.c_str()) != 0) {
      md += fmt::format("| {} | import failed | | | | |\n", set.name);
      continue;
    }
    const Session s = parse_session(slurp(path));
    std::vector<bool> train(s.frames.size());
    for (std::size_t i = 0; i < train.size(); ++i) train[i] = (i / 60) % 2 == 0;
    const double gap = default_max_gap(s.robot_stream);
    auto interpolated = [&](double t, double offset) { return interpolate_stream(s.robot_stream, t + offset, gap); };
    auto nearest = [&](double t, double) { return nearest_sample(s.robot_stream, t, 0.01); };
    const Prediction est = held_out(s, train, interpolated, 0.0);
    const Prediction zero = held_out(s, train, interpolated, std::nullopt);
    const Prediction near = held_out(s, train, nearest, std::nullopt);
    auto cell = [](const Prediction& p) {
      return p.ok ? fmt::format("{} deg, {} mm", fixed(p.rotation_deg, 3), fixed(p.translation, 2))
                  : std::string("fails");
    };
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", set.name, s.frames.size(), fixed(est.offset * 1e3, 2),
                      cell(est), cell(zero), cell(near));
    ++sets;
    if (est.ok && (!zero.ok || est.rotation_deg <= zero.rotation_deg * 1.001) &&
        (!near.ok || est.rotation_deg <= near.rotation_deg * 1.001))
      ++better;
  }
  out.targets.push_back(
      {"stream: ethz-asl sets, held-out rotation error with the estimated offset no worse than zero offset "
       "and nearest pairs",
       fmt::format("{} of {} sets", better, sets), sets > 0 && better == sets});
  md += "\n";
  return out;
}

}  // namespace hec::bench
