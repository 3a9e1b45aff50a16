// Implementation of hec.calibrate: the pipeline of Schmidt et al. 2003 end to end.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <memory>
#include <unordered_map>
#include <vector>
module hec.calibrate;

import hec.motion;
import hec.select;
import hec.daniilidis;
import hec.ransac;
import hec.refine;
import hec.image;
import hec.check;
import hec.stats;

namespace hec {

std::string_view to_string(Method m) {
  switch (m) {
    case Method::robust:
      return "robust";
    case Method::best_pairs:
      return "best-pairs";
    case Method::all_pairs:
      return "all-pairs";
    case Method::temporal:
      return "temporal";
  }
  return "robust";
}

std::optional<Method> method_from_string(std::string_view s) {
  for (Method m : {Method::robust, Method::best_pairs, Method::all_pairs, Method::temporal})
    if (to_string(m) == s) return m;
  return std::nullopt;
}

namespace {

/// Axis spread (see axis_spread) below which the rotation axes count as parallel: about 0.2 deg.
constexpr double min_axis_spread = 2.5e-3;
/// A frame is a pose spike when more than this share of its motions is inconsistent...
constexpr double frame_outlier_share = 0.5;
/// ... where inconsistent, for this attribution, means beyond this many RANSAC thresholds: a
/// frame whose noise merely drew large is not a spike, and spikes lie far beyond.
constexpr double frame_outlier_margin = 1.5;

[[noreturn]] void fail(CalibrationError::Kind kind, const std::string& what) { throw CalibrationError(kind, what); }

bool finite(const Pose& p) { return p.q.wxyz().allFinite() && p.t.allFinite(); }

/// A length that scales with the data's unit: the RMS spread of the camera positions (robot
/// positions as fall-back). Dividing by it makes the solve independent of the length unit.
double characteristic_length(std::span<const Observation> frames) {
  for (int side = 0; side < 2; ++side) {
    Vector3<double> mean = Vector3<double>::Zero();
    for (const auto& f : frames) mean += side == 0 ? f.camera_T_target->t : f.base_T_hand.t;
    mean /= double(frames.size());
    double s = 0;
    for (const auto& f : frames) s += ((side == 0 ? f.camera_T_target->t : f.base_T_hand.t) - mean).squaredNorm();
    s = std::sqrt(s / double(frames.size()));
    if (s > 0 && std::isfinite(s)) return s;
  }
  return 1;
}

std::string fmt_deg(double rad) { return std::to_string(static_cast<int>(std::lround(rad / deg))); }

/// Selected pairs and the motions they use.
struct Selection {
  std::vector<MotionPair> pairs;
  std::vector<std::uint32_t> motions;  ///< distinct, ascending
  /// pairs followed by the next best ones (robust method): what a selection after dropping
  /// frames is taken from instead of selecting again.
  std::vector<MotionPair> ranked;
};

/// |M| for m motions (eq. 11's set size).
std::size_t selection_size(std::size_t m, const CalibrationOptions& opt) {
  return opt.pair_count ? *opt.pair_count : std::min(opt.max_pairs, pair_budget(m, opt.pair_fraction));
}

/// The `count` best pairs of the motions' camera axes (eq. 10, 11).
std::vector<MotionPair> best_pairs(const std::vector<RelativeMotion>& motions, std::size_t count) {
  std::vector<Vector3<double>> axes;
  axes.reserve(motions.size());
  for (const auto& m : motions) axes.push_back(m.camera_axis);
  // Both give the same set; the vectorised enumeration is quicker while m^2 / 2 is small (they
  // break even near 5e5 pairs, about 1000 motions: `hec_bench --probe core N full`, brute_s
  // against scalable_s).
  const double all = 0.5 * double(motions.size()) * double(motions.size() - 1);
  return all <= 5e5 ? select_pairs_brute_force(axes, count) : select_pairs_scalable(axes, count);
}

/// Spare pairs ranked beyond |M| by the robust method, as a multiple of |M|: enough to take the
/// selection after dropping up to about 16 % of the frames as pose spikes (a pair survives when
/// its four frames do: 0.84^4 = 0.5 of them) from this ranking instead of selecting again; with
/// more spikes the selection is made again.
constexpr std::size_t ranked_multiple = 2;

Selection select(const std::vector<RelativeMotion>& motions, Method method, const CalibrationOptions& opt) {
  Selection sel;
  if (method == Method::temporal) {
    std::vector<Vector3<double>> axes;
    for (const auto& m : motions) axes.push_back(m.camera_axis);
    sel.pairs = consecutive_pairs(axes);
  } else if (method != Method::all_pairs) {
    const std::size_t budget = selection_size(motions.size(), opt);
    const std::size_t all = motions.size() * (motions.size() - 1) / 2;
    sel.ranked = best_pairs(motions, method == Method::robust ? std::min(all, ranked_multiple * budget) : budget);
    sel.pairs.assign(sel.ranked.begin(), sel.ranked.begin() + std::ptrdiff_t(std::min(budget, sel.ranked.size())));
  }
  if (method == Method::all_pairs || method == Method::temporal) {
    for (std::uint32_t j = 0; j < motions.size(); ++j) sel.motions.push_back(j);
  } else {
    sel.motions = motions_of_pairs(sel.pairs, motions.size());
  }
  return sel;
}

/// After frames are dropped: the motions that do not involve them (`keep`, ascending) and the
/// selection among those. The ranking is the best pairs of all motions, so the pairs of kept
/// motions in it are the best pairs among the kept motions: when at least |M| of them remain
/// (or it ranked every pair), they are the selection a fresh one would make. Else nothing.
std::optional<Selection> reselect_from_ranking(const Selection& before, std::span<const std::uint32_t> keep,
                                               std::size_t motion_count, const CalibrationOptions& opt) {
  constexpr auto gone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> renumbered(motion_count, gone);
  for (std::uint32_t j = 0; j < keep.size(); ++j) renumbered[keep[j]] = j;
  const std::size_t budget = selection_size(keep.size(), opt);
  const bool ranked_all = before.ranked.size() == motion_count * (motion_count - 1) / 2;
  Selection sel;
  for (const auto& p : before.ranked) {
    if (sel.pairs.size() == budget) break;
    const std::uint32_t a = renumbered[p.first], b = renumbered[p.second];
    if (a != gone && b != gone) sel.pairs.push_back({a, b, p.rating});  // renumbering keeps the order
  }
  if (sel.pairs.size() < budget && !ranked_all) return std::nullopt;
  sel.motions = motions_of_pairs(sel.pairs, keep.size());
  return sel;
}

/// Refuses data that cannot determine X.
void check_determined(const std::vector<RelativeMotion>& motions, std::span<const std::uint32_t> use) {
  if (use.size() < 2)
    fail(CalibrationError::Kind::too_few_motions,
         "fewer than two relative motions to solve from (" + std::to_string(use.size()) + ")");
  const double spread = axis_spread(motions, use);
  if (spread < min_axis_spread)
    fail(CalibrationError::Kind::degenerate,
         "degenerate motion: all camera rotation axes are parallel (spread " + std::to_string(spread) +
             "), so the rotation about them and the translation along them are undetermined");
}

DaniilidisSolution solve_or_fail(const std::vector<RelativeMotion>& motions, std::span<const std::uint32_t> use) {
  check_determined(motions, use);
  const auto sol = solve_daniilidis(motions, use);
  if (!sol) fail(CalibrationError::Kind::degenerate, "the motions admit no rigid hand-eye transform");
  if (!(sol->condition_number < degenerate_condition_number))
    fail(CalibrationError::Kind::degenerate,
         "degenerate motion: condition number " + std::to_string(sol->condition_number) + " of the linear system");
  return *sol;
}

struct Scales {
  double rotation, translation;  // robust residual scales (for refinement weights and thresholds)
};

Scales residual_scales(const Pose& X, const std::vector<RelativeMotion>& motions, std::span<const std::uint32_t> use) {
  std::vector<double> r, t;
  for (auto j : use) {
    const auto e = motion_residual(X, motions[j]);
    r.push_back(e.rotation);
    t.push_back(e.translation);
  }
  // Median of a Maxwell-distributed error length is 1.54 sigma; floors for noise-free data.
  return {std::max(1e-12, median(r) / maxwell_median), std::max(1e-12, median(t) / maxwell_median)};
}

std::vector<std::uint32_t> consistent(const Pose& X, const std::vector<RelativeMotion>& motions,
                                      std::span<const std::uint32_t> use, double thr_r, double thr_t) {
  const double sq_r = MotionResidualSquares::half_sin2_of(thr_r), sq_t = thr_t * thr_t;
  std::vector<std::uint32_t> in;
  const MotionResidualSquaresOf residual_of(X);
  for (auto j : use) {
    const auto e = residual_of(motions[j]);
    if (e.rotation_half_sin2 <= sq_r && e.translation2 <= sq_t) in.push_back(j);
  }
  return in;
}

// ---- The stages of calibrate(), in order. ----

/// Stage 0: options that no data can make valid.
void check_options(const CalibrationOptions& opt) {
  if (!(opt.min_angle_deg >= 0 && opt.min_angle_deg < opt.max_angle_deg && opt.max_angle_deg <= 180))
    fail(CalibrationError::Kind::invalid_input, "angle range must satisfy 0 <= min < max <= 180 degrees");
  if (!(opt.pair_fraction > 0 && opt.pair_fraction <= 1))
    fail(CalibrationError::Kind::invalid_input, "pair fraction must lie in (0, 1]");
  if (!(opt.tolerance.rotation_deg > 0 && opt.tolerance.translation > 0 && std::isfinite(opt.tolerance.rotation_deg) &&
        std::isfinite(opt.tolerance.translation)))
    fail(CalibrationError::Kind::invalid_input, "tolerance must be positive and finite");
}

/// The frames the solve works on: those with a camera pose, unit quaternions, positions in units
/// of L (undone at the end: unit-invariant results).
struct PreparedFrames {
  std::vector<Observation> frames;
  std::vector<int> skipped;  ///< indices of frames without a camera pose
  double L = 1;
};

/// Stage 1: validate the frames and bring them to the solve's unit.
PreparedFrames prepare_frames(std::span<const Observation> frames_in) {
  PreparedFrames p;
  for (const auto& f : frames_in) {
    if (!finite(f.base_T_hand) || (f.camera_T_target && !finite(*f.camera_T_target)))
      fail(CalibrationError::Kind::invalid_input, "frame " + std::to_string(f.index) + ": non-finite pose");
    // Quaternions must be unit up to rounding and small drift (quaternion_norm_tolerance).
    for (const auto* q : {&f.base_T_hand, f.camera_T_target ? &*f.camera_T_target : nullptr})
      if (q && !(std::abs(q->q.norm() - 1.0) <= quaternion_norm_tolerance))
        fail(CalibrationError::Kind::invalid_input,
             "frame " + std::to_string(f.index) + ": " + (q == &f.base_T_hand ? "base_T_hand" : "camera_T_target") +
                 ".q has norm " + short_number(q->q.norm()) + ", not a unit quaternion");
    if (f.camera_T_target) {
      p.frames.push_back(f);
    } else {
      p.skipped.push_back(f.index);
    }
  }
  if (p.frames.size() < 3)
    fail(CalibrationError::Kind::too_few_frames,
         "too few usable frames: " + std::to_string(p.frames.size()) + " with a camera pose, at least 3 needed");
  for (auto& f : p.frames) {
    f.base_T_hand.q = f.base_T_hand.q.normalized();
    f.camera_T_target->q = f.camera_T_target->q.normalized();
  }
  p.L = characteristic_length(p.frames);
  // Beyond this many spreads from the origin, products and differences of positions can overflow.
  constexpr double max_position = 1e150;
  for (auto& f : p.frames) {
    f.base_T_hand.t /= p.L;
    f.camera_T_target->t /= p.L;
    for (const auto* t : {&f.base_T_hand.t, &f.camera_T_target->t})
      if (!(t->lpNorm<Eigen::Infinity>() < max_position))
        fail(CalibrationError::Kind::invalid_input,
             "frame " + std::to_string(f.index) + ": " + (t == &f.base_T_hand.t ? "base_T_hand" : "camera_T_target") +
                 ".t is too large to compute with (" + short_number(t->lpNorm<Eigen::Infinity>() * p.L) +
                 "); positions must lie within 1e150 times their spread");
  }
  return p;
}

[[noreturn]] void fail_no_motions(const CalibrationOptions& opt) {
  fail(CalibrationError::Kind::too_few_motions, "no relative motion has a camera rotation between " +
                                                    fmt_deg(opt.min_angle_deg * deg) + " and " +
                                                    fmt_deg(opt.max_angle_deg * deg) + " degrees");
}

/// The relative motions (pre-selected by rotation angle) and the pairs chosen among them.
struct MotionSet {
  std::vector<RelativeMotion> motions;
  Selection sel;
};

/// Stage 2: relative motions between frames (all pairs, or consecutive ones for the paper's
/// temporal reference case) and their selection (eq. 10, 11).
MotionSet build_and_select(const std::vector<Observation>& frames, Setup setup, const CalibrationOptions& opt) {
  const bool temporal = opt.method == Method::temporal;
  MotionSet ms;
  ms.motions = build_motions(frames, setup, temporal ? MotionGraph::consecutive : MotionGraph::all_pairs,
                             temporal ? 0.0 : opt.min_angle_deg * deg,
                             temporal ? std::numbers::pi : opt.max_angle_deg * deg, opt.max_motions);
  if (ms.motions.empty()) fail_no_motions(opt);
  return ms;
}

/// After frames are rejected: the motions already built that involve none of them (bit for bit
/// what building them again would give, and with a subsampled motion graph the same graph less
/// those frames), and their selection from the ranking made before.
void drop_rejected_frames(MotionSet& ms, const std::vector<bool>& rejected, const CalibrationOptions& opt) {
  std::vector<std::uint32_t> keep;
  for (std::uint32_t j = 0; j < ms.motions.size(); ++j)
    if (!rejected[ms.motions[j].i] && !rejected[ms.motions[j].k]) keep.push_back(j);
  if (keep.empty()) fail_no_motions(opt);
  auto again = reselect_from_ranking(ms.sel, keep, ms.motions.size(), opt);
  // In place (keep is ascending): no second copy of what may be megabytes of motions.
  for (std::size_t j = 0; j < keep.size(); ++j) ms.motions[j] = ms.motions[keep[j]];
  ms.motions.resize(keep.size());
  ms.sel = again ? std::move(*again) : select(ms.motions, opt.method, opt);
}

/// What the robust stage keeps.
struct Inliers {
  DaniilidisSolution linear;           ///< the linear solve on the inlier motions: X before refinement
  std::vector<std::uint32_t> motions;  ///< inlier motions (indices into MotionSet::motions)
  std::vector<bool> rejected;          ///< per frame: a pose spike
  double rotation_threshold = 0, translation_threshold = 0;  ///< consistency thresholds [rad, L]
  std::size_t ransac_samples = 0;
};

/// Pose spikes happen at single frames: over all pre-selected motions, a frame most of whose
/// motions are inconsistent with X (beyond frame_outlier_margin thresholds) is rejected.
std::vector<bool> spike_frames(const Pose& X, const std::vector<RelativeMotion>& motions, std::size_t frame_count,
                               double thr_r, double thr_t) {
  std::vector<std::uint32_t> total(frame_count, 0), bad(frame_count, 0);
  const double sq_r = MotionResidualSquares::half_sin2_of(frame_outlier_margin * thr_r),
               sq_t = frame_outlier_margin * thr_t * frame_outlier_margin * thr_t;
  const MotionResidualSquaresOf residual_of(X);
  for (const auto& m : motions) {
    const auto e = residual_of(m);
    const bool ok = e.rotation_half_sin2 <= sq_r && e.translation2 <= sq_t;
    ++total[m.i];
    ++total[m.k];
    if (!ok) {
      ++bad[m.i];
      ++bad[m.k];
    }
  }
  std::vector<bool> rejected(frame_count, false);
  for (std::size_t j = 0; j < frame_count; ++j)
    rejected[j] = total[j] > 0 && double(bad[j]) > frame_outlier_share * double(total[j]);
  return rejected;
}

/// Stage 3: RANSAC over the selected pairs (the paper's robust method), the pose-spike frames
/// dropped and the linear solve (Daniilidis) on the consistent motions. The other methods solve
/// on their selection and report which motions a 4-sigma threshold would call consistent.
Inliers robust_inliers(MotionSet& ms, std::size_t frame_count, const CalibrationOptions& opt, double L,
                       const Progress& report) {
  Inliers in;
  in.rejected.assign(frame_count, false);
  if (opt.method != Method::robust) {
    in.linear = solve_or_fail(ms.motions, ms.sel.motions);
    in.motions = ms.sel.motions;
    const Scales sc = residual_scales(in.linear.X, ms.motions, in.motions);
    in.rotation_threshold =
        opt.ransac_rotation_threshold_deg ? *opt.ransac_rotation_threshold_deg * deg : 4 * sc.rotation;
    in.translation_threshold =
        opt.ransac_translation_threshold ? *opt.ransac_translation_threshold / L : 4 * sc.translation;
    return in;
  }
  check_determined(ms.motions, ms.sel.motions);
  report("RANSAC", 0.4);
  RansacOptions ro;
  if (opt.ransac_rotation_threshold_deg) ro.rotation_threshold = *opt.ransac_rotation_threshold_deg * deg;
  if (opt.ransac_translation_threshold) ro.translation_threshold = *opt.ransac_translation_threshold / L;
  ro.confidence = opt.ransac_confidence;
  ro.seed = opt.seed;
  const RansacResult rr = ransac_hand_eye(ms.motions, ms.sel.pairs, ms.sel.motions, ro);
  in.ransac_samples = rr.samples;
  if (rr.inliers.size() < 2) fail(CalibrationError::Kind::degenerate, "RANSAC found no consistent set of motions");
  in.rotation_threshold = rr.rotation_threshold;
  in.translation_threshold = rr.translation_threshold;
  in.rejected = spike_frames(rr.X, ms.motions, frame_count, in.rotation_threshold, in.translation_threshold);
  if (std::count(in.rejected.begin(), in.rejected.end(), false) < 3)
    fail(CalibrationError::Kind::too_few_frames, "fewer than 3 frames are consistent with each other");
  // Again on the frames that remain.
  if (std::find(in.rejected.begin(), in.rejected.end(), true) != in.rejected.end())
    drop_rejected_frames(ms, in.rejected, opt);
  const Pose X = solve_or_fail(ms.motions, ms.sel.motions).X;
  in.motions = consistent(X, ms.motions, ms.sel.motions, in.rotation_threshold, in.translation_threshold);
  if (in.motions.size() < 2) in.motions = ms.sel.motions;
  in.linear = solve_or_fail(ms.motions, in.motions);
  return in;
}

/// X and Y after refinement, with the robust scales of the frame residuals that weight it.
struct Refined {
  Pose X, Y;
  double frame_rotation_scale = 0, frame_translation_scale = 0;  ///< [rad, L]
  int iterations = 0;
  std::optional<CalibrationResult::Uncertainty> uncertainty;  ///< in the session's unit
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance;    ///< in the session's unit
  std::optional<FrameNoise> frame_noise;                      ///< in the session's unit
  std::optional<CalibrationResult::PriorUse> prior;
};

/// The covariance of X reported: each block the larger of the model-based (C) and the
/// frame-robust estimate (S, hec.refine's FrameRobustCovariance), so that it stays honest when
/// the frame noise comes from the robot rather than the camera, and on few frames; back in the
/// session's unit, plus a covariance the caller adds.
/// The one-sigma figures of a covariance of X (session unit): rotation in degrees, translation.
CalibrationResult::Uncertainty uncertainty_of(const Eigen::Matrix<double, 6, 6>& K) {
  return {std::sqrt(K.topLeftCorner<3, 3>().trace()) / deg, std::sqrt(K.bottomRightCorner<3, 3>().trace()),
          K.bottomRightCorner<3, 3>().diagonal().cwiseSqrt()};
}

void set_uncertainty(Refined& r, const Eigen::Matrix<double, 6, 6>& C, const Eigen::Matrix<double, 6, 6>& S, double L,
                     const CalibrationOptions& opt) {
  const CalibrationResult::Uncertainty u{
      std::sqrt(std::max(C.topLeftCorner<3, 3>().trace(), S.topLeftCorner<3, 3>().trace())) / deg,
      std::sqrt(std::max(C.bottomRightCorner<3, 3>().trace(), S.bottomRightCorner<3, 3>().trace())) * L,
      C.bottomRightCorner<3, 3>().diagonal().cwiseMax(S.bottomRightCorner<3, 3>().diagonal()).cwiseSqrt() * L};
  // A nearly singular system can round a variance below zero: then there is no figure to give.
  if (!(std::isfinite(u.rotation_deg) && std::isfinite(u.translation) && u.translation_xyz.allFinite())) return;
  r.uncertainty = u;
  const bool rot_s = S.topLeftCorner<3, 3>().trace() > C.topLeftCorner<3, 3>().trace();
  const bool trans_s = S.bottomRightCorner<3, 3>().trace() > C.bottomRightCorner<3, 3>().trace();
  Eigen::Matrix<double, 6, 6> K = Eigen::Matrix<double, 6, 6>::Zero();
  K.topLeftCorner<3, 3>() = (rot_s ? S : C).topLeftCorner<3, 3>();
  K.bottomRightCorner<3, 3>() = (trans_s ? S : C).bottomRightCorner<3, 3>() * (L * L);
  if (rot_s == trans_s) {
    K.topRightCorner<3, 3>() = (rot_s ? S : C).topRightCorner<3, 3>() * L;
    K.bottomLeftCorner<3, 3>() = (rot_s ? S : C).bottomLeftCorner<3, 3>() * L;
  }
  if (opt.added_X_covariance) {
    K += *opt.added_X_covariance;
    r.uncertainty = uncertainty_of(K);
  }
  r.X_covariance = K;
}

/// The frames' noise at (X, Y) as the stored result keeps it (CalibrationResult::frame_noise):
/// the four-variance moment fit (hec.refine's estimate_frame_noise with an isotropic camera
/// translation), or with fewer than 10 frames camera noise alone at the robust scales; scaled so
/// that the whitened residuals have one variance per degree of freedom (cost / (6n - 12) = 1).
std::optional<FrameNoise> measured_frame_noise(const Pose& X, const Pose& Y, const std::vector<Observation>& good,
                                               Setup setup, double rotation_scale, double translation_scale) {
  const double dof = 6.0 * double(good.size()) - 12;
  if (!(dof > 0)) return std::nullopt;
  FrameNoise noise;
  if (const auto moments = estimate_frame_noise(X, Y, good, setup, true)) {
    noise = *moments;
  } else {
    noise.camera_rotation_sigma = rotation_scale;
    noise.camera_translation_covariance = Matrix3<double>::Identity() * (translation_scale * translation_scale);
  }
  const auto W = frame_noise_weights(noise, X, Y, good, setup);
  if (W.empty()) return std::nullopt;
  double cost = 0;
  for (std::size_t i = 0; i < good.size(); ++i)
    cost += joint_residual_with_jacobian(X, Y, good[i], setup, JointWeights{}, &W[i]).residual.squaredNorm();
  const double v = cost / dof;
  if (!(v > 0) || !std::isfinite(v)) return std::nullopt;
  noise.camera_rotation_sigma *= std::sqrt(v);
  noise.camera_translation_covariance *= v;
  noise.robot_rotation_sigma *= std::sqrt(v);
  noise.robot_translation_sigma *= std::sqrt(v);
  return noise;
}

/// A covariance of X in the session's unit in units of L (the translation rows and columns over
/// L), or back with 1 / L.
Eigen::Matrix<double, 6, 6> covariance_over(Eigen::Matrix<double, 6, 6> C, double L) {
  C.topRightCorner<3, 3>() /= L;
  C.bottomLeftCorner<3, 3>() /= L;
  C.bottomRightCorner<3, 3>() /= L * L;
  return C;
}

/// Stage 4c (CalibrationOptions::prior): the frames' X against the prior (chi-square of their
/// difference over both covariances); when they agree, X and Y refined over the frames and the
/// prior together, weighted by the stored noise (or the frames' own), with that covariance.
void apply_prior(Refined& r, const std::vector<Observation>& good, Setup setup, const CalibrationOptions::Prior& p,
                 double L) {
  if (!r.X_covariance) return;
  const XPrior prior{Pose{p.X.X.q, p.X.X.t / L}, covariance_over(p.X.covariance, L)};
  const Eigen::Matrix<double, 6, 6> C_frames = covariance_over(*r.X_covariance, L);
  Eigen::Matrix<double, 6, 1> d;
  d << (r.X.q * prior.X.q.conjugate()).to_rotation_vector(), r.X.t - prior.X.t;
  CalibrationResult::PriorUse use;
  use.p_value = chi_square_survival_even(d.dot((C_frames + prior.covariance).ldlt().solve(d)), 6);
  use.rotation_deg = d.head<3>().norm() / deg;
  use.translation = d.tail<3>().norm() * L;
  r.prior = use;
  if (use.p_value < p.min_p) return;
  std::optional<FrameNoise> noise = p.noise ? p.noise : r.frame_noise;
  if (!noise) return;
  noise->camera_translation_covariance /= L * L;
  noise->robot_translation_sigma /= L;
  const auto W = frame_noise_weights(*noise, r.X, r.Y, good, setup);
  if (W.empty()) return;
  const PriorRefinementResult pr = refine_hand_eye_with_prior(r.X, r.Y, good, setup, W, prior);
  if (!pr.covariance) return;
  const Eigen::Matrix<double, 6, 6> C = covariance_over(pr.covariance->topLeftCorner<6, 6>(), 1 / L);
  r.X = pr.X;
  r.Y = pr.Y;
  r.X_covariance = C;
  r.uncertainty = uncertainty_of(C);
  r.prior->used = true;
}

/// Stage 4: Y from the kept frames given the linear X, then X and Y refined together over them,
/// weighted by the robust scales of the per-frame residuals (so the length unit does not matter),
/// and the uncertainty of X.
Refined refine_with_uncertainty(const Pose& X_linear, const std::vector<Observation>& good, Setup setup,
                                const CalibrationOptions& opt, double L) {
  Refined r;
  r.X = X_linear;
  std::vector<Pose> targets;
  for (const auto& f : good) targets.push_back(target_from_frame(f, r.X, setup));
  r.Y = mean_pose(targets);
  std::vector<double> fr, ft;
  for (const auto& f : good) {
    const Pose e = f.camera_T_target->inverse() * predicted_camera_T_target(f.base_T_hand, r.X, r.Y, setup);
    fr.push_back(e.q.angle());
    ft.push_back(e.t.norm());
  }
  r.frame_rotation_scale = std::max(1e-12, median(fr));
  r.frame_translation_scale = std::max(1e-12, median(ft));
  if (!opt.refine) return r;
  JointRefinementResult rf =
      refine_hand_eye_joint(r.X, r.Y, good, setup, r.frame_rotation_scale, r.frame_translation_scale);
  // Maximum likelihood: the frames' noise as their residuals show it (the camera's translation
  // noise seldom isotropic, PnP's depth the least certain; the robot's rotation noise moving the
  // target through the lever arm), and the refinement again with each frame weighted by it.
  if (const auto moments = estimate_frame_noise(rf.X, rf.Y, good, setup)) {
    JointWeights ml{r.frame_rotation_scale, r.frame_translation_scale,
                    frame_noise_weights(*moments, rf.X, rf.Y, good, setup)};
    if (!ml.frame_weights.empty()) rf = refine_hand_eye_joint(rf.X, rf.Y, good, setup, ml);
  }
  r.frame_noise = measured_frame_noise(rf.X, rf.Y, good, setup, r.frame_rotation_scale, r.frame_translation_scale);
  if (r.frame_noise) {
    r.frame_noise->camera_translation_covariance *= L * L;
    r.frame_noise->robot_translation_sigma *= L;
  }
  r.X = rf.X;
  r.Y = rf.Y;
  r.iterations = rf.iterations;
  if (rf.X_covariance) set_uncertainty(r, *rf.X_covariance, rf.X_covariance_frames.value_or(*rf.X_covariance), L, opt);
  if (opt.prior) apply_prior(r, good, setup, *opt.prior, L);
  return r;
}

/// Frame i of the image criterion as hec.image sees it: its hand pose, corners and, for a
/// partial view, the target points (of `points`, the target's) they are at.
ImageObservation image_observation(const Observation& f, const ImageCriterion& ic, std::size_t i,
                                   std::span<const Eigen::Vector3d> points) {
  ImageObservation o{f.index, f.base_T_hand, {}, {}};
  o.corners.reserve(ic.corners[i].size());
  for (const auto& uv : ic.corners[i]) o.corners.emplace_back(uv[0], uv[1]);
  if (i < ic.corner_ids.size())
    for (const int id : ic.corner_ids[i]) o.points.push_back(points[std::size_t(id)]);
  return o;
}

/// Stage 4b (CalibrationOptions::image): X and Y refined on the reprojection error of the kept
/// frames' corners from the pose criterion's estimate, with per-frame hand corrections whose
/// prior is the robot's accuracy (given or estimated), and the uncertainty from that model. In
/// units of L like the rest: the pixels do not change with the unit of the target points.
/// With fewer than 3 kept frames with corners, the pose criterion's result stands and
/// `fallback` says why.
Refined refine_on_image(const Refined& pose, const std::vector<Observation>& good,
                        std::span<const Observation> frames_in, const ImageCriterion& ic, Setup setup,
                        const CalibrationOptions& opt, double L, std::optional<CalibrationResult::ImageFit>& fit,
                        std::string& fallback) {
  if (ic.corners.size() != frames_in.size())
    fail(CalibrationError::Kind::invalid_input, "image criterion: corners for " + std::to_string(ic.corners.size()) +
                                                    " frames, but " + std::to_string(frames_in.size()) +
                                                    " frames given");
  if (ic.target_points.empty())
    fail(CalibrationError::Kind::invalid_input, "image criterion: the target has no points");
  for (const auto& P : ic.target_points)
    if (!P.allFinite()) fail(CalibrationError::Kind::invalid_input, "image criterion: a target point is not finite");
  const bool intrinsics_ok =
      ic.fx > 0 && ic.fy > 0 && std::isfinite(ic.fx) && std::isfinite(ic.fy) && std::isfinite(ic.cx) &&
      std::isfinite(ic.cy) &&
      std::all_of(ic.distortion.begin(), ic.distortion.end(), [](double k) { return std::isfinite(k); });
  if (!intrinsics_ok)
    fail(CalibrationError::Kind::invalid_input,
         "image criterion: focal lengths must be positive, all intrinsics finite");
  if (ic.robot_accuracy &&
      !(ic.robot_accuracy->rotation_deg >= 0 && ic.robot_accuracy->translation >= 0 &&
        std::isfinite(ic.robot_accuracy->rotation_deg) && std::isfinite(ic.robot_accuracy->translation)))
    fail(CalibrationError::Kind::invalid_input, "image criterion: the robot accuracy must be finite and not negative");
  std::unordered_map<int, std::size_t> position;  // frame index -> its place in frames_in
  for (std::size_t i = 0; i < frames_in.size(); ++i) {
    position.emplace(frames_in[i].index, i);
    const auto& c = ic.corners[i];
    if (c.empty()) continue;
    const std::vector<int> no_ids;
    const std::vector<int>& ids = i < ic.corner_ids.size() ? ic.corner_ids[i] : no_ids;
    if (ids.empty() && c.size() != ic.target_points.size())
      fail(CalibrationError::Kind::invalid_input, "frame " + std::to_string(frames_in[i].index) + ": " +
                                                      std::to_string(c.size()) + " corners for " +
                                                      std::to_string(ic.target_points.size()) + " target points");
    if (!ids.empty() && (ids.size() != c.size() || std::any_of(ids.begin(), ids.end(), [&](int id) {
                           return id < 0 || std::size_t(id) >= ic.target_points.size();
                         })))
      fail(CalibrationError::Kind::invalid_input,
           "frame " + std::to_string(frames_in[i].index) + ": corner_ids must name one target point per corner");
    // (A million pixels off the principal point is no image's pixel: such numbers only
    // overflow the solve.)
    for (const auto& uv : c)
      if (!(std::abs(uv[0] - ic.cx) < 1e6 && std::abs(uv[1] - ic.cy) < 1e6))
        fail(CalibrationError::Kind::invalid_input, "frame " + std::to_string(frames_in[i].index) + ": corner (" +
                                                        short_number(uv[0]) + ", " + short_number(uv[1]) +
                                                        ") is not a pixel of the image");
  }
  std::vector<Eigen::Vector3d> points;
  points.reserve(ic.target_points.size());
  for (const auto& P : ic.target_points) points.push_back(P / L);
  std::vector<ImageObservation> obs;
  std::vector<int> without;
  for (const auto& f : good) {
    const std::size_t i = position.at(f.index);
    if (ic.corners[i].empty()) {
      without.push_back(f.index);
      continue;
    }
    obs.push_back(image_observation(f, ic, i, points));
  }
  if (obs.size() < 3) {
    fallback = "only " + std::to_string(obs.size()) + " of the " + std::to_string(good.size()) +
               " frames kept have corners, at least 3 are needed: the pose criterion is used";
    return pose;
  }
  const CameraModel cam{ic.fx, ic.fy, ic.cx, ic.cy, ic.distortion, ic.rational_distortion};
  CalibrationResult::ImageFit out;
  out.frames_without_corners = without;
  ImageRefinementOptions o;
  o.refine_intrinsics = ic.refine_intrinsics;
  Pose X0 = pose.X, Y0 = pose.Y;
  CameraModel cam0 = cam;
  if (ic.robot_accuracy) {
    o.robot_rotation_sigma = ic.robot_accuracy->rotation_deg * deg;
    o.robot_translation_sigma = ic.robot_accuracy->translation / L;
  } else {
    // The estimate starts from the pose criterion's X and Y and the given intrinsics; when the
    // intrinsics are refined, from X, Y and intrinsics refined without hand corrections first:
    // their error would otherwise be read as the robot's (a 2 % focal length error as a 1-degree
    // robot).
    if (ic.refine_intrinsics) {
      ImageRefinementOptions exact_hand;
      exact_hand.refine_intrinsics = true;
      const ImageRefinementResult first = refine_image(pose.X, pose.Y, obs, points, cam, setup, exact_hand);
      if (first.X.t.allFinite() && first.Y.t.allFinite()) X0 = first.X, Y0 = first.Y, cam0 = first.camera;
    }
    const RobotAccuracy a = estimate_robot_accuracy(X0, Y0, obs, points, cam0, setup);
    o.robot_rotation_sigma = a.rotation_sigma;
    o.robot_translation_sigma = a.translation_sigma;
    out.robot_accuracy_estimated = true;
    out.pixel_sigma = a.pixel_sigma;
  }
  out.robot_accuracy = {o.robot_rotation_sigma / deg, o.robot_translation_sigma * L};
  const ImageRefinementResult ir = refine_image(X0, Y0, obs, points, cam0, setup, o);
  // Corners that the target's geometry and the intrinsics cannot explain (corners out of order,
  // far wrong intrinsics): no image-level answer to give.
  constexpr double max_robust_scale_px = 20;
  if (!(ir.robust_scale_px <= max_robust_scale_px) || !ir.X.t.allFinite() || !ir.Y.t.allFinite()) {
    fallback = "the corners do not fit the target's points and the camera's intrinsics (robust scale " +
               short_number(ir.robust_scale_px) + " px): the pose criterion is used; check target.square and " +
               "camera";
    return pose;
  }
  Refined r = pose;
  r.X = ir.X;
  r.Y = ir.Y;
  r.iterations += ir.iterations;
  r.uncertainty.reset();
  r.X_covariance.reset();
  // Each block the larger of the model's and the frame-robust estimate, as the pose criterion's.
  if (ir.X_covariance) set_uncertainty(r, *ir.X_covariance, ir.X_covariance_frames.value_or(*ir.X_covariance), L, opt);
  out.rms_px = ir.rms_px;
  out.robust_scale_px = ir.robust_scale_px;
  out.corners = ir.corners;
  out.iterations = ir.iterations;
  for (std::size_t i = 0; i < obs.size(); ++i)
    out.frames.push_back({obs[i].index, ir.frame_rms_px[i], ir.frame_rms_px[i] > 3 * ir.robust_scale_px});
  if (ic.refine_intrinsics) {
    const CameraModel::Parameters v = ir.camera.parameters();
    out.intrinsics.emplace(v.begin(), v.end());
    if (ir.camera_covariance) {
      out.intrinsics_sigma.emplace();
      for (Eigen::Index k = 0; k < v.size(); ++k)
        out.intrinsics_sigma->push_back(std::sqrt(std::max(0.0, (*ir.camera_covariance)(k, k))));
    }
  }
  fit = std::move(out);
  return r;
}

/// Stage 5: the figures of the result in the session's unit: the final system and its
/// residuals, per-frame errors (Table 1, Fig. 2), the motion views and the verdict.
void report_result(CalibrationResult& res, const PreparedFrames& p, const MotionSet& ms, const Inliers& in,
                   const Refined& r, const std::vector<Observation>& good, Setup setup, const CalibrationOptions& opt,
                   const InputDiagnosis& diagnosis) {
  const double L = p.L;
  const auto& frames = p.frames;
  const auto& motions = ms.motions;
  res.singular_values.assign(in.linear.singular_values.begin(), in.linear.singular_values.end());
  res.condition_number = in.linear.condition_number;
  double sr = 0, st = 0;
  std::size_t n_in = 0;
  for (auto j : ms.sel.motions) {
    const auto e = motion_residual(r.X, motions[j]);
    if (e.rotation <= in.rotation_threshold && e.translation <= in.translation_threshold) {
      ++n_in;
      sr += e.rotation * e.rotation;
      st += e.translation * e.translation;
    }
  }
  res.motions_preselected = motions.size();
  res.pairs_selected = ms.sel.pairs.size();
  res.motions_selected = ms.sel.motions.size();
  res.motions_inlier = n_in;
  res.rotation_rms_deg = n_in ? std::sqrt(sr / double(n_in)) / deg : 0;
  res.translation_rms = n_in ? std::sqrt(st / double(n_in)) * L : 0;
  res.rotation_threshold_deg = in.rotation_threshold / deg;
  res.translation_threshold = in.translation_threshold * L;
  res.ransac_samples = in.ransac_samples;
  res.refinement_iterations = r.iterations;
  res.frame_rotation_scale = r.frame_rotation_scale;
  res.frame_translation_scale = r.frame_translation_scale * L;
  res.uncertainty = r.uncertainty;
  res.X_covariance = r.X_covariance;
  res.frame_noise = r.frame_noise;
  res.prior = r.prior;

  res.X = r.X.scaled(L);
  res.Y = r.Y.scaled(L);
  std::vector<Observation> unit_frames(frames);
  for (auto& f : unit_frames) {
    f.base_T_hand.t *= L;
    f.camera_T_target->t *= L;
  }
  std::unique_ptr<bool[]> rej(new bool[frames.size()]);
  for (std::size_t j = 0; j < frames.size(); ++j) rej[j] = in.rejected[j];
  res.frame_errors = frame_errors(unit_frames, std::span<const bool>(rej.get(), frames.size()), res.X, res.Y, setup);
  for (std::size_t j = 0; j < frames.size(); ++j)
    (in.rejected[j] ? res.frames_rejected : res.frames_used).push_back(frames[j].index);

  // Motion views: every selected motion, plus an even subset of the others (at most 5000 in all).
  std::vector<char> is_sel(motions.size(), 0), is_in(motions.size(), 0);
  for (auto j : ms.sel.motions) is_sel[j] = 1;
  for (auto j : in.motions) is_in[j] = 1;
  const std::size_t others = motions.size() - ms.sel.motions.size();
  const std::size_t stride = others > 5000 ? others / 5000 + 1 : 1;
  std::size_t seen_other = 0;
  res.motions.reserve(ms.sel.motions.size() + std::min<std::size_t>(others, 5000) + 1);
  for (std::uint32_t j = 0; j < motions.size(); ++j) {
    if (!is_sel[j] && (seen_other++ % stride) != 0) continue;
    const auto& m = motions[j];
    res.motions.push_back({frames[m.i].index, frames[m.k].index, m.camera_axis, m.camera_angle / deg, true,
                           is_sel[j] != 0, is_in[j] != 0});
  }
  // The verdict (hec.quality) on the motions used and the covariance of X.
  QualityInputs qi;
  qi.setup = setup;
  qi.tolerance = opt.tolerance;
  qi.X_rotation = r.X.q;
  qi.X_covariance = res.X_covariance;
  for (auto j : in.motions) {
    qi.camera_axes.push_back(motions[j].camera_axis);
    qi.camera_angles.push_back(motions[j].camera_angle);
  }
  qi.frames_rejected = res.frames_rejected;
  qi.frames_used = res.frames_used.size();
  qi.condition_number = res.condition_number;
  qi.noise = noise_split(good, r.X, r.Y, setup, r.frame_rotation_scale, r.frame_translation_scale);
  qi.input_findings = diagnosis.findings;
  if (res.X_covariance)
    for (const auto& point : opt.points)
      res.point_uncertainty.push_back(point_uncertainty(res.X, *res.X_covariance, point));
  qi.points = res.point_uncertainty;
  qi.prior = res.prior;
  res.quality = assess_quality(qi);
}

}  // namespace

namespace {

/// Stages 2 to 5 on the prepared frames.
CalibrationResult solve(const PreparedFrames& p, std::span<const Observation> frames_in, Setup setup,
                        const CalibrationOptions& opt, const Progress& report, const InputDiagnosis& diagnosis) {
  report("relative motions", 0);
  MotionSet ms = build_and_select(p.frames, setup, opt);
  report("pair selection", 0.2);
  ms.sel = select(ms.motions, opt.method, opt);
  const Inliers in = robust_inliers(ms, p.frames.size(), opt, p.L, report);
  std::vector<Observation> good;
  for (std::size_t j = 0; j < p.frames.size(); ++j)
    if (!in.rejected[j]) good.push_back(p.frames[j]);
  if (opt.refine) report("refinement", 0.8);
  Refined r = refine_with_uncertainty(in.linear.X, good, setup, opt, p.L);
  CalibrationResult res;
  if (opt.image && opt.refine) {
    report("image refinement", 0.9);
    r = refine_on_image(r, good, frames_in, *opt.image, setup, opt, p.L, res.image, res.image_fallback);
  } else if (opt.image) {
    res.image_fallback = "refinement is off: the linear estimate is reported";
  }
  res.setup = setup;
  res.frames_skipped = p.skipped;
  res.motions_total = p.frames.size() * (p.frames.size() - 1) / 2;
  report_result(res, p, ms, in, r, good, setup, opt, diagnosis);
  return res;
}

}  // namespace

CalibrationResult calibrate(std::span<const Observation> frames_in, Setup setup, const CalibrationOptions& opt,
                            const Progress& progress) {
  const Progress report = [&](std::string_view stage, double f) {
    if (progress) progress(stage, f);
  };
  check_options(opt);
  const PreparedFrames p = prepare_frames(frames_in);
  // The input doctor before the solve: when the data as given cannot be solved, its findings name
  // the likely cause.
  InputDiagnosis diagnosis = diagnose_input(frames_in, setup, opt.diagnosis);
  try {
    CalibrationResult res = solve(p, frames_in, setup, opt, report, diagnosis);
    res.input = std::move(diagnosis);
    report("done", 1);
    return res;
  } catch (const CalibrationError& e) {
    if (diagnosis.findings.empty()) throw;
    throw CalibrationError(e.kind(), e.what(), diagnosis.findings);
  }
}

std::optional<CalibrationResult::CriterionChoice> choose_criterion_by_held_out_frames(
    std::span<const Observation> frames, Setup setup, const CalibrationOptions& options, HeldOutCandidates candidates) {
  if (!options.image || options.image->corners.size() != frames.size()) return std::nullopt;
  const ImageCriterion& ic = *options.image;
  std::vector<std::size_t> with_corners;
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (!ic.corners[i].empty() && frames[i].camera_T_target) with_corners.push_back(i);
  if (with_corners.size() < 4) return std::nullopt;
  // The candidates: the pose criterion (no image criterion), the image criterion as asked, and
  // with exact hand poses.
  std::vector<std::optional<ImageCriterion>> variants;
  if (candidates.pose) variants.emplace_back();
  variants.emplace_back(ic);
  const bool hand = candidates.exact_hand && !ic.robot_accuracy;
  if (hand) {
    variants.emplace_back(ic);
    variants.back()->robot_accuracy = PoseAccuracy{0, 0};
  }
  constexpr std::size_t max_folds = 10;
  const std::size_t folds = std::min(with_corners.size(), max_folds);
  const std::vector<Eigen::Vector3d> points(ic.target_points.begin(), ic.target_points.end());
  CalibrationOptions quiet = options;
  quiet.diagnosis.enabled = false;                             // the input doctor has spoken on the whole session
  std::vector<std::vector<double>> frame_px(variants.size());  // per held-out frame, its corners' RMS error
  int calibrations = 0;
  // Each frame's corners as pixels, for predicting it when it is left out.
  std::vector<ImageObservation> seen(frames.size());
  for (const std::size_t i : with_corners) seen[i] = image_observation(frames[i], ic, i, points);
  for (std::size_t fold = 0; fold < folds; ++fold) {
    std::vector<bool> held(frames.size(), false);
    for (std::size_t k = fold; k < with_corners.size(); k += folds) held[with_corners[k]] = true;
    std::vector<Observation> train;
    std::vector<std::vector<std::array<double, 2>>> corners;
    std::vector<std::vector<int>> corner_ids;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      if (held[i]) continue;
      train.push_back(frames[i]);
      corners.push_back(ic.corners[i]);
      if (i < ic.corner_ids.size()) corner_ids.push_back(ic.corner_ids[i]);
    }
    // Each candidate's held-out frames: their corners' RMS error.
    std::vector<std::vector<double>> fold_px(variants.size());
    bool ok = true;
    for (std::size_t c = 0; c < variants.size() && ok; ++c) {
      CalibrationOptions o = quiet;
      o.image = variants[c];
      if (o.image) o.image->corners = corners, o.image->corner_ids = corner_ids;
      CalibrationResult r;
      try {
        r = calibrate(train, setup, o);
      } catch (const CalibrationError&) {
        ok = false;
        continue;
      }
      if (variants[c] && !r.image) {
        ok = false;
        continue;
      }
      const CameraModel cam = r.image && r.image->intrinsics
                                  ? CameraModel::from_parameters(Eigen::Map<const Eigen::VectorXd>(
                                        r.image->intrinsics->data(), Eigen::Index(r.image->intrinsics->size())))
                                  : CameraModel{ic.fx, ic.fy, ic.cx, ic.cy, ic.distortion, ic.rational_distortion};
      for (std::size_t i = 0; i < frames.size(); ++i) {
        if (!held[i]) continue;
        std::vector<Eigen::Vector2d> res;
        image_residuals(r.X, r.Y, seen[i], points, cam, setup, res, nullptr);
        double sum = 0;
        for (const auto& e : res) sum += e.squaredNorm();
        fold_px[c].push_back(std::sqrt(sum / double(res.size())));
      }
    }
    if (!ok) continue;
    ++calibrations;
    for (std::size_t c = 0; c < variants.size(); ++c)
      frame_px[c].insert(frame_px[c].end(), fold_px[c].begin(), fold_px[c].end());
  }
  if (frame_px[0].empty()) return std::nullopt;
  CalibrationResult::CriterionChoice choice;
  constexpr double significance = 0.05;  // of the sign test that overrides a default
  // The median: a held-out frame whose own hand pose is a spike is mispredicted by all.
  std::size_t c = 0;
  choice.pose_compared = candidates.pose;
  choice.pose_px = candidates.pose ? median(frame_px[c++]) : std::numeric_limits<double>::quiet_NaN();
  choice.image_px = median(frame_px[c++]);
  choice.frames = int(frame_px[0].size());
  choice.folds = calibrations;
  if (hand) {
    CalibrationResult::ImageFit::HandChoice h;
    h.corrections_px = choice.image_px;
    h.exact_px = median(frame_px[c]);
    const std::vector<double>& corrected = frame_px[c - 1];
    for (std::size_t i = 0; i < corrected.size(); ++i) h.exact_better += frame_px[c][i] < corrected[i] ? 1 : 0;
    h.p_value = binomial_half_survival(h.exact_better, int(corrected.size()));
    h.exact = h.exact_px < h.corrections_px && h.p_value < significance;
    h.frames = choice.frames;
    h.folds = choice.folds;
    choice.image_px = h.exact ? h.exact_px : h.corrections_px;
    choice.hand = h;
  }
  if (candidates.pose) {
    const std::vector<double>& image = frame_px[hand && choice.hand->exact ? 2 : 1];
    for (std::size_t i = 0; i < image.size(); ++i) choice.pose_better += frame_px[0][i] < image[i] ? 1 : 0;
    choice.p_value = binomial_half_survival(choice.pose_better, int(image.size()));
  }
  choice.image = !candidates.pose || !(choice.pose_px < choice.image_px && choice.p_value < significance);
  return choice;
}

