// The image-criterion study of hec_bench (image_study.hpp).
#include "image_study.hpp"
#include "stats.hpp"
#include "text.hpp"

#include <fmt/core.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

import hec;

#include "opencv_peers.hpp"  // (after the import: it uses hec's types)

namespace hec::bench {
namespace {

namespace fs = std::filesystem;
constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();

constexpr double deg = std::numbers::pi / 180;  ///< radians per degree

double rotation_deg(const Pose& a, const Pose& b) { return angle_between(a.q, b.q) / deg; }

/// The rows of hec in the tables, and how each calibrates: `hec image` as `hec calibrate
/// --criterion image` does (the hand corrections checked on the session's held-out frames), the
/// others with those options fixed.
constexpr const char* hec_rows[] = {"hec image", "hec image, corrections always kept", "hec pose",
                                    "hec image, hand poses exact"};
CalibrationOptions options_for(const std::string& row, const Session& s) {
  CalibrationOptions o;
  std::string why;
  if (row != "hec pose") o.image = image_criterion(s, why);
  if (o.image && row == "hec image, hand poses exact") o.image->robot_accuracy = PoseAccuracy{0, 0};  // exact
  return o;
}
CalibrationResult calibrate_row(const std::string& row, const Session& s) {
  if (row != "hec image") return calibrate_session(s, options_for(row, s));
  CalibrationRequest image;
  image.criterion.kind = CriterionRequest::Kind::image;
  return calibrate_session(s, image);
}

/// cv_solve's answer when the method failed.
bool failed(const Pose& X) { return !X.t.allFinite() || !std::isfinite(X.q.w); }

// ---- simulated recordings -------------------------------------------------------------------

/// The criteria of SimOutcome: pose; image (`--criterion image`: the hand corrections checked on
/// held-out frames); image from intrinsics off by intrinsics_error, held fixed; the same with
/// --refine-intrinsics (these two with the corrections always kept); image with the corrections
/// always kept (`--robot-accuracy estimated`).
constexpr int criteria = 5;
constexpr const char* intrinsics_error = "fx and fy 2 % high, k1 0.02 high";

/// `s` as if its camera's intrinsics were `intrinsics_error` off: the session's K and distortion,
/// and every frame's camera pose solved again from its corners with them (as `hec detect` would).
Session with_wrong_intrinsics(Session s) {
  if (!s.camera || s.camera->distortion.empty() || !s.target) return s;
  s.camera->K[0] *= 1.02;
  s.camera->K[4] *= 1.02;
  s.camera->distortion[0] += 0.02;
  const std::array<double, 9>& K = s.camera->K;
  const cv::Matx33d Kcv(K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8]);
  std::vector<cv::Point3d> object;
  for (const auto& P : target_points(*s.target)) object.emplace_back(P.x(), P.y(), P.z());
  for (SessionFrame& f : s.frames) {
    if (f.corners.size() != object.size()) continue;
    std::vector<cv::Point2d> image;
    for (const auto& c : f.corners) image.emplace_back(c[0], c[1]);
    cv::Mat rv, tv;
    if (!cv::solvePnP(object, image, Kcv, s.camera->distortion, rv, tv)) {
      f.camera_T_target.reset();
      continue;
    }
    const Eigen::Vector3d r(rv.at<double>(0), rv.at<double>(1), rv.at<double>(2)),
        t(tv.at<double>(0), tv.at<double>(1), tv.at<double>(2));
    f.camera_T_target = Pose{Quat::from_rotation_vector(r), t};
  }
  return s;
}

struct SimOutcome {
  bool ok = false;
  double rot[criteria] = {nan_v, nan_v, nan_v, nan_v, nan_v},
         trans[criteria] = {nan_v, nan_v, nan_v, nan_v, nan_v};  ///< error of X
  double z_rot[criteria] = {nan_v, nan_v, nan_v, nan_v, nan_v},
         z_trans[criteria] = {nan_v, nan_v, nan_v, nan_v, nan_v};  ///< the errors over their one sigma
  bool exact_hand = false;                                         ///< `--criterion image` took the hand poses as exact
  /// OpenCV's methods (cv_methods order) on the same frames: error of X (NaN: it failed).
  std::vector<double> cv_rot, cv_trans;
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
  const Session wrong = with_wrong_intrinsics(s);
  const auto ic_wrong = image_criterion(wrong, why);
  if (!ic_wrong) return out;
  for (int c = 0; c < criteria; ++c) {
    CalibrationOptions o;
    if (c == 4) o.image = ic;
    if (c == 2 || c == 3) o.image = ic_wrong, o.image->refine_intrinsics = c == 3;
    CalibrationRequest image;
    image.criterion.kind = CriterionRequest::Kind::image;
    try {
      const CalibrationResult r =
          c == 1 ? calibrate_session(s, image) : calibrate_session(c == 2 || c == 3 ? wrong : s, o);
      if (c >= 1 && !r.image) return out;
      if (c == 1) out.exact_hand = r.image->hand_choice && r.image->hand_choice->exact;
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
  const CvInput in = cv_input(observations(s), s.setup, metres_per_unit(s.length_unit));
  for (const auto& m : cv_methods) {
    const Pose X = cv_solve(in, m.id);
    out.cv_rot.push_back(failed(X) ? nan_v : rotation_deg(X, s.ground_truth->X));
    out.cv_trans.push_back(failed(X) ? nan_v : (X.t - s.ground_truth->X.t).norm());
  }
  out.ok = true;
  return out;
}

/// The finite values of v (NaN marks a method that failed).
std::vector<double> finite_values(const std::vector<double>& v) {
  std::vector<double> finite;
  for (double x : v)
    if (std::isfinite(x)) finite.push_back(x);
  return finite;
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

/// What the image criterion makes of a real set with corners: its fit's X and Y and the noise it
/// estimates, the robot's accuracy per axis (on the left in the base frame: its model) and the
/// corners' pixel noise.
struct NoiseModel {
  ImageCriterion criterion;  ///< the set's target points, corners and intrinsics
  Pose X, Y;
  double rotation_sigma = 0, translation_sigma = 0, pixel_sigma = 0;  ///< radians, session unit, px
};

std::optional<NoiseModel> noise_model(const Session& s) {
  std::string why;
  const auto ic = image_criterion(s, why);
  if (!ic) return std::nullopt;
  try {
    CalibrationOptions o;
    o.image = ic;
    const CalibrationResult r = calibrate_session(s, o);
    if (!r.image || !r.image->robot_accuracy_estimated) return std::nullopt;
    return NoiseModel{*ic,
                      r.X,
                      r.Y,
                      r.image->robot_accuracy.rotation_deg * deg,
                      r.image->robot_accuracy.translation,
                      r.image->pixel_sigma};
  } catch (const CalibrationError&) {
    return std::nullopt;
  }
}

/// The held-out corner error that no calibration removes: with X and Y exact, a frame's predicted
/// corners are still off by its hand pose's error and its corners' noise, both as the model has
/// them. Per frame E|r_k|^2 = trace(J_hand Sigma J_hand^T) / N + 2 sigma_px^2 over its N corners,
/// then RMS over the frames.
double held_out_floor_px(const Session& s, const NoiseModel& m) {
  const double sr = m.rotation_sigma, st = m.translation_sigma, spx = m.pixel_sigma;
  Eigen::Matrix<double, 6, 1> variance;
  variance << sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
  const ImageCriterion& ic = m.criterion;
  const CameraModel cam{ic.fx, ic.fy, ic.cx, ic.cy, ic.distortion};
  const std::vector<Eigen::Vector3d> points(ic.target_points.begin(), ic.target_points.end());
  std::vector<double> per_frame;
  for (const SessionFrame& f : s.frames) {
    if (f.corners.empty() || !f.base_T_hand) continue;
    std::vector<Eigen::Vector2d> corners;
    for (const auto& c : f.corners) corners.emplace_back(c[0], c[1]);
    std::vector<Eigen::Vector2d> res;
    std::vector<Eigen::Matrix<double, 2, 12>> J;
    std::vector<Eigen::Matrix<double, 2, 6>> J_hand;
    image_residuals(m.X, m.Y, *f.base_T_hand, corners, points, cam, s.setup, res, &J, &J_hand);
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
        const std::size_t id = held.corner_ids.empty() ? j : std::size_t(held.corner_ids[j]);
        const Eigen::Vector3d pc = C.q.rotate(ic_all->target_points[id]) + C.t;
        sq += (cam.project(pc) - Eigen::Vector2d(held.corners[j][0], held.corners[j][1])).squaredNorm();
      }
      h.px.push_back(std::sqrt(sq / double(held.corners.size())));
      h.rot.push_back(rotation_deg(C, *held.camera_T_target));
      h.trans.push_back((C.t - held.camera_T_target->t).norm() * to_mm);
    };
    // hec image, hec pose, and the image criterion with the hand poses taken as exact
    // (`--robot-accuracy exact`): the fit that trusts the robot fully.
    for (const char* row : hec_rows) {
      try {
        const CalibrationResult r = calibrate_row(row, train);
        score(row, std::pair{r.X, r.Y});
      } catch (const CalibrationError&) {
        score(row, std::nullopt);
      }
    }
    // hec auto (`--criterion auto`): the criterion that predicts the training frames' own held-out
    // frames better, chosen without the frame held out here.
    try {
      CalibrationRequest automatic;
      automatic.criterion.kind = CriterionRequest::Kind::automatic;
      const CalibrationResult r = calibrate_session(train, automatic);
      score("hec auto", std::pair{r.X, r.Y});
    } catch (const CalibrationError&) {
      score("hec auto", std::nullopt);
    }
    const std::vector<Observation> obs = observations(train);
    const CvInput in = cv_input(obs, s.setup, metres_per_unit(s.length_unit));
    for (const auto& m : cv_methods) {
      const Pose X = cv_solve(in, m.id);
      if (failed(X)) {
        score(std::string("OpenCV ") + m.name, std::nullopt);
        continue;
      }
      score(std::string("OpenCV ") + m.name, std::pair{X, mean_target(obs, s.setup, X)});
    }
  }
  return rows;
}

/// `--criterion auto` against the better of its two criteria on the same held-out frames (RMS).
StudyTarget auto_target(const std::string& set_name, const std::map<std::string, HeldOut>& rows) {
  const std::string what =
      fmt::format("--criterion auto: {}, held-out corner error at most the better of hec pose and hec image", set_name);
  const auto a = rows.find("hec auto"), p = rows.find("hec pose"), i = rows.find("hec image");
  if (a == rows.end() || p == rows.end() || i == rows.end()) return {what, "not run", false};
  const double auto_px = rms(a->second.px), better = std::min(rms(p->second.px), rms(i->second.px));
  return {what,
          fmt::format("{} px; pose {} px, image {} px", fixed(auto_px, 2), fixed(rms(p->second.px), 2),
                      fixed(rms(i->second.px), 2)),
          a->second.failed == 0 && auto_px <= better};
}

/// The rows of leave_one_out as a markdown table: RMS and median over the held-out frames.
std::string held_out_table(const std::map<std::string, HeldOut>& rows) {
  std::string md =
      "| method | corners [px] | corners, median [px] | rotation [deg] | translation [mm] | failed |\n"
      "|---|---|---|---|---|---|\n";
  for (const auto& [name, h] : rows)
    md += fmt::format("| {} | {} | {} | {} | {} | {} |\n", name, fixed(rms(h.px), 2), fixed(median(h.px), 2),
                      fixed(rms(h.rot), 3), fixed(rms(h.trans), 2), h.failed);
  return md;
}

// ---- replicas of the real sets -------------------------------------------------------------

/// A simulated copy of a real session: its hand poses, target points and intrinsics, X and Y of
/// its noise model as the truth. Each frame's corners are the truth's projections plus pixel noise,
/// its camera_T_target their PnP pose (IPPE, refined by Levenberg-Marquardt), its hand pose the
/// true one with the robot's error.
Session replica(const Session& real, const NoiseModel& m, std::mt19937& rng) {
  const ImageCriterion& ic = m.criterion;
  const CameraModel cam{ic.fx, ic.fy, ic.cx, ic.cy, ic.distortion};
  std::normal_distribution<double> unit(0, 1);
  const auto noise3 = [&](double sigma) -> Eigen::Vector3d {
    return Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * sigma;
  };
  const cv::Matx33d K(ic.fx, 0, ic.cx, 0, ic.fy, ic.cy, 0, 0, 1);
  const std::vector<double> dist(ic.distortion.begin(), ic.distortion.end());
  std::vector<cv::Point3d> object;
  for (const auto& P : ic.target_points) object.emplace_back(P.x(), P.y(), P.z());
  Session out = real;
  out.ground_truth = GroundTruth{m.X, m.Y, std::nullopt};
  for (SessionFrame& f : out.frames) {
    if (f.corners.empty() || !f.base_T_hand) continue;
    const Pose truth = *f.base_T_hand;
    const Pose C = predicted_camera_T_target(truth, m.X, m.Y, real.setup);
    std::vector<cv::Point2d> image;
    for (std::size_t k = 0; k < f.corners.size(); ++k) {
      const Eigen::Vector2d uv =
          cam.project(C.q.rotate(ic.target_points[k]) + C.t) + Eigen::Vector2d(unit(rng), unit(rng)) * m.pixel_sigma;
      f.corners[k] = {uv.x(), uv.y()};
      image.emplace_back(uv.x(), uv.y());
    }
    cv::Mat rvec, tvec;
    f.camera_T_target.reset();
    if (cv::solvePnP(object, image, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
      cv::solvePnPRefineLM(object, image, K, dist, rvec, tvec);
      cv::Mat R;
      cv::Rodrigues(rvec, R);
      Eigen::Matrix3d Re;
      Eigen::Vector3d te;
      cv::cv2eigen(R, Re);
      cv::cv2eigen(tvec, te);
      f.camera_T_target = Pose{Quat::from_matrix(Re).normalized(), te};
    }
    f.base_T_hand = Pose{(Quat::from_rotation_vector(noise3(m.rotation_sigma)) * truth.q).normalized(),
                         truth.t + noise3(m.translation_sigma)};
  }
  return out;
}

/// X from all frames of a session by every method of the tables: its error against the truth.
std::map<std::string, std::pair<double, double>> errors_of_X(const Session& s) {
  std::map<std::string, std::pair<double, double>> out;
  const Pose& truth = s.ground_truth->X;
  const auto error = [&](const Pose& X) { return std::pair{rotation_deg(X, truth), (X.t - truth.t).norm()}; };
  for (const char* row : hec_rows) {
    try {
      out[row] = error(calibrate_row(row, s).X);
    } catch (const CalibrationError&) {
      out[row] = {nan_v, nan_v};
    }
  }
  const CvInput in = cv_input(observations(s), s.setup, metres_per_unit(s.length_unit));
  for (const auto& m : cv_methods) {
    const Pose X = cv_solve(in, m.id);
    out[std::string("OpenCV ") + m.name] = failed(X) ? std::pair{nan_v, nan_v} : error(X);
  }
  return out;
}

/// Mean and half-width of its 95 % interval (normal approximation); NaNs for fewer than 2.
std::pair<double, double> mean_interval(const std::vector<double>& v) {
  if (v.size() < 2) return {nan_v, nan_v};
  return {mean(v), 1.959964 * sample_sd(v) / std::sqrt(double(v.size()))};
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
  std::string opencv_rows;      // the same recordings by OpenCV's methods
  std::string intrinsics_rows;  // the same recordings with wrong intrinsics
  std::string hand_rows;        // the hand corrections checked against always kept
  for (const bool noisy : {true, false}) {
    std::vector<double> r[criteria], t[criteria], zr[criteria], zt[criteria];
    std::vector<std::vector<double>> cr(cv_methods.size()), ct(cv_methods.size());
    int made = 0, exact_hands = 0;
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
        exact_hands += so.exact_hand ? 1 : 0;
        for (int c = 0; c < criteria; ++c) {
          r[c].push_back(so.rot[c]);
          t[c].push_back(so.trans[c]);
          zr[c].push_back(so.z_rot[c]);
          zt[c].push_back(so.z_trans[c]);
        }
        for (std::size_t m = 0; m < cv_methods.size(); ++m) {
          cr[m].push_back(so.cv_rot[m]);
          ct[m].push_back(so.cv_trans[m]);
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
    const std::string noise = noisy ? "0.005 deg / 0.02 mm per joint" : "none";
    const double kept_r = rms(r[1]) / rms(r[4]), kept_t = rms(t[1]) / rms(t[4]);
    hand_rows +=
        fmt::format("| {} | {} / {} | {} / {} | {}, {} | {} of {} |\n", noise, fixed(rms(r[1]), 4), fixed(rms(t[1]), 3),
                    fixed(rms(r[4]), 4), fixed(rms(t[4]), 3), fixed(kept_r, 2), fixed(kept_t, 2), exact_hands, made);
    out.targets.push_back({"image criterion: simulated recordings " + std::string(noisy ? "with" : "without") +
                               " robot noise, the hand corrections' held-out check costs no accuracy: X's error at "
                               "most 1.05x that with the corrections always kept (RMS; rotation, translation)",
                           fmt::format("{}x, {}x (exact hand poses taken in {} of {})", fixed(kept_r, 2),
                                       fixed(kept_t, 2), exact_hands, made),
                           kept_r <= 1.05 && kept_t <= 1.05});
    const double refined_r = rms(r[3]) / rms(r[1]), refined_t = rms(t[3]) / rms(t[1]);
    intrinsics_rows += fmt::format("| {} | {} / {} | {} / {} | {} / {} | {}, {} | {}, {} |\n", noise,
                                   fixed(rms(r[1]), 4), fixed(rms(t[1]), 3), fixed(rms(r[2]), 3), fixed(rms(t[2]), 2),
                                   fixed(rms(r[3]), 4), fixed(rms(t[3]), 3), fixed(refined_r, 2), fixed(refined_t, 2),
                                   fixed(rms(zr[3]), 2), fixed(rms(zt[3]), 2));
    out.targets.push_back({"--refine-intrinsics from intrinsics " + std::string(intrinsics_error) +
                               ", simulated recordings " + (noisy ? "with" : "without") +
                               " robot noise: its one sigma honest (RMS of error / sigma in 0.7..1.4; rotation, "
                               "translation)",
                           fmt::format("{}, {}", fixed(rms(zr[3]), 2), fixed(rms(zt[3]), 2)),
                           rms(zr[3]) >= 0.7 && rms(zr[3]) <= 1.4 && rms(zt[3]) >= 0.7 && rms(zt[3]) <= 1.4});
    out.targets.push_back({"--refine-intrinsics from intrinsics " + std::string(intrinsics_error) +
                               ", simulated recordings " + (noisy ? "with" : "without") +
                               " robot noise: X's error at most 2x that with the true intrinsics (RMS; rotation, "
                               "translation)",
                           fmt::format("{}x, {}x", fixed(refined_r, 2), fixed(refined_t, 2)),
                           refined_r <= 2 && refined_t <= 2});
    opencv_rows += fmt::format("| {} | {} / {} | {} / {} |", noisy ? "0.005 deg / 0.02 mm per joint" : "none",
                               fixed(rms(r[1]), 4), fixed(rms(t[1]), 3), fixed(rms(r[0]), 4), fixed(rms(t[0]), 3));
    for (std::size_t m = 0; m < cv_methods.size(); ++m) {
      const std::vector<double> solved = finite_values(cr[m]);
      const std::size_t failed = cr[m].size() - solved.size();
      opencv_rows += fmt::format(" {} / {}{} |", fixed(rms(solved), 4), fixed(rms(finite_values(ct[m])), 3),
                                 failed ? fmt::format(" ({} failed)", failed) : "");
    }
    opencv_rows += "\n";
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

  md +=
      "\nThe same recordings by OpenCV's methods (`cv::calibrateHandEye` on the frames' PnP poses): error of X, "
      "RMS over the recordings (deg / mm).\n\n| robot noise | hec image | hec pose |";
  std::string separator = "|---|---|---|";
  for (const auto& m : cv_methods) {
    md += fmt::format(" OpenCV {} |", m.name);
    separator += "---|";
  }
  md += "\n" + separator + "\n" + opencv_rows;
  md += fmt::format(
      "\nThe same recordings with the session's intrinsics wrong ({}; the frames' camera poses solved again "
      "with them), calibrated with `--criterion image` with the intrinsics held fixed and with "
      "`--refine-intrinsics` (the robot's accuracy estimated after a first fit of the intrinsics): error of X, RMS "
      "over the recordings, the refined X's error over that with the true intrinsics, and z of the refined X.\n\n"
      "| robot noise | true intrinsics (deg / mm) | wrong, held fixed (deg / mm) | wrong, refined (deg / mm) | "
      "refined / true (rotation, translation) | z refined (rot, trans) |\n|---|---|---|---|---|---|\n",
      intrinsics_error);
  md += intrinsics_rows;
  md +=
      "\nThe image criterion's hand corrections (the same recordings, true intrinsics): `--criterion image` keeps "
      "them unless exact hand poses predict the session's frames left out better by a sign test at 5 % "
      "(docs/cli.md); `--robot-accuracy estimated` always keeps them. Error of X, RMS over the recordings.\n\n"
      "| robot noise | checked, the default (deg / mm) | always kept (deg / mm) | ratio (rotation, translation) | "
      "exact hand poses taken |\n|---|---|---|---|---|\n";
  md += hand_rows;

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
  struct RealSet {
    std::string name;
    Session session;
    std::optional<NoiseModel> model;
  };
  std::vector<RealSet> real_sets;  // (for the copies)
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
    const auto model = noise_model(session);
    real_sets.push_back({set.name, session, model});
    const auto rows = leave_one_out(session);
    const double floor_px = model ? held_out_floor_px(session, *model) : nan_v;
    md += held_out_table(rows);
    std::string best_other;
    double best_other_px = std::numeric_limits<double>::infinity();
    for (const auto& [name, h] : rows) {
      if (name.starts_with("hec image") || name == "hec auto") continue;  // (its variants are not other methods)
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
      const double sd = sample_sd(d);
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
    out.targets.push_back(auto_target(set.name, rows));
  }

  // ---- real sets of 15 frames and more ----
  md +=
      "## Image criterion: the ROS-Industrial sets, leave one frame out\n\n"
      "tests/data/ros-industrial-charuco (16 frames, a ChArUco board on the wrist seen by a fixed camera, partial "
      "views) and ros-industrial-circle-grid (15 frames, a camera on the wrist, nominal intrinsics), detected by "
      "`hec detect`. Each frame in turn is held out of the whole calibration (the held-out choices of `hec image` "
      "and `hec auto` are made on the others) and predicted as above.\n\n";
  const std::pair<const char*, const char*> ros_sets[] = {{"ROS-Industrial ChArUco, eye-to-hand", "charuco"},
                                                          {"ROS-Industrial circle grid, eye-in-hand", "circle-grid"}};
  for (const auto& [name, folder] : ros_sets) {
    const std::string detected = fmt::format("{}/ros-industrial-{}-det.json", o.work, folder);
    const std::string cmd = fmt::format("'{}' detect '{}/ros-industrial-{}/session.json' -o '{}' > /dev/null 2>&1",
                                        o.cli, o.datasets, folder, detected);
    md += fmt::format("### {}\n\n", name);
    const std::string target =
        fmt::format("image criterion: {}, held-out corner error at most the pose criterion's", name);
    if (std::system(cmd.c_str()) != 0) {
      md += "detection failed\n\n";
      out.targets.push_back({target, "not run", false});
      continue;
    }
    const auto rows = leave_one_out(parse_session(slurp(detected)));
    md += held_out_table(rows) + "\n";
    const auto i = rows.find("hec image"), p = rows.find("hec pose"),
               k = rows.find("hec image, corrections always kept");
    if (i == rows.end() || p == rows.end() || k == rows.end()) {
      out.targets.push_back({target, "not run", false});
      continue;
    }
    out.targets.push_back(
        {target,
         fmt::format("{} px against {} px (RMS; {} px with the corrections always kept)", fixed(rms(i->second.px), 2),
                     fixed(rms(p->second.px), 2), fixed(rms(k->second.px), 2)),
         i->second.failed == 0 && rms(i->second.px) <= rms(p->second.px)});
    out.targets.push_back(auto_target(name, rows));
  }

  // ---- replicas of the real sets ----
  md += fmt::format(
      "## Image criterion: replicas of the real sets\n\n"
      "Eight held-out frames cannot rank the methods (above). Each real set is therefore copied {} times: the "
      "same hand poses, target points, intrinsics and frames, with X, Y, the robot's accuracy and the corners' "
      "noise as the image criterion estimates them on the real frames. A copy's corners are the truth's "
      "projections plus that pixel noise, its camera_T_target their PnP pose (IPPE refined by "
      "Levenberg-Marquardt), its hand poses the true ones with the robot's error drawn per axis on the left in "
      "the base frame. That is the image criterion's own noise model: where a real robot's error has another "
      "form, the copies favour it. Each copy is evaluated like the real set (leave one frame out, the held-out "
      "corners), and X from all its frames is compared with its truth.\n\n",
      o.replicas);
  for (std::size_t set_index = 0; set_index < real_sets.size(); ++set_index) {
    const auto& [name, session, model] = real_sets[set_index];
    md += fmt::format("### {}\n\n", name);
    const std::string target_name = fmt::format(
        "image criterion: {} copies of {}, held-out corner error lowest of all methods, by more than the "
        "95 % interval of the difference",
        o.replicas, name);
    if (!model) {
      md += "no image-criterion fit of the real set: not run\n\n";
      out.targets.push_back({target_name, "not run", false});
      continue;
    }
    const double to_mm = metres_per_unit(session.length_unit) * 1000;
    md += fmt::format("Drawn with the robot's accuracy {} deg and {} mm per axis, corner noise {} px.\n\n",
                      fixed(model->rotation_sigma / deg, 3), fixed(model->translation_sigma * to_mm, 2),
                      fixed(model->pixel_sigma, 3));
    std::mt19937 rng(unsigned(1000 + set_index));
    std::map<std::string, std::vector<double>> px, xr, xt;  // per copy
    for (int copy = 0; copy < o.replicas; ++copy) {
      const Session c = replica(session, *model, rng);
      for (const auto& [row, h] : leave_one_out(c)) px[row].push_back(h.failed ? nan_v : rms(h.px));
      for (const auto& [row, e] : errors_of_X(c)) {
        xr[row].push_back(e.first);
        xt[row].push_back(e.second * to_mm);
      }
    }
    const std::vector<double>& mine = px["hec image"];
    std::string best_other;
    double best_other_px = std::numeric_limits<double>::infinity();
    md +=
        "| method | held-out corners [px], mean over copies | hec image lower in | error of X from all frames, "
        "RMS over copies (deg / mm) | failed |\n|---|---|---|---|---|\n";
    for (const auto& [row, v] : px) {
      const std::vector<double> scored = finite_values(v);
      const double m = mean(scored);
      const std::size_t failed = v.size() - scored.size();
      int lower = 0, both = 0;
      for (std::size_t k = 0; k < v.size() && k < mine.size(); ++k)
        if (std::isfinite(v[k]) && std::isfinite(mine[k])) {
          ++both;
          lower += mine[k] < v[k];
        }
      md += fmt::format("| {} | {} | {} | {} / {} | {} |\n", row, fixed(m, 2),
                        row == "hec image" ? "—" : fmt::format("{} of {}", lower, both),
                        fixed(rms(finite_values(xr[row])), 3), fixed(rms(finite_values(xt[row])), 2), failed);
      if (!row.starts_with("hec image") && row != "hec auto" && failed == 0 && m < best_other_px) {
        best_other_px = m;
        best_other = row;
      }
    }
    const double mine_px = mean(finite_values(mine));
    double dm = nan_v, half = nan_v;
    if (!best_other.empty()) {
      std::vector<double> d;
      const std::vector<double>& other = px[best_other];
      for (std::size_t k = 0; k < mine.size() && k < other.size(); ++k)
        if (std::isfinite(mine[k]) && std::isfinite(other[k])) d.push_back(mine[k] - other[k]);
      std::tie(dm, half) = mean_interval(d);
      md += fmt::format("\nCopy by copy, hec image against {}: mean difference {} px, 95 % interval {} to {} px.\n\n",
                        best_other, fixed(dm, 3), fixed(dm - half, 3), fixed(dm + half, 3));
    }
    // Lowest, and by more than the copies' scatter: the paired difference's interval below zero.
    out.targets.push_back(
        {target_name,
         fmt::format("{} px; next {} {} px; difference {} px (95 % interval {} to {})", fixed(mine_px, 2), best_other,
                     fixed(best_other_px, 2), fixed(dm, 3), fixed(dm - half, 3), fixed(dm + half, 3)),
         std::isfinite(dm) && dm + half < 0});
    const double auto_px = mean(finite_values(px["hec auto"])), pose_px = mean(finite_values(px["hec pose"]));
    out.targets.push_back(
        {fmt::format("--criterion auto: {} copies of {}, held-out corner error (mean over copies) at most the better "
                     "of hec pose and hec image",
                     o.replicas, name),
         fmt::format("{} px; pose {} px, image {} px", fixed(auto_px, 3), fixed(pose_px, 3), fixed(mine_px, 3)),
         auto_px <= std::min(pose_px, mine_px)});
  }
  return out;
}

}  // namespace hec::bench
