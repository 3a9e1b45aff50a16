// hec.remount: the camera re-mounted before every operation (Schmidt, Vogt & Niemann 2003,
// section 1: the endoscope's camera head is sterilised and mounted anew each time). Two
// questions a stored calibration must answer before surgery starts:
// - is it still valid? check_calibration tests a few new frames against it: the target may
//   have moved (its pose is estimated again), spike frames are left out one by one, and the
//   change of X the new frames show is tested against the noise the stored calibration measured;
// - how accurate is it where the instrument works? point_uncertainty carries the covariance of X
//   to a point in the camera frame (the endoscope's working distance, a gripper's tool point).
module;
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>
#include <Eigen/Core>
#include <Eigen/LU>
export module hec.remount;

export import hec.calibrate;
import hec.model;
import hec.stats;
import hec.linalg;

export namespace hec {

/// A calibration as a stored result gives it: X, its covariance and the noise its frames showed,
/// lengths in `length_unit`.
struct StoredCalibration {
  Setup setup = Setup::eye_in_hand;
  Pose X;
  Eigen::Matrix<double, 6, 6> X_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  FrameNoise noise;
  std::string length_unit = "mm";
  /// What an older result lacked and was derived (empty: X_covariance and frame_noise given).
  std::string derived;
};

struct CheckOptions {
  double alpha = 0.05;  ///< the test's false-alarm rate
  /// A frame is a spike when the others predict it this unlikely (per frame, Bonferroni over
  /// the frames).
  double spike_alpha = 1e-6;
  std::vector<Vector3<double>> points;  ///< working points, camera frame
  /// The plain test only: the frames' residuals with the stored X (chi-square, 6n - 6), for
  /// comparisons (hec_bench's check study).
  bool residuals_only = false;
};

/// The answer of check_calibration.
struct CheckResult {
  bool consistent = true;
  double p_value = 1;
  /// The test: "change" (the change of X the new frames show against its covariance, over the
  /// new frames' residual variance: F with (6, 6n - 12) degrees of freedom) or "residuals" (the
  /// frames do not determine X on their own: their residuals with the stored X, chi-square with
  /// 6n - 6).
  std::string test = "change";
  double statistic = 0;
  int degrees_of_freedom = 6;  ///< the F test's second (6n - 12), or the chi-square's
  /// How far X seems to have moved: the new frames' own estimate against the stored one, with the
  /// 1 sigma of that difference (RMS lengths; empty sigmas for the residual test).
  struct Change {
    double rotation_deg = 0, translation = 0;
    std::optional<double> rotation_sigma_deg, translation_sigma;
    Vector3<double> rotation_vector = Vector3<double>::Zero();  ///< radians, X's parent frame
    Vector3<double> translation_vector = Vector3<double>::Zero();
  } change;
  std::optional<Pose> X_new;  ///< the new frames' own estimate (with the "change" test)
  std::optional<Eigen::Matrix<double, 6, 6>> X_new_covariance;  ///< its covariance (as X_covariance)
  Pose Y;                                                       ///< the target's pose now, given the stored X
  /// sqrt(cost / dof) of the new frames' own fit: about 1 when their noise is the stored one.
  std::optional<double> noise_ratio;
  std::vector<int> frames_used, frames_rejected, frames_skipped;
  /// At each working point: the stored X's accuracy there, and how far the point seems to have
  /// moved (the change of X carried to it) with its 1 sigma.
  struct Point {
    PointUncertainty stored;
    double change = 0;
    std::optional<double> change_sigma;
  };
  std::vector<Point> points;
};

namespace detail_remount {
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat12 = Eigen::Matrix<double, 12, 12>;

std::vector<Observation> subset(std::span<const Observation> frames, const std::vector<std::size_t>& keep) {
  std::vector<Observation> out;
  for (auto k : keep) out.push_back(frames[k]);
  return out;
}

/// Y given X, from Y: Gauss-Newton on the frames' whitened residuals.
Pose fit_target(const Pose& X, Pose Y, std::span<const Observation> frames, Setup setup,
                const std::vector<Eigen::Matrix<double, 6, 6>>& W) {
  const JointWeights unit{1, 1, {}};
  for (int it = 0; it < 20; ++it) {
    Mat6 H = Mat6::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto rj = joint_residual_with_jacobian(X, Y, frames[i], setup, unit, &W[i]);
      const Eigen::Matrix<double, 6, 6> Jy = rj.J.rightCols<6>();
      H += Jy.transpose() * Jy;
      g += Jy.transpose() * rj.residual;
    }
    const Eigen::Matrix<double, 6, 1> step = -H.ldlt().solve(g);
    if (!step.allFinite()) break;
    Y = perturb_left(Y, step);
    if (step.norm() < 1e-12) break;
  }
  return Y;
}

double whitened_cost(const Pose& X, const Pose& Y, std::span<const Observation> frames, Setup setup,
                     const std::vector<Eigen::Matrix<double, 6, 6>>& W) {
  const JointWeights unit{1, 1, {}};
  double c = 0;
  for (std::size_t i = 0; i < frames.size(); ++i)
    c += joint_residual_with_jacobian(X, Y, frames[i], setup, unit, &W[i]).residual.squaredNorm();
  return c;
}

/// X and Y fitted to the frames alone, with the covariance of (X, Y) from the known noise; empty
/// covariance when the frames do not determine them (rotations about one axis only).
struct FreeFit {
  Pose X, Y;
  double cost = 0;
  std::optional<Mat12> covariance;
};

FreeFit fit_free(const Pose& X0, const Pose& Y0, std::span<const Observation> frames, Setup setup,
                 const std::vector<Eigen::Matrix<double, 6, 6>>& W) {
  const JointWeights weights{1, 1, W};
  const JointRefinementResult rf = refine_hand_eye_joint(X0, Y0, frames, setup, weights);
  FreeFit out{rf.X, rf.Y, rf.final_cost, std::nullopt};
  Mat12 H = Mat12::Zero();
  const JointWeights unit{1, 1, {}};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto rj = joint_residual_with_jacobian(rf.X, rf.Y, frames[i], setup, unit, &W[i]);
    H += rj.J.transpose() * rj.J;
  }
  // Determined when H is well conditioned relative to its own scale (a 3-frame fit about one
  // axis leaves a direction free).
  const Eigen::FullPivLU<Mat12> lu(H);
  if (lu.isInvertible() && lu.rcond() > 1e-12) {
    const Mat12 C = lu.inverse();
    if (C.allFinite()) out.covariance = (C + C.transpose()) * 0.5;
  }
  return out;
}
}  // namespace detail_remount

