// The image-criterion study of hec_bench (image_study.hpp).
#include "image_study.hpp"
#include "stats.hpp"

#include <fmt/core.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

import hec;

#include "opencv_peers.hpp"  // (after the import: it uses hec's types)

namespace hec::bench {
namespace {

namespace fs = std::filesystem;
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string fixed(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "—"; }

double rotation_deg(const Pose& a, const Pose& b) { return angle_between(a.q, b.q) * 180 / 3.14159265358979323846; }

// ---- simulated recordings -------------------------------------------------------------------

struct SimOutcome {
  bool ok = false;
  double rot[2] = {nan_v, nan_v}, trans[2] = {nan_v, nan_v};      ///< pose, image criterion: error of X
  double z_rot[2] = {nan_v, nan_v}, z_trans[2] = {nan_v, nan_v};  ///< the errors over their one sigma
};

/// Both criteria on one recording, against the simulator's truth.
SimOutcome criteria_on(const std::string& session_path) {
  SimOutcome out;
  Session s;
  try {
    s = parse_session(slurp(session_path));
  } catch (const SessionError&) {
    return out;
  }
  if (!s.ground_truth) return out;
  std::string why;
  const auto ic = image_criterion(s, why);
  if (!ic) return out;
  for (int c = 0; c < 2; ++c) {
    CalibrationOptions o;
    if (c == 1) o.image = ic;
    try {
      const CalibrationResult r = calibrate_session(s, o);
      if (c == 1 && !r.image) return out;
      out.rot[c] = rotation_deg(r.X, s.ground_truth->X);
      out.trans[c] = (r.X.t - s.ground_truth->X.t).norm();
      if (r.uncertainty) {
        out.z_rot[c] = out.rot[c] / r.uncertainty->rotation_deg;
        out.z_trans[c] = out.trans[c] / r.uncertainty->translation;
      }
    } catch (const CalibrationError&) {
      return out;
    }
  }
  out.ok = true;
  return out;
}

// ---- real images, leave one frame out --------------------------------------------------------

/// Y from X: the mean of each frame's target pose (hec.model).
Pose mean_target(const std::vector<Observation>& frames, Setup setup, const Pose& X) {
  std::vector<Pose> targets;
  for (const auto& f : frames)
    if (f.camera_T_target) targets.push_back(target_from_frame(f, X, setup));
  return mean_pose(targets);
}

struct HeldOut {
  std::vector<double> px, rot, trans;  ///< per held-out frame: corners RMS [px], pose [deg, mm]
  int failed = 0;
};

/// The held-out corner error that no calibration removes: with X and Y exact, a frame's predicted
/// corners are still off by its hand pose's error and its corners' noise. Both as the image
/// criterion estimates them on all frames (the robot's accuracy from the corners, per axis);
/// per frame E|r_k|^2 = trace(J_hand Sigma J_hand^T) / N + 2 sigma_px^2 over its N corners, then
/// RMS over the frames. NaN when the fit or the estimate is missing.
double held_out_floor_px(const Session& s) {
  std::string why;
  const auto ic = image_criterion(s, why);
  if (!ic) return nan_v;
  CalibrationResult r;
  try {
    CalibrationOptions o;
    o.image = ic;
    r = calibrate_session(s, o);
  } catch (const CalibrationError&) {
    return nan_v;
  }
  if (!r.image || !r.image->robot_accuracy_estimated) return nan_v;
  const double sr = r.image->robot_accuracy.rotation_deg * 3.14159265358979323846 / 180,
               st = r.image->robot_accuracy.translation, spx = r.image->pixel_sigma;
  Eigen::Matrix<double, 6, 1> variance;
  variance << sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
  const CameraModel cam{ic->fx, ic->fy, ic->cx, ic->cy, ic->distortion};
  const std::vector<Eigen::Vector3d> points(ic->target_points.begin(), ic->target_points.end());
  std::vector<double> per_frame;
  for (const SessionFrame& f : s.frames) {
    if (f.corners.empty() || !f.base_T_hand) continue;
    std::vector<Eigen::Vector2d> corners;
    for (const auto& c : f.corners) corners.emplace_back(c[0], c[1]);
    std::vector<Eigen::Vector2d> res;
    std::vector<Eigen::Matrix<double, 2, 12>> J;
    std::vector<Eigen::Matrix<double, 2, 6>> J_hand;
    image_residuals(r.X, r.Y, *f.base_T_hand, corners, points, cam, s.setup, res, &J, &J_hand);
    double sum = 0;
    for (const auto& Jk : J_hand)
      for (int row = 0; row < 2; ++row) sum += (Jk.row(row).transpose().array().square() * variance.array()).sum();
    per_frame.push_back(std::sqrt(sum / double(corners.size()) + 2 * spx * spx));
  }
  return rms(per_frame);
}

/// Leave-one-frame-out on a session with corners: each frame predicted from X and Y of the
/// others, by each method. Rows: "hec image", "hec pose", "OpenCV <method>".
std::map<std::string, HeldOut> leave_one_out(const Session& s) {
  std::map<std::string, HeldOut> rows;
  std::string why;
  const auto ic_all = image_criterion(s, why);
  if (!ic_all) return rows;
  const CameraModel cam{ic_all->fx, ic_all->fy, ic_all->cx, ic_all->cy, ic_all->distortion};
  const double to_mm = metres_per_unit(s.length_unit) * 1000;
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    const SessionFrame& held = s.frames[k];
    if (!held.camera_T_target || held.corners.empty() || !held.base_T_hand) continue;
    Session train = s;
    train.frames.erase(train.frames.begin() + std::ptrdiff_t(k));
    auto score = [&](const std::string& row, const std::optional<std::pair<Pose, Pose>>& XY) {
      HeldOut& h = rows[row];
      if (!XY) {
        ++h.failed;
        return;
      }
      const auto& [X, Y] = *XY;
      const Pose C = predicted_camera_T_target(*held.base_T_hand, X, Y, s.setup);
      double sq = 0;
      for (std::size_t j = 0; j < held.corners.size(); ++j) {
        const Eigen::Vector3d pc = C.q.rotate(ic_all->target_points[j]) + C.t;
        sq += (cam.project(pc) - Eigen::Vector2d(held.corners[j][0], held.corners[j][1])).squaredNorm();
      }
      h.px.push_back(std::sqrt(sq / double(held.corners.size())));
      h.rot.push_back(rotation_deg(C, *held.camera_T_target));
      h.trans.push_back((C.t - held.camera_T_target->t).norm() * to_mm);
    };
    // hec image, hec pose, and the image criterion with the hand poses taken as exact
    // (`--robot-accuracy exact`): the fit that trusts the robot fully.
    for (const char* row : {"hec image", "hec pose", "hec image, hand poses exact"}) {
      CalibrationOptions o;
      if (row != std::string("hec pose")) o.image = image_criterion(train, why);
      if (row == std::string("hec image, hand poses exact")) o.image->robot_accuracy = PoseAccuracy{0, 0};
      try {
        const CalibrationResult r = calibrate_session(train, o);
        score(row, std::pair{r.X, r.Y});
      } catch (const CalibrationError&) {
        score(row, std::nullopt);
      }
    }
    const std::vector<Observation> obs = observations(train);
    const CvInput in = cv_input(obs, s.setup, metres_per_unit(s.length_unit));
    for (const auto& m : cv_methods) {
      const Pose X = cv_solve(in, m.id);
      if (!X.t.allFinite() || !std::isfinite(X.q.w)) {
        score(std::string("OpenCV ") + m.name, std::nullopt);
        continue;
      }
      score(std::string("OpenCV ") + m.name, std::pair{X, mean_target(obs, s.setup, X)});
    }
  }
  return rows;
}

}  // namespace

