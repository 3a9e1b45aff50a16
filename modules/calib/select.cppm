// hec.select: choosing movement pairs whose camera rotation axes are far from parallel
// (Schmidt et al. 2003, section 4.1, eq. 10 and 11). The rating of two motions ij and kl is
// s = |a_ij . a_kl| (eq. 10); the selected set M of a requested size minimises the sum of the
// ratings (eq. 11), i.e. it holds the pairs with the smallest ratings.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <numbers>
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
/// Written out so that every caller evaluates the same expression, bit for bit.
double pair_rating(const Vector3<double>& a, const Vector3<double>& b) {
  return std::abs(a.x() * b.x() + a.y() * b.y() + a.z() * b.z());
}

/// Number of pairs for a fraction of all m(m-1)/2 pairs, at least 1 when any pair exists.
std::size_t pair_budget(std::size_t motion_count, double fraction) {
  const double all = 0.5 * double(motion_count) * double(motion_count > 0 ? motion_count - 1 : 0);
  return all <= 0 ? 0 : std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(all * fraction)));
}

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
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

/// Axes as coordinate arrays, for ratings of one axis against a range of others in a
/// vectorisable loop.
struct AxisArrays {
  std::vector<float> x, y, z;
  template <typename Range>
  explicit AxisArrays(const Range& axes) {
    x.reserve(axes.size());
    y.reserve(axes.size());
    z.reserve(axes.size());
    for (const auto& a : axes) {
      x.push_back(static_cast<float>(a.x()));
      y.push_back(static_cast<float>(a.y()));
      z.push_back(static_cast<float>(a.z()));
    }
  }
  /// out[b - begin] = |a . axis_b| for b in [begin, end) in single precision (twice the lanes
  /// of double: 8 with AVX2, 4 in wasm SIMD), within fast_rating_margin of pair_rating.
  /// Returns whether any of them is at most `limit`, so that a caller skips the scan of a range
  /// in which no rating can count. (A flag rather than the smallest rating: a floating-point
  /// minimum is not vectorised without fast-math, a comparison mask is.)
#if defined(__x86_64__) && !defined(__EMSCRIPTEN__)
  __attribute__((target_clones("avx2", "default")))
#endif
  bool
  rate(const Vector3<double>& a, std::uint32_t begin, std::uint32_t end, double limit, float* out) const {
    const float ax = static_cast<float>(a.x()), ay = static_cast<float>(a.y()), az = static_cast<float>(a.z());
    // The limit rounded up to float: every rating at most `limit` is at most this one.
    float lim = static_cast<float>(limit);
    if (double(lim) < limit) lim = std::nextafter(lim, std::numeric_limits<float>::infinity());
    const float *px = x.data(), *py = y.data(), *pz = z.data();
    int any = 0;
    for (std::uint32_t b = begin; b < end; ++b) {
      const float r = std::abs(ax * px[b] + ay * py[b] + az * pz[b]);
      out[b - begin] = r;
      any |= r <= lim;
    }
    return any != 0;
  }
};
/// A fast rating above the worst kept one by more than this cannot belong to the set. For unit
/// axes the single-precision rating is off by at most about 3.5e-7: 2^-24 relative rounding of
/// each coordinate (|a.b| changes by at most 2 * 2^-24 |a||b|), three more roundings in the
/// products and sums, and the limit's own rounding to float.
constexpr double fast_rating_margin = 2e-6;
}  // namespace hec::detail

