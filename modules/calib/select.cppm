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
/// Written out so that every caller evaluates the same expression, bit for bit.
double pair_rating(const Vector3<double>& a, const Vector3<double>& b) {
  return std::abs(a.x() * b.x() + a.y() * b.y() + a.z() * b.z());
}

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

namespace detail {
/// A ball tree over axes-up-to-sign: each node covers a contiguous range of `order` and holds
/// a centre and an angular radius in the metric delta(a, b) = acos|a . b|.
struct AxisTree {
  struct Node {
    Vector3<double> centre;
    double radius = 0;
    std::uint32_t begin = 0, end = 0;  // range in `order`
    std::int32_t left = -1, right = -1;
    bool leaf() const { return left < 0; }
  };
  std::vector<Node> nodes;
  std::vector<std::uint32_t> order;
  static constexpr std::uint32_t leaf_size = 12;

  AxisTree(std::span<const Vector3<double>> axes) : order(axes.size()) {
    for (std::uint32_t i = 0; i < axes.size(); ++i) order[i] = i;
    flipped.reserve(axes.size());
    for (const auto& a : axes) flipped.push_back(a.z() < 0 ? Vector3<double>(-a) : a);  // hemisphere
    nodes.reserve(2 * axes.size() / leaf_size + 2);
    build(0, static_cast<std::uint32_t>(axes.size()), axes);
  }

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
    for (std::uint32_t j = begin; j < end; ++j)
      n.radius = std::max(n.radius, std::acos(std::min(1.0, std::abs(n.centre.dot(axes[order[j]])))));
    // Padded: acos near 1 loses up to ~1.5e-8 rad, and a bound must never come out too high.
    n.radius += 1e-7;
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
}  // namespace detail

/// Exact selection without enumerating all pairs: a ball tree over the axes (a and -a alike)
/// and a best-first walk over pairs of tree nodes, in increasing order of a lower bound on
/// |a . b| for their members. The walk stops once that bound exceeds the worst pair kept, so it
/// visits few more pairs than it returns. Returns the same set as select_pairs_brute_force.
std::vector<MotionPair> select_pairs_scalable(std::span<const Vector3<double>> axes, std::size_t count) {
  if (axes.size() < 2 || count == 0) return {};
  const detail::AxisTree tree(axes);
  const auto& nodes = tree.nodes;
  const double half_pi = std::numbers::pi / 2;
  // delta(a, b) = acos|a . b| is a metric on axes-up-to-sign, so by the triangle inequality
  // delta(a, b) <= delta(c_p, c_q) + r_p + r_q for members a, b; |a . b| = cos(delta) is then
  // at least the cosine of that (0 once it reaches pi/2).
  auto bound = [&](std::int32_t p, std::int32_t q) {
    const auto& P = nodes[std::size_t(p)];
    const auto& Q = nodes[std::size_t(q)];
    const double d = p == q ? 0.0 : std::acos(std::min(1.0, std::abs(P.centre.dot(Q.centre))));
    return std::max(0.0, std::cos(std::min(half_pi, d + P.radius + Q.radius)) - 1e-12);
  };
  struct Item {
    double bound;
    std::int32_t p, q;
    bool operator>(const Item& o) const { return bound > o.bound; }
  };
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  queue.push({bound(0, 0), 0, 0});
  detail::BestPairs best(count);
  auto offer = [&](std::uint32_t a, std::uint32_t b) {
    const auto i = std::min(a, b), k = std::max(a, b);
    const double r = pair_rating(axes[i], axes[k]);
    if (best.full() && r > best.worst().rating) return;  // quick reject before the heap
    best.offer({i, k, r});
  };
  while (!queue.empty()) {
    const Item it = queue.top();
    queue.pop();
    if (best.full() && it.bound > best.worst().rating) break;  // no member pair can do better
    const auto& P = nodes[std::size_t(it.p)];
    const auto& Q = nodes[std::size_t(it.q)];
    if (P.leaf() && Q.leaf()) {
      if (it.p == it.q) {
        for (auto a = P.begin; a < P.end; ++a)
          for (auto b = a + 1; b < P.end; ++b) offer(tree.order[a], tree.order[b]);
      } else {
        for (auto a = P.begin; a < P.end; ++a) {
          const Vector3<double>& va = axes[tree.order[a]];
          // One member against the other ball: delta(a, b) <= delta(a, c_q) + r_q.
          if (best.full()) {
            const double d = std::acos(std::min(1.0, std::abs(va.dot(Q.centre))));
            if (std::cos(std::min(half_pi, d + Q.radius)) - 1e-12 > best.worst().rating) continue;
          }
          for (auto b = Q.begin; b < Q.end; ++b) offer(tree.order[a], tree.order[b]);
        }
      }    } else if (it.p == it.q) {
      // A node with itself: both children with themselves, and the two children together.
      queue.push({bound(P.left, P.left), P.left, P.left});
      queue.push({bound(P.right, P.right), P.right, P.right});
      queue.push({bound(P.left, P.right), P.left, P.right});
    } else {
      // Split the larger (non-leaf) node.
      const bool split_p = !P.leaf() && (Q.leaf() || P.end - P.begin >= Q.end - Q.begin);
      const detail::AxisTree::Node& S = split_p ? P : Q;
      const std::int32_t other = split_p ? it.q : it.p;
      queue.push({bound(S.left, other), S.left, other});
      queue.push({bound(S.right, other), S.right, other});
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