ImageStudyResult run_image_study(const ImageStudyOptions& o) {
  ImageStudyResult out;
  std::string& md = out.markdown;
  fs::create_directories(o.work);

  // ---- simulated recordings ----
  md += fmt::format(
      "## Image criterion: simulated recordings\n\n"
      "`hec record --simulate --frames {} --interval {:g} --period {:g} --spike-fraction 0`: the simulated AESOP "
      "on its own path, the synthetic camera (640 x 480, f = 260 px, distortion k1 = -0.12) rendering a 9 x 6 "
      "chessboard, corners detected and the pose solved by OpenCV as `hec detect` does. With robot noise: the "
      "simulator's default joint reading noise (0.005 deg on joints 2-7, 0.02 mm on joint 1); without: both 0. "
      "Each recording is calibrated with `--criterion pose` and `--criterion image` (the robot's accuracy "
      "estimated from the corners). Error of X against the simulator's truth, RMS over {} seeds; z: RMS of the "
      "error over the reported one sigma. The recordings run in real time, so which poses a seed captures "
      "varies from run to run; the 95 % interval of each ratio is a bootstrap over the recordings.\n\n"
      "| robot noise | recordings | pose criterion (deg / mm) | image criterion (deg / mm) | ratio (rotation, "
      "translation) | 95 % interval (rotation; translation) | z pose (rot, trans) | z image (rot, trans) |\n"
      "|---|---|---|---|---|---|---|---|\n",
      o.frames, o.interval, o.period, o.seeds);
  for (const bool noisy : {true, false}) {
    std::vector<double> r[2], t[2], zr[2], zt[2];
    int made = 0;
    for (int seed = 1; seed <= o.seeds; seed += 2) {
      // Two recordings at a time (one per core): each runs in real time.
      std::string cmd;
      std::vector<std::string> paths;
      for (int k = seed; k < seed + 2 && k <= o.seeds; ++k) {
        const std::string dir = fmt::format("{}/rec-{}-{}", o.work, noisy ? "noisy" : "exact", k);
        fs::remove_all(dir);
        cmd += fmt::format(
            "'{}' record --simulate --frames {} --interval {:g} --period {:g} --spike-fraction 0 --seed {} {} -o '{}' "
            "> '{}.log' 2>&1 & ",
            o.cli, o.frames, o.interval, o.period, k, noisy ? "" : "--joint-noise-deg 0 --joint-noise-mm 0", dir, dir);
        paths.push_back(dir + "/session.json");
      }
      cmd += "wait";
      if (std::system(cmd.c_str()) != 0) continue;
      for (const auto& p : paths) {
        const SimOutcome so = criteria_on(p);
        if (!so.ok) continue;
        ++made;
        for (int c = 0; c < 2; ++c) {
          r[c].push_back(so.rot[c]);
          t[c].push_back(so.trans[c]);
          zr[c].push_back(so.z_rot[c]);
          zt[c].push_back(so.z_trans[c]);
        }
      }
    }
    const double ratio_r = rms(r[1]) / rms(r[0]), ratio_t = rms(t[1]) / rms(t[0]);
    const auto [lo_r, hi_r] = rms_ratio_interval(r[0], r[1]);
    const auto [lo_t, hi_t] = rms_ratio_interval(t[0], t[1]);
    md += fmt::format("| {} | {} | {} / {} | {} / {} | {}, {} | {}-{}; {}-{} | {}, {} | {}, {} |\n",
                      noisy ? "0.005 deg / 0.02 mm per joint" : "none", made, fixed(rms(r[0]), 4), fixed(rms(t[0]), 3),
                      fixed(rms(r[1]), 4), fixed(rms(t[1]), 3), fixed(ratio_r, 2), fixed(ratio_t, 2), fixed(lo_r, 2),
                      fixed(hi_r, 2), fixed(lo_t, 2), fixed(hi_t, 2), fixed(rms(zr[0]), 2), fixed(rms(zt[0]), 2),
                      fixed(rms(zr[1]), 2), fixed(rms(zt[1]), 2));
    const std::string which = noisy ? "with robot noise" : "without robot noise";
    out.targets.push_back(
        {"image criterion: simulated recordings " + which +
             ", X's error at most 0.8x the pose "
             "criterion's (RMS over seeds; rotation, translation)",
         fmt::format("{}x, {}x ({} recordings; 95 % interval {}-{}, {}-{})", fixed(ratio_r, 2), fixed(ratio_t, 2), made,
                     fixed(lo_r, 2), fixed(hi_r, 2), fixed(lo_t, 2), fixed(hi_t, 2)),
         made >= o.seeds / 2 && ratio_r <= 0.8 && ratio_t <= 0.8});
    const double z1 = rms(zr[1]), z2 = rms(zt[1]);
    out.targets.push_back({"image criterion: simulated recordings " + which +
                               ", its one sigma honest (RMS of error / sigma in 0.5..2; rotation, translation)",
                           fmt::format("{}, {}", fixed(z1, 2), fixed(z2, 2)),
                           z1 > 0.5 && z1 < 2 && z2 > 0.5 && z2 < 2});
  }

  // ---- real images ----
  md +=
      "\n## Image criterion: real images, leave one frame out\n\n"
      "The ViSP Franka sets in tests/data (8 images each; `hec import visp` + `hec detect`): the chessboard "
      "eye-in-hand and the AprilTag eye-to-hand set. Each frame in turn is held out; X and Y come from the other 7 "
      "(for OpenCV's methods, which give X only, Y is the mean over those frames) and predict the held-out frame's "
      "camera pose. Errors of the prediction, RMS over the 8 held-out frames: the reprojection of its detected "
      "corners (px, the session's intrinsics) and the difference to its PnP pose.\n\n";
  struct RealImages {
    const char* name;
    const char* folder;
    const char* setup;
  };
  const RealImages sets[] = {{"ViSP Franka chessboard, eye-in-hand", "visp-franka-eye-in-hand", "eye-in-hand"},
                             {"ViSP Franka AprilTag, eye-to-hand", "visp-franka-eye-to-hand", "eye-to-hand"}};
  for (const auto& set : sets) {
    const std::string imported = o.work + "/" + set.folder + ".json",
                      detected = o.work + "/" + set.folder + "-det.json";
    const std::string cmd = fmt::format(
        "'{}' import visp '{}/{}' --setup {} -o '{}' > /dev/null 2>&1 && '{}' detect '{}' -o '{}' > /dev/null "
        "2>&1",
        o.cli, o.datasets, set.folder, set.setup, imported, o.cli, imported, detected);
    md += fmt::format("### {}\n\n", set.name);
    if (std::system(cmd.c_str()) != 0) {
      md += "import or detection failed\n\n";
      out.targets.push_back(
          {fmt::format("image criterion: {}, held-out corner error lowest", set.name), "not run", false});
      continue;
    }
    const Session session = parse_session(slurp(detected));
    const auto rows = leave_one_out(session);
    const double floor_px = held_out_floor_px(session);
    md += "| method | corners [px] | rotation [deg] | translation [mm] | failed |\n|---|---|---|---|---|\n";
    std::string best_other;
    double best_other_px = std::numeric_limits<double>::infinity();
    for (const auto& [name, h] : rows) {
      md += fmt::format("| {} | {} | {} | {} | {} |\n", name, fixed(rms(h.px), 2), fixed(rms(h.rot), 3),
                        fixed(rms(h.trans), 2), h.failed);
      if (name.starts_with("hec image")) continue;  // (its variant is not another method)
      if (h.failed == 0 && rms(h.px) < best_other_px) {
        best_other_px = rms(h.px);
        best_other = name;
      }
    }
    md += "\n";
    if (std::isfinite(floor_px))
      md += fmt::format(
          "With X and Y exact, the held-out corners would still be off by about {} px (RMS): the robot's pose "
          "error and the corners' noise alone, as the image criterion estimates them from all 8 frames.\n\n",
          fixed(floor_px, 2));
    const auto it = rows.find("hec image");
    const double mine = it == rows.end() ? nan_v : rms(it->second.px);
    if (it != rows.end() && !best_other.empty() && it->second.failed == 0 &&
        it->second.px.size() == rows.at(best_other).px.size()) {
      // Frame by frame against the best other method: is the difference more than the frames' scatter?
      const std::vector<double>&a = it->second.px, &b = rows.at(best_other).px;
      std::vector<double> d(a.size());
      int lower = 0;
      for (std::size_t k = 0; k < a.size(); ++k) {
        d[k] = a[k] - b[k];
        lower += d[k] < 0;
      }
      double var = 0;
      for (double x : d) var += (x - mean(d)) * (x - mean(d));
      const double sd = d.size() > 1 ? std::sqrt(var / double(d.size() - 1)) : nan_v;
      // Frames a paired test would need to tell a mean difference of this size at p < 0.05 with
      // 80 % power: ((1.96 + 0.84) sd / mean)^2.
      const double needed = std::ceil(std::pow((1.959964 + 0.841621) * sd / std::abs(mean(d)), 2));
      md += fmt::format(
          "Frame by frame, hec image against {}: lower on {} of {} held-out frames, mean difference {} px "
          "(standard deviation {} px); exact sign-flip test of a zero mean difference, p = {}. A difference of "
          "this size would take about {} held-out frames to detect (p < 0.05, 80 % power).\n\n",
          best_other, lower, d.size(), fixed(mean(d), 2), fixed(sd, 2), fixed(sign_flip_p(d), 3), fixed(needed, 0));
    }
    out.targets.push_back({fmt::format("image criterion: {}, held-out corner error lowest of all methods", set.name),
                           fmt::format("{} px; next {} {} px", fixed(mine, 2), best_other, fixed(best_other_px, 2)),
                           std::isfinite(mine) && mine <= best_other_px});
  }
  return out;
}

}  // namespace hec::bench
