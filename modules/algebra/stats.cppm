// hec.stats: the robust statistics the pipeline shares: quantiles, medians and the Maxwell
// distribution of the length of a 3D isotropic Gaussian error; the chi-square and F tests of
// `hec check` and of a prior.
module;
#include <algorithm>
#include <cmath>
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

/// The survival function of the chi-square distribution with an even number of degrees of
/// freedom k: P(chi2_k > x) = exp(-x/2) sum_{j < k/2} (x/2)^j / j!.
double chi_square_survival_even(double x, int k) {
  if (!(x > 0)) return 1;
  double term = 1, sum = 1;
  for (int j = 1; j < k / 2; ++j) {
    term *= (x / 2) / j;
    sum += term;
  }
  return std::min(1.0, std::exp(-x / 2 + std::log(sum)));
}

/// The x at which chi_square_survival_even(x, k) = p (bisection; p in (0, 1)).
double chi_square_quantile_even(double p, int k) {
  double lo = 0, hi = 10.0 * k + 100;
  while (chi_square_survival_even(hi, k) > p) hi *= 2;
  for (int it = 0; it < 200; ++it) {
    const double mid = (lo + hi) / 2;
    (chi_square_survival_even(mid, k) > p ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

/// The survival function of Fisher's F distribution with even degrees of freedom d1, d2:
/// P(F > f) = I_x(d2/2, d1/2) at x = d2 / (d2 + d1 f), the regularized incomplete beta function
/// for whole a = d2/2, b = d1/2: P(Binomial(a + b - 1, x) >= a).
double f_survival_even(double f, int d1, int d2) {
  if (!(f > 0)) return 1;
  const int a = d2 / 2, b = d1 / 2, m = a + b - 1;
  const double x = double(d2) / (double(d2) + double(d1) * f);
  double sum = 0;
  for (int k = a; k <= m; ++k)
    sum += std::exp(std::lgamma(m + 1.0) - std::lgamma(k + 1.0) - std::lgamma(m - k + 1.0) + k * std::log(x) +
                    (m - k) * std::log1p(-x));
  return std::min(1.0, sum);
}

/// P(Binomial(n, 1/2) >= k): the one-sided sign test's p-value for k of n paired comparisons
/// going one way.
double binomial_half_survival(int k, int n) {
  if (k <= 0) return 1;
  double sum = 0;
  for (int i = k; i <= n; ++i)
    sum += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) - n * std::log(2.0));
  return std::min(1.0, sum);
}

}  // namespace hec
