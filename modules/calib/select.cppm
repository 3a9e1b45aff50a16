// hec.select: choosing movement pairs whose camera rotation axes are far from parallel
// (Schmidt et al. 2003, section 4.1, eq. 10 and 11). The rating of two motions ij and kl is
// s = |a_ij . a_kl| (eq. 10); the selected set M of a requested size minimises the sum of the
// ratings (eq. 11), i.e. it holds the pairs with the smallest ratings.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <queue>
#include <span>
#include <vector>
export module hec.select;

export import hec.quat;

export namespace hec {

/// Two motions (indices into the motion list, first < second) and their rating.
struct MotionPair {
  std::uint32_t first = 0, second = 0;
  double rating = 0;  ///< |a_first . a_second|, 0 = orthogonal axes (best), 1 = parallel
  friend bool operator==(const MotionPair&, const MotionPair&) = default;
};

/// The total order used by both selections: rating, then indices. Ties are thus broken the
/// same way everywhere, so brute force and the scalable search return identical sets.
constexpr bool pair_less(const MotionPair& a, const MotionPair& b) {
  if (a.rating != b.rating) return a.rating < b.rating;
  if (a.first != b.first) return a.first < b.first;
  return a.second < b.second;
}

/// Eq. 10: s = |a . b|. Always called with the lower motion index first (bit-identical results).
double pair_rating(const Vector3<double>& a, const Vector3<double>& b) { return std::abs(a.dot(b)); }

/// Number of pairs for a fraction of all m(m-1)/2 pairs, at least 1 when any pair exists.
std::size_t pair_budget(std::size_t motion_count, double fraction) {
  const double all = 0.5 * double(motion_count) * double(motion_count > 0 ? motion_count - 1 : 0);
  return all <= 0 ? 0 : std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(all * fraction)));
}

namespace detail {
/// Keeps the `count` smallest pairs under pair_less (a bounded max-heap).
class BestPairs {
 public:
  explicit BestPairs(std::size_t count) : count_(count) {}
  bool full() const { return heap_.size() >= count_; }
  const MotionPair& worst() const { return heap_.front(); }
  void offer(const MotionPair& p) {
    if (count_ == 0) return;
    if (!full()) {
      heap_.push_back(p);
      std::push_heap(heap_.begin(), heap_.end(), pair_less);
    } else if (pair_less(p, heap_.front())) {
      std::pop_heap(heap_.begin(), heap_.end(), pair_less);
      heap_.back() = p;
      std::push_heap(heap_.begin(), heap_.end(), pair_less);
    }
  }
  std::vector<MotionPair> sorted() && {
    std::sort_heap(heap_.begin(), heap_.end(), pair_less);
    return std::move(heap_);
  }

 private:
  std::size_t count_;
  std::vector<MotionPair> heap_;
};
}  // namespace detail

/// Exact selection by enumerating all m(m-1)/2 pairs (the paper's O(m^2) procedure).
/// Returns the `count` best pairs in ascending pair_less order.
std::vector<MotionPair> select_pairs_brute_force(std::span<const Vector3<double>> axes, std::size_t count) {
  detail::BestPairs best(count);
  const auto m = static_cast<std::uint32_t>(axes.size());
  for (std::uint32_t a = 0; a < m; ++a)
    for (std::uint32_t b = a + 1; b < m; ++b) best.offer({a, b, pair_rating(axes[a], axes[b])});
  return std::move(best).sorted();
}