CalibrationResult calibrate(std::span<const Eigen::Matrix4d> base_T_hand,
                            std::span<const Eigen::Matrix4d> camera_T_target, Setup setup,
                            const CalibrationOptions& options, std::span<const int> frame_index) {
  if (base_T_hand.size() != camera_T_target.size())
    fail(CalibrationError::Kind::invalid_input, "base_T_hand has " + std::to_string(base_T_hand.size()) +
                                                    " poses but camera_T_target " +
                                                    std::to_string(camera_T_target.size()));
  if (!frame_index.empty() && frame_index.size() != base_T_hand.size())
    fail(CalibrationError::Kind::invalid_input, "frame_index has " + std::to_string(frame_index.size()) +
                                                    " entries for " + std::to_string(base_T_hand.size()) + " poses");
  // Exported numbers are rounded: a rotation printed with 6 decimals is not exactly orthonormal.
  // What rounding explains is taken as the nearest rotation (and said so once, in a note); a
  // scale, a shear or a reflection is refused.
  std::size_t projected = 0;
  double worst = 0;
  auto rigid = [&](const Eigen::Matrix4d& m, std::size_t i, const char* name) {
    const std::string where = std::string(name) + "[" + std::to_string(i) + "]";
    if (!m.allFinite()) fail(CalibrationError::Kind::invalid_input, where + ": non-finite entries");
    const NearestRotation n = nearest_rotation(m.topLeftCorner<3, 3>());
    if (n.determinant <= 0)
      fail(CalibrationError::Kind::invalid_input, where + ": the upper-left 3x3 block is not a rotation (determinant " +
                                                      short_number(n.determinant) +
                                                      (n.determinant < 0 ? ": a reflection)" : ")"));
    if (!is_near_rotation(n))
      fail(CalibrationError::Kind::invalid_input,
           where + ": the upper-left 3x3 block is not a rotation (|R^T R - I| = " +
               short_number(n.orthogonality_error) + ": a scale or a shear, more than rounding explains)");
    if (!(m.row(3) == Eigen::RowVector4d(0, 0, 0, 1)))
      fail(CalibrationError::Kind::invalid_input, where + ": the last row is not 0 0 0 1");
    if (n.orthogonality_error > 1e-9) {
      ++projected;
      worst = std::max(worst, n.orthogonality_error);
    }
    return Pose{Quat::from_matrix(n.R), m.topRightCorner<3, 1>()};
  };
  std::vector<Observation> frames;
  frames.reserve(base_T_hand.size());
  for (std::size_t i = 0; i < base_T_hand.size(); ++i)
    frames.push_back({frame_index.empty() ? static_cast<int>(i) : frame_index[i],
                      rigid(base_T_hand[i], i, "base_T_hand"), rigid(camera_T_target[i], i, "camera_T_target")});
  CalibrationResult r = calibrate(frames, setup, options);
  if (projected) {
    QualityFinding note;
    note.code = "rotations_projected";
    note.text = std::to_string(projected) + " of the " + std::to_string(2 * frames.size()) +
                " rotation matrices were orthonormal only to rounding (|R^T R - I| up to " + short_number(worst) +
                "): the nearest rotations were used";
    r.quality.findings.push_back(std::move(note));
  }
  return r;
}

}  // namespace hec