export namespace hec {

/// Exact selection by enumerating all m(m-1)/2 pairs (the paper's O(m^2) procedure).
/// Returns the `count` best pairs in ascending pair_less order. The ratings of one motion
/// against all later ones are computed in a vectorisable pass over coordinate arrays; only
/// those that can enter the kept set are rated again by pair_rating (the exact expression,
/// whatever the compiler does to the fast pass) and offered.
std::vector<MotionPair> select_pairs_brute_force(std::span<const Vector3<double>> axes, std::size_t count) {
  const auto m = static_cast<std::uint32_t>(axes.size());
  if (m < 2 || count == 0) return {};
  const detail::AxisArrays arrays(axes);
  std::vector<float> rating(m);
  // Candidates gathered in a buffer; whenever it holds twice `count`, it is cut to the `count`
  // best (nth_element), whose worst then bounds what can still enter: linear in the number of
  // pairs, also when `count` is a large share of them (a heap would pay log(count) per pair).
  std::vector<MotionPair> kept;
  kept.reserve(2 * std::min<std::size_t>(count, std::size_t(m) * (m - 1) / 2) + 1);
  double limit = std::numeric_limits<double>::infinity();
  auto cut = [&] {
    std::nth_element(kept.begin(), kept.begin() + std::ptrdiff_t(count - 1), kept.end(), pair_less);
    kept.resize(count);
    limit = std::max_element(kept.begin(), kept.end(), pair_less)->rating + detail::fast_rating_margin;
  };
  for (std::uint32_t a = 0; a + 1 < m; ++a) {
    if (!arrays.rate(axes[a], a + 1, m, limit, rating.data())) continue;
    for (std::uint32_t b = a + 1; b < m; ++b) {
      if (rating[b - a - 1] > limit) continue;
      kept.push_back({a, b, pair_rating(axes[a], axes[b])});
      if (kept.size() >= 2 * count) cut();
    }
  }
  if (kept.size() > count) cut();
  std::sort(kept.begin(), kept.end(), pair_less);
  return kept;
}

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
/// An angle in [0, pi) by its cosine and sine, so that angles add without acos and cos:
/// cos(a + b) = cos a cos b - sin a sin b, sin(a + b) = sin a cos b + cos a sin b.
struct Angle {
  double cos = 1, sin = 0;
  /// The angle whose cosine is c in [0, 1] (sin from c; near c = 1 it is exact to about 1e-8).
  static Angle from_cos(double c) {
    c = std::min(1.0, c);
    return {c, std::sqrt(std::max(0.0, 1 - c * c))};
  }
  Angle operator+(const Angle& o) const { return {cos * o.cos - sin * o.sin, sin * o.cos + cos * o.sin}; }
};

/// Lower bounds are lowered by this much, against rounding in their cosines and sines.
constexpr double bound_margin = 1e-12;

/// For members a, b of two balls whose centres are `centres` apart (radii r1, r2):
/// delta(a, b) <= centres + r1 + r2 (triangle inequality of delta(a, b) = acos|a . b|), so
/// |a . b| = cos(delta) >= cos(centres + r1 + r2), or 0 once that sum reaches pi/2. Every term
/// lies in [0, pi/2), so the partial sums stay below pi and a cosine <= 0 means pi/2 is reached.
double rating_lower_bound(Angle centres, const Angle& r1, const Angle& r2) {
  centres = centres + r1;
  if (centres.cos <= 0) return 0;
  centres = centres + r2;
  return std::max(0.0, centres.cos - bound_margin);
}

/// A ball tree over axes-up-to-sign: each node covers a contiguous range of `order` and holds
/// a centre and an angular radius in the metric delta(a, b) = acos|a . b|.
struct AxisTree {
  struct Node {
    Vector3<double> centre;
    Angle radius;
    std::uint32_t begin = 0, end = 0;  // range in `order`
    std::int32_t left = -1, right = -1;
    bool leaf() const { return left < 0; }
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> order;
  std::vector<Vector3<double>> ordered;  ///< the axes (sign-flipped into one hemisphere) in `order`, contiguous
  /// Members per leaf: 128 leaves most of the work to the vectorised single-precision ratings
  /// (which also tell when a member's range needs no scan) and little to the walk. scalable_s of
  /// `hec_bench --probe core`, medians of 3: 1000 frames 15 ms against 22 at 64, 42 at 32 and
  /// 23 at 256; at 100 frames all of 64-256 within the noise (2.4-3.6 ms).
  static constexpr std::uint32_t leaf_size = 128;

  AxisTree(std::span<const Vector3<double>> axes) : order(axes.size()) {
    for (std::uint32_t i = 0; i < axes.size(); ++i) order[i] = i;
    flipped.reserve(axes.size());
    for (const auto& a : axes) flipped.push_back(a.z() < 0 ? Vector3<double>(-a) : a);  // hemisphere
    nodes.reserve(2 * axes.size() / leaf_size + 2);
    build(0, static_cast<std::uint32_t>(axes.size()), axes);
    ordered.reserve(axes.size());
    for (auto j : order) ordered.push_back(flipped[j]);
    arrays = AxisArrays(ordered);
  }
  AxisArrays arrays{std::vector<Vector3<double>>{}};  ///< `ordered` as coordinate arrays

 private:
  std::vector<Vector3<double>> flipped;