/// Exact selection without enumerating all pairs: axes are bucketed on the hemisphere (a and
/// -a alike), each bucket gets a centre and an angular radius, and bucket pairs are visited in
/// increasing order of a lower bound on |a . b| for their members; the search stops once that
/// bound exceeds the worst pair kept. Returns the same set as select_pairs_brute_force.
std::vector<MotionPair> select_pairs_scalable(std::span<const Vector3<double>> axes, std::size_t count) {
  const auto m = static_cast<std::uint32_t>(axes.size());
  if (m < 2 || count == 0) return {};
  // Equal-area grid on the upper hemisphere: bands of equal height in z, 2*bands sectors each.
  const std::size_t target_buckets = std::clamp<std::size_t>(m / 64, 1, 1024);
  const int bands = std::max(1, static_cast<int>(std::lround(std::sqrt(double(target_buckets) / 2))));
  const int sectors = 2 * bands;
  std::vector<std::vector<std::uint32_t>> members(std::size_t(bands) * sectors);
  for (std::uint32_t i = 0; i < m; ++i) {
    Vector3<double> a = axes[i];
    if (a.z() < 0) a = -a;  // hemisphere: the rating ignores the sign
    const int band = std::min(bands - 1, static_cast<int>(a.z() * bands));
    double phi = std::atan2(a.y(), a.x());
    if (phi < 0) phi += 2 * std::numbers::pi;
    const int sector = std::min(sectors - 1, static_cast<int>(phi / (2 * std::numbers::pi) * sectors));
    members[std::size_t(band) * sectors + sector].push_back(i);
  }
  struct Bucket {
    Vector3<double> centre;
    double radius;
    const std::vector<std::uint32_t>* members;
  };
  std::vector<Bucket> buckets;
  for (const auto& mem : members) {
    if (mem.empty()) continue;
    Vector3<double> c = Vector3<double>::Zero();
    for (auto i : mem) c += axes[i].z() < 0 ? Vector3<double>(-axes[i]) : axes[i];
    c.normalize();
    double radius = 0;
    for (auto i : mem) radius = std::max(radius, std::acos(std::min(1.0, std::abs(c.dot(axes[i])))));
    // Padded: acos near 1 loses up to ~1.5e-8 rad, and the bound must never be too high.
    buckets.push_back({c, radius + 1e-7, &mem});
  }
  // Lower bound of |a . b| over all member pairs of two buckets.
  struct BucketPair {
    double bound;
    std::uint32_t p, q;
  };
  std::vector<BucketPair> bucket_pairs;
  bucket_pairs.reserve(buckets.size() * (buckets.size() + 1) / 2);
  const double half_pi = std::numbers::pi / 2;
  for (std::uint32_t p = 0; p < buckets.size(); ++p) {
    for (std::uint32_t q = p; q < buckets.size(); ++q) {
      if (p == q && buckets[p].members->size() < 2) continue;
      // delta(a, b) = acos|a . b| is a metric on axes-up-to-sign, so by the triangle
      // inequality delta(a, b) <= delta(c_p, c_q) + r_p + r_q for members a, b; |a . b| =
      // cos(delta) is then at least the cosine of that (0 once it reaches pi/2).
      const double d = std::acos(std::min(1.0, std::abs(buckets[p].centre.dot(buckets[q].centre))));
      const double bound = std::cos(std::min(half_pi, d + buckets[p].radius + buckets[q].radius));
      bucket_pairs.push_back({std::max(0.0, bound - 1e-12), p, q});  // padded against rounding
    }
  }
  std::sort(bucket_pairs.begin(), bucket_pairs.end(),
            [](const BucketPair& a, const BucketPair& b) { return a.bound < b.bound; });
  detail::BestPairs best(count);
  for (const auto& bp : bucket_pairs) {
    if (best.full() && bp.bound > best.worst().rating) break;  // no member pair can do better
    const auto& P = *buckets[bp.p].members;
    const auto& Q = *buckets[bp.q].members;
    if (bp.p == bp.q) {
      for (std::size_t a = 0; a < P.size(); ++a)
        for (std::size_t b = a + 1; b < P.size(); ++b) {
          const auto i = std::min(P[a], P[b]), k = std::max(P[a], P[b]);
          best.offer({i, k, pair_rating(axes[i], axes[k])});
        }
    } else {
      for (auto pa : P)
        for (auto qb : Q) {
          const auto i = std::min(pa, qb), k = std::max(pa, qb);
          best.offer({i, k, pair_rating(axes[i], axes[k])});
        }
    }
  }
  return std::move(best).sorted();
}

/// Temporal order: consecutive motions (0,1), (1,2), ... as pairs, the paper's failure case.
std::vector<MotionPair> consecutive_pairs(std::span<const Vector3<double>> axes) {
  std::vector<MotionPair> out;
  for (std::uint32_t a = 0; a + 1 < axes.size(); ++a) out.push_back({a, a + 1, pair_rating(axes[a], axes[a + 1])});
  return out;
}

}  // namespace hec
