// hec.motion: relative movements (A_ik, B_ik) from absolute poses, with A X = X B
// (Schmidt et al. 2003, eq. 2-4 and 8), pre-selection by rotation angle (section 4.1) and the
// residuals of a candidate X on a motion.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <span>
#include <vector>
export module hec.motion;

import hec.linalg;
export import hec.observation;

export namespace hec {

/// One relative movement between frames i < k (positions in the frame list handed in).
/// eye-in-hand: A = hand_i_T_hand_k = base_T_hand_i^-1 base_T_hand_k,
///              B = camera_i_T_camera_k = camera_T_target_i camera_T_target_k^-1, X = hand_T_camera.
/// eye-to-hand: A = base_T_hand_i base_T_hand_k^-1, B = camera_T_target_i camera_T_target_k^-1,
///              X = base_T_camera. In both cases A X = X B.
/// Class invariant: A.q and B.q are canonical (w >= 0), so their scalar parts agree in sign.
struct RelativeMotion {
  std::uint32_t i = 0, k = 0;
  Pose A, B;
  Vector3<double> camera_axis = Vector3<double>::UnitX();  ///< unit rotation axis of B
  double camera_angle = 0;                                 ///< rotation angle of B, radians
};

/// Which frame pairs form motions.
enum class MotionGraph {
  all_pairs,    ///< every i < k (the paper's n(n-1)/2 motions)
  consecutive,  ///< k = i + 1 only (temporal order)
};

/// The relative motion between frames i and k. Precondition: both have a camera pose.
RelativeMotion make_motion(const Observation& fi, const Observation& fk, std::uint32_t i, std::uint32_t k,
                           Setup setup) {
  const Pose& Hi = fi.base_T_hand;
  const Pose& Hk = fk.base_T_hand;
  const Pose& Ci = *fi.camera_T_target;
  const Pose& Ck = *fk.camera_T_target;
  RelativeMotion m;
  m.i = i;
  m.k = k;
  m.A = setup == Setup::eye_in_hand ? Hi.inverse() * Hk : Hi * Hk.inverse();
  m.B = Ci * Ck.inverse();
  m.A.q = m.A.q.canonical();
  m.B.q = m.B.q.canonical();
  const auto aa = m.B.q.to_axis_angle();
  m.camera_axis = aa.axis;
  m.camera_angle = aa.angle;
  return m;
}

/// The frame offsets k - i that form motions: all of 1..n-1, or, when n(n-1)/2 would exceed
/// max_motions (> 0), about 2 max_motions / n offsets spread evenly over 1..n-1, so that every
/// frame still takes part in motions of short and long baselines.
std::vector<std::uint32_t> motion_offsets(std::uint32_t n, MotionGraph graph, std::size_t max_motions) {
  std::vector<std::uint32_t> d;
  if (n < 2) return d;
  if (graph == MotionGraph::consecutive) return {1};
  const std::size_t all = std::size_t(n) * (n - 1) / 2;
  if (max_motions == 0 || all <= max_motions) {
    for (std::uint32_t k = 1; k < n; ++k) d.push_back(k);
    return d;
  }
  // Offsets of a share f of 1..n-1 give about f * n(n-1)/2 motions.
  const double share = double(max_motions) / double(all);
  const auto count = std::max<std::size_t>(1, static_cast<std::size_t>(share * double(n - 1)));
  for (std::size_t j = 0; j < count; ++j) {
    const auto off = static_cast<std::uint32_t>(1 + (j * (n - 1)) / count);
    if (d.empty() || off != d.back()) d.push_back(off);
  }
  return d;
}

/// Builds the relative motions of `frames` (all must have camera poses) whose camera rotation
/// angle lies in [min_angle, max_angle] radians (pre-selection, section 4.1: axes of small
/// rotations are ill-defined), over the frame pairs of motion_offsets. Ordered by (i, k).
std::vector<RelativeMotion> build_motions(std::span<const Observation> frames, Setup setup, MotionGraph graph,
                                          double min_angle, double max_angle, std::size_t max_motions = 0) {
  const auto n = static_cast<std::uint32_t>(frames.size());
  const std::vector<std::uint32_t> offsets = motion_offsets(n, graph, max_motions);
  // Inverses once per frame, not once per motion.
  std::vector<Pose> hand_inv(n), camera_inv(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    hand_inv[i] = frames[i].base_T_hand.inverse();
    camera_inv[i] = frames[i].camera_T_target->inverse();
  }
  // The angle test in terms of |w| of B's quaternion: angle = 2 acos|w| in [min, max].
  const double w_max = std::cos(min_angle / 2), w_min = std::cos(std::min(max_angle, std::numbers::pi) / 2);
  std::vector<RelativeMotion> out;
  out.reserve(std::min<std::size_t>(std::size_t(n) * offsets.size(), std::size_t(n) * (n - 1) / 2));
  for (std::uint32_t i = 0; i < n; ++i) {
    const Pose& Ci = *frames[i].camera_T_target;
    for (const std::uint32_t off : offsets) {
      const std::uint32_t k = i + off;
      if (k >= n) break;
      // Rotation of B first: cheap, and most of the pre-selection decides on it alone.
      const Quat qb = Ci.q * camera_inv[k].q;
      const double aw = std::abs(qb.w);
      if (aw > w_max || aw < w_min) continue;
      RelativeMotion m;
      m.i = i;
      m.k = k;
      m.B = {qb.canonical(), Ci.q.rotate(camera_inv[k].t) + Ci.t};
      m.A = setup == Setup::eye_in_hand ? hand_inv[i] * frames[k].base_T_hand : frames[i].base_T_hand * hand_inv[k];
      m.A.q = m.A.q.canonical();
      const Vector3<double> v = m.B.q.vec();
      const double sn = v.norm();
      // Near-zero rotations (only with min_angle = 0): any axis will do.
      m.camera_axis = sn > 0 ? Vector3<double>(v / sn) : Vector3<double>(Vector3<double>::UnitX());
      m.camera_angle = 2 * std::atan2(sn, m.B.q.w);
      out.push_back(m);
    }
  }
  return out;
}

/// Residuals of X on one motion: rotation angle of (A X)^-1 (X B) in radians, and
/// |t(A X) - t(X B)| = |(R_A - I) t_X + t_A - R_X t_B|.
struct MotionResidual {
  double rotation = 0;
  double translation = 0;
};

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
/// t(A X) - t(X B) of one motion.
Vector3<double> translation_residual(const Pose& X, const RelativeMotion& m) {
  return m.A.q.rotate(X.t) + m.A.t - X.q.rotate(m.B.t) - X.t;
}
}  // namespace hec::detail

