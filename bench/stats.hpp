// Small statistics for reporting, shared by the benchmark's studies: the median of an even
// count is the mean of the middle two, and none gives NaN (the pipeline's hec::median, in
// hec.stats, takes the upper middle one and gives 0).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

namespace hec::bench {

/// Median (mean of the middle two for an even count); NaN for none.
inline double median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// Mean; NaN for none.
inline double mean(const std::vector<double>& v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

/// Sample standard deviation (n - 1); NaN for fewer than 2.
inline double sample_sd(const std::vector<double>& v) {
  if (v.size() < 2) return std::numeric_limits<double>::quiet_NaN();
  const double m = mean(v);
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / double(v.size() - 1));
}

/// Root mean square; NaN for none.
inline double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(s / double(v.size()));
}

/// Two-sided exact sign-flip (paired permutation) test of "the paired differences d have mean 0":
/// the share of the 2^n sign assignments whose |sum| is at least |sum d|. For n up to 20; NaN
/// for none or more. With n = 8 the smallest possible value is 2/256 = 0.008.
inline double sign_flip_p(const std::vector<double>& d) {
  const std::size_t n = d.size();
  if (n == 0 || n > 20) return std::numeric_limits<double>::quiet_NaN();
  double observed = 0;
  for (double x : d) observed += x;
  observed = std::abs(observed) * (1 - 1e-12);  // (rounding: the observed assignment itself counts)
  std::uint64_t at_least = 0;
  const std::uint64_t all = std::uint64_t(1) << n;
  for (std::uint64_t signs = 0; signs < all; ++signs) {
    double sum = 0;
    for (std::size_t k = 0; k < n; ++k) sum += (signs >> k & 1) ? -d[k] : d[k];
    at_least += std::abs(sum) >= observed;
  }
  return double(at_least) / double(all);
}

/// 95 % bootstrap interval of rms(b) / rms(a) over paired samples (the same indices drawn for
/// both; 2000 resamples, a fixed seed). NaNs for fewer than 2 pairs.
inline std::pair<double, double> rms_ratio_interval(const std::vector<double>& a, const std::vector<double>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (n < 2) return {nan, nan};
  std::mt19937 rng(12345);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<double> ratios;
  for (int k = 0; k < 2000; ++k) {
    double sa = 0, sb = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t j = pick(rng);
      sa += a[j] * a[j];
      sb += b[j] * b[j];
    }
    if (sa > 0) ratios.push_back(std::sqrt(sb / sa));
  }
  if (ratios.empty()) return {nan, nan};
  std::sort(ratios.begin(), ratios.end());
  const auto at = [&](double q) { return ratios[std::size_t(q * double(ratios.size() - 1) + 0.5)]; };
  return {at(0.025), at(0.975)};
}

}  // namespace hec::bench