  std::int32_t build(std::uint32_t begin, std::uint32_t end, std::span<const Vector3<double>> axes) {
    Node n;
    n.begin = begin;
    n.end = end;
    Vector3<double> c = Vector3<double>::Zero(), lo = Vector3<double>::Constant(2), hi = Vector3<double>::Constant(-2);
    for (std::uint32_t j = begin; j < end; ++j) {
      const Vector3<double>& f = flipped[order[j]];
      c += f;
      lo = lo.cwiseMin(f);
      hi = hi.cwiseMax(f);
    }
    n.centre = c.norm() > 0 ? Vector3<double>(c.normalized()) : Vector3<double>(Vector3<double>::UnitZ());
    double cos_radius = 1;
    for (std::uint32_t j = begin; j < end; ++j)
      cos_radius = std::min(cos_radius, std::abs(n.centre.dot(axes[order[j]])));
    // Padded: an angle from its cosine near 1 is exact only to ~1.5e-8 rad, and a bound must
    // never come out too high. (A radius of pi/2 or more, padded, bounds nothing: cosine <= 0.)
    const double radius = std::acos(cos_radius) + 1e-7;
    n.radius = {std::cos(radius), std::sin(radius)};
    const auto id = static_cast<std::int32_t>(nodes.size());
    nodes.push_back(n);
    if (end - begin > leaf_size) {
      // Split at the median of the coordinate with the widest range.
      int dim = 0;
      (hi - lo).maxCoeff(&dim);
      const std::uint32_t mid = begin + (end - begin) / 2;
      std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                       [&](std::uint32_t a, std::uint32_t b) { return flipped[a][dim] < flipped[b][dim]; });
      const std::int32_t l = build(begin, mid, axes);
      const std::int32_t r = build(mid, end, axes);
      nodes[std::size_t(id)].left = l;
      nodes[std::size_t(id)].right = r;
    }
    return id;
  }
};

/// A rating below which about three times `count` of the m(m-1)/2 pairs lie, from a fixed
/// sample of pairs (the density of |a . b| near 0 times the share wanted); 1 when the share is
/// large or the sample shows no nearly orthogonal pair.
double rating_threshold_estimate(std::span<const Vector3<double>> axes, std::size_t count) {
  const double m = double(axes.size()), share = double(count) / (0.5 * m * (m - 1));
  if (share > 0.05) return 1;
  constexpr int samples = 4096;
  constexpr double near = 0.05;
  std::uint64_t state = 0x9E3779B97F4A7C15ull;  // a fixed sequence: the same estimate every run
  auto next = [&] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return static_cast<std::size_t>(state >> 33) % axes.size();
  };
  int close = 0;
  for (int j = 0; j < samples; ++j) {
    const std::size_t a = next(), b = next();
    if (a != b && pair_rating(axes[a], axes[b]) < near) ++close;
  }
  if (close == 0) return 1;
  const double density = double(close) / (samples * near);  // pairs per unit of rating near 0
  return std::min(1.0, 3 * share / density);
}
}  // namespace hec::detail