export namespace hec {

MotionResidual motion_residual(const Pose& X, const RelativeMotion& m) {
  return {angle_between(m.A.q * X.q, X.q * m.B.q), detail::translation_residual(X, m).norm()};
}

/// The same residuals as monotone stand-ins without transcendental functions, for comparisons
/// and ranks: sin^2(rotation / 2) (of the unit difference quaternion, increasing on [0, pi])
/// and the squared translation residual. angle_of and a square root map them back.
struct MotionResidualSquares {
  double rotation_half_sin2 = 0;
  double translation2 = 0;
  static double half_sin2_of(double angle) {
    const double s = std::sin(angle / 2);
    return angle >= std::numbers::pi ? 1.0 : s * s;
  }
  static double angle_of(double half_sin2) { return 2 * std::asin(std::sqrt(std::clamp(half_sin2, 0.0, 1.0))); }
};

/// MotionResidualSquares of many motions against one X (unit X.q), X's rotation matrix taken
/// once. The rotation residual is that of d = conj(A X) (X B) = X* e X with e = conj(A) (X B X*):
/// conjugating by X keeps d's scalar part and vector length, and X B X* = (b_w, R_X b_v), so
///   e_w = a_w b_w + a_v . R_X b_v,   e_v = a_w R_X b_v - b_w a_v - a_v x R_X b_v,
/// a third of the products of d itself, and e_v is accurate at small angles as d_v is.
class MotionResidualSquaresOf {
 public:
  explicit MotionResidualSquaresOf(const Pose& X) : X_(X), R_X_(X.q.to_matrix()) {}

  MotionResidualSquares operator()(const RelativeMotion& m) const {
    const Quat& a = m.A.q;
    const Vector3<double> av = a.vec(), rb = R_X_ * m.B.q.vec();
    const double w = a.w * m.B.q.w + av.dot(rb);
    const Vector3<double> v = rb * a.w - av * m.B.q.w - av.cross(rb);
    const double v2 = v.squaredNorm(), w2 = w * w;
    const Vector3<double> dt = a.rotate(X_.t) + m.A.t - R_X_ * m.B.t - X_.t;  // t(A X) - t(X B)
    return {v2 + w2 > 0 ? v2 / (v2 + w2) : 0.0, dt.squaredNorm()};
  }

 private:
  Pose X_;
  Matrix3<double> R_X_;
};

/// MotionResidualSquaresOf for one fixed list of motions against many X (RANSAC scores each
/// hypothesis on the same motions): the motions' quaternions and translations laid out as one
/// array per coordinate, so that a hypothesis's residuals over all of them are one loop the
/// compiler vectorises. The arithmetic is MotionResidualSquaresOf's, term for term.
class MotionResidualTable {
 public:
  /// The motions listed in `use` (indices into `motions`), in that order.
  MotionResidualTable(std::span<const RelativeMotion> motions, std::span<const std::uint32_t> use)
      : n_(use.size()), data_(n_ * columns) {
    for (std::size_t j = 0; j < n_; ++j) {
      const RelativeMotion& m = motions[use[j]];
      const double values[columns] = {m.A.q.w, m.A.q.x,   m.A.q.y,   m.A.q.z,   m.B.q.w,   m.B.q.x,   m.B.q.y,
                                      m.B.q.z, m.A.t.x(), m.A.t.y(), m.A.t.z(), m.B.t.x(), m.B.t.y(), m.B.t.z()};
      for (std::size_t c = 0; c < columns; ++c) data_[c * n_ + j] = values[c];
    }
  }

