// Small statistics for reporting, shared by the benchmark's studies: the median of an even
// count is the mean of the middle two, and none gives NaN (the pipeline's hec::median, in
// hec.stats, takes the upper middle one and gives 0).
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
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

/// Root mean square; NaN for none.
inline double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? std::numeric_limits<double>::quiet_NaN() : std::sqrt(s / double(v.size()));
}

}  // namespace hec::bench
