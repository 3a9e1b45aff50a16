// hec.daniilidis: the linear dual-quaternion hand-eye solver of Daniilidis (IJRR 1999),
// as used by Schmidt et al. 2003, section 3.3.
module;
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>
export module hec.daniilidis;

import hec.linalg;
export import hec.motion;
import hec.dualquat;

export namespace hec {

/// Result of one linear solve.
struct DaniilidisSolution {
  Pose X;                                 ///< the unknown with A X = X B
  std::array<double, 8> singular_values;  ///< of the stacked 6n x 8 system, descending
  double condition_number = 0;            ///< sigma_1 / sigma_6 (sigma_7, sigma_8 ~ 0 ideally)
};

/// Beyond this sigma_1 / sigma_6 the stacked system does not determine X: sigma_6 is then within
/// about 1e-12 sigma_1, where rounding of a system of thousands of motions already lies
/// (eps sqrt(6n) is 8e-14 at n = 20000 motions, the largest set hec builds by default).
/// Without noise the condition number is about 1 / (axis spread in radians), so data reach it
/// only with axes parallel to about 1e-12 rad.
constexpr double degenerate_condition_number = 1e12;

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
/// The two 3 x 4 parts of one motion's equations (Daniilidis 1999, eq. 31; Schmidt et al. 2003,
/// eq. 9), C = [a - b, [a + b]x] and D = [a' - b', [a' + b']x], with a, a' (b, b') the vector
/// parts of the dual quaternions of A (B).
struct MotionParts {
  Eigen::Matrix<double, 3, 4> C, D;
};
MotionParts motion_parts(const RelativeMotion& m) {
  const DualQuat da = DualQuat::from_transform(m.A);
  const DualQuat db = DualQuat::from_transform(m.B);
  const Vector3<double> a = da.real.vec(), ad = da.dual.vec();
  const Vector3<double> b = db.real.vec(), bd = db.dual.vec();
  MotionParts p;
  p.C << a - b, cross_matrix(a + b);
  p.D << ad - bd, cross_matrix(ad + bd);
  return p;
}

/// The 6 x 8 block of one motion:
///   [ C  0 ]  (q, q') = 0
///   [ D  C ]
Eigen::Matrix<double, 6, 8> motion_block(const RelativeMotion& m) {
  const MotionParts p = motion_parts(m);
  Eigen::Matrix<double, 6, 8> T;
  T << p.C, Eigen::Matrix<double, 3, 4>::Zero(), p.D, p.C;
  return T;
}

/// x = l1 v1 + l2 v2 with the unit constraints |q| = 1, q . q' = 0 (Daniilidis eq. 34-35), from
/// the right singular vectors v1, v2 of the two smallest singular values (v2 the smallest).
/// Nothing when the constraints have no real solution.
std::optional<Pose> constrained_solution(const Eigen::Matrix<double, 8, 1>& v1, const Eigen::Matrix<double, 8, 1>& v2) {
  const Vector4<double> u1 = v1.head<4>(), w1 = v1.tail<4>(), u2 = v2.head<4>(), w2 = v2.tail<4>();
  // q . q' = 0:  l1^2 u1.w1 + l1 l2 (u1.w2 + u2.w1) + l2^2 u2.w2 = 0.
  const double a = u1.dot(w1), b = u1.dot(w2) + u2.dot(w1), c = u2.dot(w2);
  // |q| = 1:     l1^2 u1.u1 + 2 l1 l2 u1.u2 + l2^2 u2.u2 = 1.
  const double uu11 = u1.dot(u1), uu12 = u1.dot(u2), uu22 = u2.dot(u2);
  // Solve for the ratio s = l1 / l2 (or its inverse when the leading coefficient vanishes:
  // then one root is at infinity, i.e. l2 = 0).
  const bool in_s = std::abs(a) >= std::abs(c);
  const double qa = in_s ? a : c, qc = in_s ? c : a;
  double disc = b * b - 4 * qa * qc;
  if (disc < 0) {
    // Noise can push the discriminant slightly below zero; a clearly negative one means the
    // data do not fit a rigid X.
    if (disc < -1e-6 * (b * b + std::abs(4 * qa * qc))) return std::nullopt;
    disc = 0;
  }
  // Of the two roots, one is the solution and the other is spurious: without noise it is the
  // null vector (0, q), whose rotation part vanishes. So the root whose combination has the
  // larger rotation share |q|^2 / (l1^2 + l2^2) wins (v1, v2 are orthonormal). Daniilidis'
  // rule, the larger |q|^2 at l2 = 1, can pick the spurious root when it lies far out (|l| of
  // 1e3 or more), where a tiny rotation part times a large l still gives a large |q|^2.
  std::optional<Eigen::Matrix<double, 8, 1>> best;
  double best_norm = -1, best_share = -1;
  for (double sign : {1.0, -1.0}) {
    const double r = qa != 0 ? (-b + sign * std::sqrt(disc)) / (2 * qa) : (b != 0 ? -qc / b : 0.0);
    // in_s: l1 = r l2;  else: l2 = r l1.
    const double l1 = in_s ? r : 1.0, l2 = in_s ? 1.0 : r;
    const double n2 = l1 * l1 * uu11 + 2 * l1 * l2 * uu12 + l2 * l2 * uu22;
    const double share = n2 / (l1 * l1 + l2 * l2);
    if (share > best_share) {
      best_share = share;
      best_norm = n2;
      best = (v1 * l1 + v2 * l2) / std::sqrt(n2);
    }
  }
  // The rotation part of a valid solution has |q| = 1 for l1, l2 of order one; a vanishing one
  // means the null space holds no rotation (degenerate or non-finite input).
  if (!best || !(best_norm > 1e-12) || !best->allFinite()) return std::nullopt;
  const Quat q = Quat::from_wxyz((*best).head<4>());
  const Quat qd = Quat::from_wxyz((*best).tail<4>());
  const DualQuat h = DualQuat{q, qd}.normalized();
  return Pose{h.real.canonical(), h.translation()};
}
}  // namespace hec::detail