export namespace hec {

/// Exact selection without enumerating all pairs: a ball tree over the axes (a and -a alike)
/// and a depth-first walk over pairs of tree nodes that skips those whose lower bound on
/// |a . b| for their members exceeds a limit: the worst pair kept once `count` are kept, and
/// before that a threshold estimated from a sample of pairs (raised and walked again in the
/// rare case that fewer than `count` pairs lie below it). Child pairs with the lower bound are
/// walked first, so the kept set tightens early. Returns the same set as
/// select_pairs_brute_force.
std::vector<MotionPair> select_pairs_scalable(std::span<const Vector3<double>> axes, std::size_t count) {
  if (axes.size() < 2 || count == 0) return {};
  const detail::AxisTree tree(axes);
  const auto& nodes = tree.nodes;
  const auto& ax = tree.ordered;
  // A lower bound on |a . b| for the members of two nodes (detail::rating_lower_bound).
  auto bound = [&](std::int32_t p, std::int32_t q) {
    const auto& P = nodes[std::size_t(p)];
    const auto& Q = nodes[std::size_t(q)];
    const detail::Angle d = p == q ? detail::Angle{} : detail::Angle::from_cos(std::abs(P.centre.dot(Q.centre)));
    return detail::rating_lower_bound(d, P.radius, Q.radius);
  };
  double threshold = detail::rating_threshold_estimate(axes, count);
  for (;;) {
    detail::BestPairs best(count);
    auto limit = [&] { return best.full() ? std::min(threshold, best.worst().rating) : threshold; };
    // Positions a, b in tree order; |a . b| is the same for flipped axes (negation is exact).
    auto offer = [&](std::uint32_t a, std::uint32_t b) {
      const double r = pair_rating(ax[a], ax[b]);
      if (r > limit()) return;  // quick reject before the heap
      const std::uint32_t i = tree.order[a], k = tree.order[b];
      best.offer({std::min(i, k), std::max(i, k), r});
    };
    auto leaves = [&](const detail::AxisTree::Node& P, const detail::AxisTree::Node& Q, bool same) {
      // One member against the other ball: delta(a, b) <= delta(a, c_q) + r_q, so no member of Q
      // can rate below the limit when cos(delta(a, c_q) + r_q) - bound_margin > limit, i.e.
      // delta(a, c_q) < acos(limit + bound_margin) - r_q =: D, i.e. |a . c_q| > cos D. The limit only
      // falls while the leaf is scanned, so D from its value now stays on the safe side.
      double skip_above = 2;  // |a . c_q| beyond which a member is skipped (2: never)
      if (!same) {
        const detail::Angle lim = detail::Angle::from_cos(limit() + detail::bound_margin);
        if (lim.cos < Q.radius.cos)                                      // D > 0
          skip_above = lim.cos * Q.radius.cos + lim.sin * Q.radius.sin;  // cos(lim - r_q)
      }
      // Fast ratings of a member against the other leaf, the exact one where it can count.
      // The limit with the margin is read again only after an offer (offers alone lower it).
      float rating[detail::AxisTree::leaf_size];
      double fast_limit = limit() + detail::fast_rating_margin;
      for (auto a = P.begin; a < P.end; ++a) {
        const Vector3<double>& va = ax[a];
        if (std::abs(va.dot(Q.centre)) > skip_above) continue;
        const std::uint32_t from = same ? a + 1 : Q.begin;
        if (!tree.arrays.rate(va, from, Q.end, fast_limit, rating)) continue;
        for (auto b = from; b < Q.end; ++b)
          if (rating[b - from] <= fast_limit) {
            offer(a, b);
            fast_limit = limit() + detail::fast_rating_margin;
          }
      }
    };
    auto walk = [&](auto& self, std::int32_t p, std::int32_t q, double b) -> void {
      if (b > limit()) return;  // no member pair can rate below the limit
      const auto& P = nodes[std::size_t(p)];
      const auto& Q = nodes[std::size_t(q)];
      if (P.leaf() && Q.leaf()) return leaves(P, Q, p == q);
      // The children to pair: a node with itself gives both children with themselves and the
      // two together; otherwise the larger (non-leaf) node is split.
      std::int32_t c[3][2];
      int n = 0;
      if (p == q) {
        c[n][0] = P.left, c[n++][1] = P.left;
        c[n][0] = P.right, c[n++][1] = P.right;
        c[n][0] = P.left, c[n++][1] = P.right;
      } else {
        const bool split_p = !P.leaf() && (Q.leaf() || P.end - P.begin >= Q.end - Q.begin);
        const detail::AxisTree::Node& S = split_p ? P : Q;
        const std::int32_t other = split_p ? q : p;
        c[n][0] = S.left, c[n++][1] = other;
        c[n][0] = S.right, c[n++][1] = other;
      }
      double cb[3];
      int order[3] = {0, 1, 2};
      for (int j = 0; j < n; ++j) cb[j] = bound(c[j][0], c[j][1]);
      std::sort(order, order + n, [&](int x, int y) { return cb[x] < cb[y]; });
      for (int j = 0; j < n; ++j) self(self, c[order[j]][0], c[order[j]][1], cb[order[j]]);
    };
    walk(walk, 0, 0, bound(0, 0));
    // Every pair rating at most the threshold was offered: the set is exact once it is full
    // (its worst is then at most the threshold) or when the threshold excluded nothing.
    if (best.full() || threshold >= 1) return std::move(best).sorted();
    threshold = std::min(1.0, 4 * threshold);
  }
}

/// The distinct motions (of `motion_count`) that `pairs` use, ascending.
std::vector<std::uint32_t> motions_of_pairs(std::span<const MotionPair> pairs, std::size_t motion_count) {
  std::vector<char> used(motion_count, 0);
  for (const auto& p : pairs) used[p.first] = used[p.second] = 1;
  std::vector<std::uint32_t> out;
  for (std::uint32_t j = 0; j < motion_count; ++j)
    if (used[j]) out.push_back(j);
  return out;
}

/// Temporal order: consecutive motions (0,1), (1,2), ... as pairs, the paper's failure case.
std::vector<MotionPair> consecutive_pairs(std::span<const Vector3<double>> axes) {
  std::vector<MotionPair> out;
  for (std::uint32_t a = 0; a + 1 < axes.size(); ++a) out.push_back({a, a + 1, pair_rating(axes[a], axes[a + 1])});
  return out;
}

}  // namespace hec
