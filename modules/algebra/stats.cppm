// hec.stats: the robust statistics the pipeline shares: quantiles, medians and the Maxwell
// distribution of the length of a 3D isotropic Gaussian error.
module;
#include <algorithm>
#include <cstddef>
#include <vector>
export module hec.stats;

export namespace hec {

/// Value at quantile p in [0, 1]; reorders v (nth_element). 0 for an empty v.
double quantile(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::size_t>(std::min<double>(double(v.size() - 1), p * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

/// The median (the upper one of an even count); v is taken by value.
double median(std::vector<double> v) { return quantile(v, 0.5); }

/// For a 3D isotropic Gaussian error of scale sigma, the error's length follows a Maxwell
/// distribution: its 25 % quantile is 1.10 sigma, its median 1.54 sigma.
inline constexpr double maxwell_q25 = 1.102, maxwell_median = 1.538;

}  // namespace hec
