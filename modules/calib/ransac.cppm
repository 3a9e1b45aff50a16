// hec.ransac: RANSAC over movement pairs (Schmidt et al. 2003, section 4.2). Each sample is one
// selected movement pair (e = 2 motions), solved with Daniilidis; a motion is consistent when
// the transform maps its robot motion onto its camera motion within the thresholds. The number
// of samples follows P = 1 - (1 - (1 - eps)^e)^N, with eps learnt as the best consensus grows.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>
export module hec.ransac;

export import hec.daniilidis;
export import hec.select;
import hec.stats;

export namespace hec {

struct RansacOptions {
  std::optional<double> rotation_threshold;     ///< radians; empty: from the data
  std::optional<double> translation_threshold;  ///< length; empty: from the data
  double confidence = 0.99;                     ///< P of the sample-count formula
  std::uint64_t seed = 1;
  std::size_t max_samples = 2000;
};

struct RansacResult {
  Pose X;
  std::vector<std::uint32_t> inliers;  ///< motion indices, ascending
  double rotation_threshold = 0, translation_threshold = 0;
  std::size_t samples = 0;
};

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
/// Inliers lie within 4 sigma (99.9 % of a Maxwell-distributed error length, hec.stats).
constexpr double inlier_sigmas = 4.0;

/// Motions on which phase 1 scores its samples (an evenly spread subset of the candidates).
constexpr std::size_t scoring_motions = 300;

/// Floors keep noise-free data from getting a zero threshold.
constexpr double min_rotation_threshold = 1e-9, min_translation_threshold = 1e-9;

/// Deterministic index in [0, n) from the raw 64-bit engine (identical in every standard library).
std::uint32_t draw(std::mt19937_64& rng, std::size_t n) { return static_cast<std::uint32_t>(rng() % n); }
}  // namespace hec::detail