export namespace hec {

/// Solves A X = X B from the motions listed in `use` (indices into `motions`; all when empty).
/// The two right singular vectors v7, v8 of the (near-)zero singular values span the solution
/// (detail::constrained_solution). They come from an SVD of the triangular factor R of the
/// stacked 6n x 8 system T (T = Q R, folded in block by block, so memory does not grow with the
/// motion count and small singular values resolve to rounding of T rather than of T^T T).
/// Returns nothing when the constraints have no real solution.
std::optional<DaniilidisSolution> solve_daniilidis(std::span<const RelativeMotion> motions,
                                                   std::span<const std::uint32_t> use = {}) {
  TriangularFactor8 T;
  if (use.empty()) {
    for (const auto& m : motions) T.add(detail::motion_block(m));
  } else {
    for (auto i : use) T.add(detail::motion_block(motions[i]));
  }
  const auto svd = singular_values(T.factor());
  if (!svd.ok) return std::nullopt;
  DaniilidisSolution sol;
  for (int j = 0; j < 8; ++j) sol.singular_values[std::size_t(j)] = svd.values[j];
  sol.condition_number = sol.singular_values[5] > 0 ? sol.singular_values[0] / sol.singular_values[5]
                                                    : std::numeric_limits<double>::infinity();
  // Columns 6 and 7 belong to the two smallest singular values.
  const auto X = detail::constrained_solution(svd.V.col(6), svd.V.col(7));
  if (!X) return std::nullopt;
  sol.X = *X;
  return sol;
}

/// The same solve for one movement pair (a RANSAC sample, 12 x 8), from the two smallest
/// eigenvectors of the normal matrix T^T T: several times quicker than the SVD. Squaring the condition number
/// moves the solution by about eps kappa^2 (1e-8 at kappa = 1e4), nothing next to the noise a
/// hypothesis carries; the degeneracy figures, where it would matter, come from solve_daniilidis
/// on the consensus set. Nothing when the constraints have no real solution.
std::optional<Pose> solve_daniilidis_pair(const RelativeMotion& first, const RelativeMotion& second) {
  // T^T T of T = [C 0; D C] (both motions' parts stacked) is [C^T C + D^T D, D^T C; C^T D, C^T C].
  // (lazyProduct: Eigen would send these small products through its blocked kernels.)
  const detail::MotionParts p1 = detail::motion_parts(first), p2 = detail::motion_parts(second);
  Eigen::Matrix<double, 6, 4> C, D;
  C << p1.C, p2.C;
  D << p1.D, p2.D;
  const Eigen::Matrix4d CC = C.transpose().lazyProduct(C), DC = D.transpose().lazyProduct(C);
  Eigen::Matrix<double, 8, 8> N;
  N << CC + D.transpose().lazyProduct(D), DC, DC.transpose(), CC;
  const auto null = two_smallest_eigenvectors(N);
  if (!null.ok) return std::nullopt;
  return detail::constrained_solution(null.next, null.smallest);
}

}  // namespace hec