  std::size_t size() const { return n_; }

  /// The residual squares of X (unit X.q) on every motion, in the order of `use`.
  void evaluate(const Pose& X, std::vector<double>& rotation_half_sin2, std::vector<double>& translation2) const {
    rotation_half_sin2.resize(n_);
    translation2.resize(n_);
    const Matrix3<double> R = X.q.to_matrix();
    const double r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2), r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2),
                 r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
    const double tx = X.t.x(), ty = X.t.y(), tz = X.t.z();
    const double* aw = column(0);
    const double *ax = column(1), *ay = column(2), *az = column(3);
    const double* bw = column(4);
    const double *bx = column(5), *by = column(6), *bz = column(7);
    const double *atx = column(8), *aty = column(9), *atz = column(10);
    const double *btx = column(11), *bty = column(12), *btz = column(13);
    double* out_r = rotation_half_sin2.data();
    double* out_t = translation2.data();
    for (std::size_t j = 0; j < n_; ++j) {
      // rb = R_X b_v; e = conj(A) (X B X*) as in MotionResidualSquaresOf.
      const double rbx = r00 * bx[j] + r01 * by[j] + r02 * bz[j];
      const double rby = r10 * bx[j] + r11 * by[j] + r12 * bz[j];
      const double rbz = r20 * bx[j] + r21 * by[j] + r22 * bz[j];
      const double w = aw[j] * bw[j] + (ax[j] * rbx + ay[j] * rby + az[j] * rbz);
      const double vx = rbx * aw[j] - ax[j] * bw[j] - (ay[j] * rbz - az[j] * rby);
      const double vy = rby * aw[j] - ay[j] * bw[j] - (az[j] * rbx - ax[j] * rbz);
      const double vz = rbz * aw[j] - az[j] * bw[j] - (ax[j] * rby - ay[j] * rbx);
      const double v2 = vx * vx + vy * vy + vz * vz, w2 = w * w;
      // t(A X) - t(X B) = A.q.rotate(t_X) + t_A - R_X t_B - t_X, the rotation as in Quat::rotate.
      const double cx = 2 * (ay[j] * tz - az[j] * ty), cy = 2 * (az[j] * tx - ax[j] * tz),
                   cz = 2 * (ax[j] * ty - ay[j] * tx);
      const double px = tx + cx * aw[j] + (ay[j] * cz - az[j] * cy);
      const double py = ty + cy * aw[j] + (az[j] * cx - ax[j] * cz);
      const double pz = tz + cz * aw[j] + (ax[j] * cy - ay[j] * cx);
      const double dx = px + atx[j] - (r00 * btx[j] + r01 * bty[j] + r02 * btz[j]) - tx;
      const double dy = py + aty[j] - (r10 * btx[j] + r11 * bty[j] + r12 * btz[j]) - ty;
      const double dz = pz + atz[j] - (r20 * btx[j] + r21 * bty[j] + r22 * btz[j]) - tz;
      out_r[j] = v2 + w2 > 0 ? v2 / (v2 + w2) : 0.0;
      out_t[j] = dx * dx + dy * dy + dz * dz;
    }
  }

 private:
  static constexpr std::size_t columns = 14;
  const double* column(std::size_t c) const { return data_.data() + c * n_; }
  std::size_t n_;
  std::vector<double> data_;
};

/// How far the camera rotation axes (of the motions listed in `use`; all when empty) are from
/// all being parallel: sqrt(lambda_2 / trace) of the axis scatter matrix sum(a a^T) (sign-free,
/// so a and -a count alike). 0 means all parallel; for axes spread by a small angle delta around
/// one direction it is about sin(delta)/sqrt(2).
double axis_spread(std::span<const RelativeMotion> motions, std::span<const std::uint32_t> use = {}) {
  Matrix3<double> S = Matrix3<double>::Zero();
  if (use.empty()) {
    for (const auto& m : motions) S += m.camera_axis * m.camera_axis.transpose();
  } else {
    for (auto j : use) S += motions[j].camera_axis * motions[j].camera_axis.transpose();
  }
  if (S.trace() <= 0) return 0;
  const auto es = symmetric_eigen(S);
  const double l2 = std::max(0.0, es.values[1]);  // ascending: [0] smallest, [1] middle
  return std::sqrt(l2 / S.trace());
}

}  // namespace hec