/// Is the stored calibration consistent with the new frames (those with camera poses, at least
/// 3)? With at least 4 frames, a frame the others predict with probability below spike_alpha /
/// n is rejected, one at a time, keeping 3 (beyond 40 frames, by its residual in the fit to all). Then X and Y are
/// fitted to the frames alone, weighted by the stored noise; the difference d of that X from the stored one is tested
/// by d^T (C_new + C_stored)^-1 d ~ chi-square(6) (the Wald test of "X has not moved", which spends its power on X's
/// six directions only). When the frames do not determine X on their own, the residuals of the frames with the stored X
/// and Y fitted are tested instead (chi-square with 6n - 6 degrees of freedom). Throws CalibrationError for fewer than
/// 3 frames or a noise that is not positive.
CheckResult check_calibration(const StoredCalibration& stored, std::span<const Observation> frames_in,
                              const CheckOptions& options) {
  using namespace detail_remount;
  const Setup setup = stored.setup;
  CheckResult out;
  std::vector<Observation> frames;
  for (const auto& f : frames_in) (f.camera_T_target ? frames.push_back(f) : out.frames_skipped.push_back(f.index));
  if (frames.size() < 3)
    throw CalibrationError(CalibrationError::Kind::too_few_frames,
                           "a check needs at least 3 frames with camera poses, got " + std::to_string(frames.size()));
  if (!(options.alpha > 0 && options.alpha < 1))
    throw CalibrationError(CalibrationError::Kind::invalid_input, "alpha must lie in (0, 1)");
  auto weights_at = [&](const Pose& X, const Pose& Y, std::span<const Observation> fs) {
    auto W = frame_noise_weights(stored.noise, X, Y, fs, setup);
    if (W.empty())
      throw CalibrationError(CalibrationError::Kind::invalid_input,
                             "the stored calibration's frame noise is not positive: it cannot weigh new frames");
    return W;
  };
  const Pose& Xs = stored.X;
  // The target's pose given X: the frames' mean, then fitted with the weights at it (which
  // depend on it for a fixed camera), twice.
  auto target_given = [&](const Pose& X, std::span<const Observation> fs) {
    std::vector<Pose> targets;
    for (const auto& f : fs) targets.push_back(target_from_frame(f, X, setup));
    Pose Y = mean_pose(targets);
    for (int pass = 0; pass < 2; ++pass) Y = fit_target(X, Y, fs, setup, weights_at(X, Y, fs));
    return Y;
  };
  std::vector<std::size_t> keep(frames.size());
  for (std::size_t i = 0; i < keep.size(); ++i) keep[i] = i;
  // Spikes: each frame predicted by the others' own fit of X and Y, the worst left out while it
  // is beyond the threshold (the robot's pose spikes of section 4.2 of the paper).
  while (keep.size() >= 4) {
    const double threshold = chi_square_quantile_even(options.spike_alpha / double(keep.size()), 6);
    double worst = 0;
    std::size_t worst_at = keep.size();
    // Many frames: one fit to all, each frame's own whitened residual (a frame's pull on the
    // fit is small then), instead of a fit per frame left out.
    constexpr std::size_t max_leave_one_out = 40;
    if (keep.size() > max_leave_one_out) {
      const auto fs = subset(frames, keep);
      const Pose Y0 = target_given(Xs, fs);
      const auto W = weights_at(Xs, Y0, fs);
      const FreeFit fit = fit_free(Xs, Y0, fs, setup, W);
      for (std::size_t j = 0; j < keep.size(); ++j) {
        const double m = joint_residual_with_jacobian(fit.X, fit.Y, fs[j], setup, JointWeights{1, 1, {}}, &W[j])
                             .residual.squaredNorm();
        if (m > worst) worst = m, worst_at = j;
      }
    }
    for (std::size_t j = 0; j < keep.size() && keep.size() <= max_leave_one_out; ++j) {
      std::vector<std::size_t> others = keep;
      others.erase(others.begin() + std::ptrdiff_t(j));
      const auto fs = subset(frames, others);
      const Pose Y0 = target_given(Xs, fs);
      const FreeFit fit = fit_free(Xs, Y0, fs, setup, weights_at(Xs, Y0, fs));
      if (!fit.covariance) continue;
      const Observation& f = frames[keep[j]];
      const Mat6 Wf = weights_at(fit.X, fit.Y, std::span<const Observation>(&f, 1)).front();
      const auto rj = joint_residual_with_jacobian(fit.X, fit.Y, f, setup, JointWeights{1, 1, {}}, &Wf);
      const Mat6 S = Mat6::Identity() + rj.J * *fit.covariance * rj.J.transpose();
      const double m = rj.residual.dot(S.ldlt().solve(rj.residual));
      if (m > worst) worst = m, worst_at = j;
    }
    if (worst_at == keep.size() || !(worst > threshold)) break;
    out.frames_rejected.push_back(frames[keep[worst_at]].index);
    keep.erase(keep.begin() + std::ptrdiff_t(worst_at));
  }
  std::sort(out.frames_rejected.begin(), out.frames_rejected.end());
  const auto used = subset(frames, keep);
  for (const auto& f : used) out.frames_used.push_back(f.index);

  // The target now, given the stored X.
  const Pose Y = target_given(Xs, used);
  out.Y = Y;
  const int n = int(used.size());
  const Mat6 Cs = stored.X_covariance;
  // The test of "X has not moved" under a frame noise: the new frames' own X against the stored
  // one, d^T (C_new + C_stored)^-1 d / 6 over the new frames' residual variance per degree of
  // freedom (their own fit's cost / (6n - 12)), an F(6, 6n - 12) statistic: the stored noise
  // weighs the frames, the new frames say how large it is today.
  struct ChangeTest {
    FreeFit fit;
    Mat6 C_new, C_change;
    Eigen::Matrix<double, 6, 1> d;
    double F = 0, noise_ratio = 0;
  };
  auto change_test = [&](const FrameNoise& noise) -> std::optional<ChangeTest> {
    const auto W = frame_noise_weights(noise, Xs, Y, used, setup);
    if (W.empty()) return std::nullopt;
    ChangeTest t{fit_free(Xs, Y, used, setup, W), Mat6::Zero(), Mat6::Zero(), {}, 0, 0};
    if (!t.fit.covariance) return std::nullopt;
    t.C_new = t.fit.covariance->topLeftCorner<6, 6>();
    t.C_change = t.C_new + Cs;
    t.d << (t.fit.X.q * Xs.q.conjugate()).to_rotation_vector(), t.fit.X.t - Xs.t;
    t.noise_ratio = std::sqrt(t.fit.cost / double(6 * n - 12));
    t.F = t.d.dot(t.C_change.ldlt().solve(t.d)) / 6 / std::max(1e-300, t.noise_ratio * t.noise_ratio);
    return t;
  };
  std::optional<Mat6> C_change;
  if (const auto t = options.residuals_only ? std::nullopt : change_test(stored.noise)) {
    out.test = "change";
    out.X_new = t->fit.X;
    out.X_new_covariance = t->C_new;
    C_change = t->C_change;
    out.degrees_of_freedom = 6 * n - 12;
    out.noise_ratio = t->noise_ratio;
    out.change.rotation_vector = t->d.head<3>();
    out.change.translation_vector = t->d.tail<3>();
    out.change.rotation_deg = t->d.head<3>().norm() * 180 / std::numbers::pi;
    out.change.translation = t->d.tail<3>().norm();
    out.change.rotation_sigma_deg = std::sqrt(C_change->topLeftCorner<3, 3>().trace()) * 180 / std::numbers::pi;
    out.change.translation_sigma = std::sqrt(C_change->bottomRightCorner<3, 3>().trace());
    // Which part of the rotation noise is the camera's and which the robot's the stored frames
    // tell only roughly, and the split decides how the robot's rotation moves the target through
    // its lever arm: the test takes the least significant of the stored split and the two
    // extremes (the same rotation variance all on the camera, nearly all on the robot).
    out.statistic = t->F;
    const double total = stored.noise.camera_rotation_sigma * stored.noise.camera_rotation_sigma +
                         stored.noise.robot_rotation_sigma * stored.noise.robot_rotation_sigma;
    for (const double camera_share : {1.0, 0.04}) {
      FrameNoise split = stored.noise;
      split.camera_rotation_sigma = std::sqrt(total * camera_share);
      split.robot_rotation_sigma = std::sqrt(total * (1 - camera_share));
      if (const auto ts = change_test(split)) out.statistic = std::min(out.statistic, ts->F);
    }
    out.p_value = f_survival_even(out.statistic, 6, out.degrees_of_freedom);
  } else {
    // X not determined by the frames alone: their residuals with the stored X, its own
    // uncertainty added to each frame's noise (first order, frames taken as independent),
    // chi-square with 6n - 6 degrees of freedom.
    const auto W = weights_at(Xs, Y, used);
    out.test = "residuals";
    out.degrees_of_freedom = 6 * n - 6;
    double stat = 0;
    for (std::size_t i = 0; i < used.size(); ++i) {
      const auto rj = joint_residual_with_jacobian(Xs, Y, used[i], setup, JointWeights{1, 1, {}}, &W[i]);
      const Mat6 S = Mat6::Identity() + rj.J.leftCols<6>() * Cs * rj.J.leftCols<6>().transpose();
      stat += rj.residual.dot(S.ldlt().solve(rj.residual));
    }
    out.statistic = stat;
    out.p_value = chi_square_survival_even(out.statistic, out.degrees_of_freedom);
  }
  out.consistent = out.p_value >= options.alpha;
  for (const auto& p : options.points) {
    CheckResult::Point cp;
    cp.stored = point_uncertainty(Xs, Cs, p);
    if (out.X_new) {
      cp.change = (*out.X_new * p - Xs * p).norm();
      const Eigen::Matrix<double, 3, 6> J = point_jacobian(Xs, p);
      cp.change_sigma = std::sqrt(std::max(0.0, (J * *C_change * J.transpose()).trace()));
    }
    out.points.push_back(cp);
  }
  return out;
}

}  // namespace hec