export namespace hec {

/// Robust estimate over the motions in `candidates` (indices into `motions`), sampling from
/// `pairs` (whose indices also refer to `motions`). Precondition: pairs is not empty.
RansacResult ransac_hand_eye(std::span<const RelativeMotion> motions, std::span<const MotionPair> pairs,
                             std::span<const std::uint32_t> candidates, const RansacOptions& opt) {
  std::mt19937_64 rng(opt.seed);
  RansacResult best;
  // Residuals as monotone stand-ins (MotionResidualSquares): consensus compares them with the
  // thresholds mapped the same way, and quantiles of them map back to the residuals' quantiles.
  using Sq = MotionResidualSquares;
  auto residuals = [&](const Pose& X, std::span<const std::uint32_t> idx, std::vector<double>& r,
                       std::vector<double>& t) {
    r.resize(idx.size());
    t.resize(idx.size());
    const MotionResidualSquaresOf residual_of(X);
    for (std::size_t j = 0; j < idx.size(); ++j) {
      const auto e = residual_of(motions[idx[j]]);
      r[j] = e.rotation_half_sin2;
      t[j] = e.translation2;
    }
  };
  // (They reorder their argument: r and t are scratch, filled again before every use.)
  auto rotation_quantile = [](std::vector<double>& r, double p) { return Sq::angle_of(quantile(r, p)); };
  auto translation_quantile = [](std::vector<double>& t, double p) { return std::sqrt(quantile(t, p)); };
  auto sample_model = [&](const MotionPair& p) { return solve_daniilidis_pair(motions[p.first], motions[p.second]); };
  std::vector<double> r, t;
  double thr_r = opt.rotation_threshold.value_or(0), thr_t = opt.translation_threshold.value_or(0);

  // Phase 1 (only when a threshold is to be found): least-quantile scoring of samples, then the
  // scale of the best one's residuals. The 25 % quantile tolerates up to 75 % outlying motions.
  if (!opt.rotation_threshold || !opt.translation_threshold) {
    // A fixed, evenly spread subset keeps scoring cheap: the quantile of its residuals is
    // within about 5 % of that over all candidates, enough to rank samples and to start the
    // threshold that the rounds at the end set from all inliers.
    std::vector<std::uint32_t> scoring;
    const std::size_t n_scoring = std::min(candidates.size(), detail::scoring_motions);
    for (std::size_t j = 0; j < n_scoring; ++j) scoring.push_back(candidates[j * candidates.size() / n_scoring]);
    const MotionResidualTable scoring_table(motions, scoring);
    struct Scored {
      Pose X;
      double qr, qt;
    };
    std::vector<Scored> scored;
    const std::size_t n_samples = std::min<std::size_t>(pairs.size(), 100);
    // A pair drawn again scores as before: its entry is repeated rather than recomputed (with a
    // few hundred pairs, a fifth of the draws repeat one).
    constexpr std::int32_t unseen = -1, unsolvable = -2;
    std::vector<std::int32_t> scored_at(pairs.size() > 100 ? pairs.size() : 0, unseen);
    for (std::size_t s = 0; s < n_samples; ++s) {
      const std::size_t p = pairs.size() <= 100 ? s : detail::draw(rng, pairs.size());
      if (!scored_at.empty() && scored_at[p] != unseen) {
        if (scored_at[p] != unsolvable) {
          const Scored again = scored[std::size_t(scored_at[p])];
          scored.push_back(again);
        }
        continue;
      }
      const auto sol = sample_model(pairs[p]);
      if (!scored_at.empty()) scored_at[p] = sol ? static_cast<std::int32_t>(scored.size()) : unsolvable;
      if (!sol) continue;
      scoring_table.evaluate(*sol, r, t);
      scored.push_back({*sol, rotation_quantile(r, 0.25), translation_quantile(t, 0.25)});
    }
    best.samples += n_samples;
    if (scored.empty()) return best;
    // Rank by the sum of both quantiles, each relative to its median over the samples, so that
    // neither the length unit nor the rotation/translation balance decides.
    std::vector<double> all_qr, all_qt;
    for (const auto& s : scored) {
      all_qr.push_back(s.qr);
      all_qt.push_back(s.qt);
    }
    const double mr = std::max(quantile(all_qr, 0.5), 1e-300), mt = std::max(quantile(all_qt, 0.5), 1e-300);
    const auto it = std::min_element(scored.begin(), scored.end(), [&](const Scored& a, const Scored& b) {
      return a.qr / mr + a.qt / mt < b.qr / mr + b.qt / mt;
    });
    const double sigma_r = it->qr / maxwell_q25, sigma_t = it->qt / maxwell_q25;
    if (!opt.rotation_threshold) thr_r = std::max(detail::min_rotation_threshold, detail::inlier_sigmas * sigma_r);
    if (!opt.translation_threshold)
      thr_t = std::max(detail::min_translation_threshold, detail::inlier_sigmas * sigma_t);
    best.X = it->X;
  }

  const MotionResidualTable candidate_table(motions, candidates);
  auto consensus = [&](const Pose& X) {
    candidate_table.evaluate(X, r, t);
    const double sq_r = Sq::half_sin2_of(thr_r), sq_t = thr_t * thr_t;
    std::vector<std::uint32_t> in;
    for (std::size_t j = 0; j < candidates.size(); ++j)
      if (r[j] <= sq_r && t[j] <= sq_t) in.push_back(candidates[j]);
    return in;
  };
  // Samples needed for confidence P once a share w of the motions is consistent:
  // N = log(1 - P) / log(1 - w^e), e = 2 motions per sample.
  auto samples_needed = [&](std::size_t inliers) -> std::size_t {
    const double w = double(inliers) / double(candidates.size());
    const double p_good = w * w;
    if (p_good >= 1) return 1;
    if (p_good <= 0) return opt.max_samples;
    return static_cast<std::size_t>(std::ceil(std::log(1 - opt.confidence) / std::log(1 - p_good)));
  };
  std::size_t needed = opt.max_samples;
  if (best.samples > 0) {
    best.inliers = consensus(best.X);
    needed = samples_needed(best.inliers.size());
  }

  // Phase 2: classic RANSAC with the adaptive sample count.
  for (std::size_t s = 0; s < std::min(needed, opt.max_samples); ++s) {
    const auto sol = sample_model(pairs[detail::draw(rng, pairs.size())]);
    ++best.samples;
    if (!sol) continue;
    auto in = consensus(*sol);
    if (in.size() > best.inliers.size()) {
      best.inliers = std::move(in);
      best.X = *sol;
      needed = samples_needed(best.inliers.size());
    }
  }

  // Re-estimate from the whole consensus set; refresh data-driven thresholds from the inliers'
  // median (robust scale), until the set no longer changes.
  for (int round = 0; round < 5 && best.inliers.size() >= 2; ++round) {
    const auto sol = solve_daniilidis(motions, best.inliers);
    if (!sol) break;
    best.X = sol->X;
    if (!opt.rotation_threshold || !opt.translation_threshold) {
      residuals(best.X, best.inliers, r, t);
      if (!opt.rotation_threshold)
        thr_r = std::max(detail::min_rotation_threshold,
                         detail::inlier_sigmas * rotation_quantile(r, 0.5) / maxwell_median);
      if (!opt.translation_threshold)
        thr_t = std::max(detail::min_translation_threshold,
                         detail::inlier_sigmas * translation_quantile(t, 0.5) / maxwell_median);
    }
    auto in = consensus(best.X);
    const bool same = in == best.inliers;
    best.inliers = std::move(in);
    if (same) break;
  }
  best.rotation_threshold = thr_r;
  best.translation_threshold = thr_t;
  return best;
}

}  // namespace hec
