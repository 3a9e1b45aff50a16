// hec.pose: rigid transforms X_T_Y with p_X = X_T_Y * p_Y, stored as (unit quaternion, translation).
module;
#include <Eigen/Core>
#include <concepts>
export module hec.pose;

export import hec.quat;

export namespace hec {

template <std::floating_point S>
using Matrix4 = Eigen::Matrix<S, 4, 4>;

/// A rigid transform p' = R p + t. Class invariant: q is a unit quaternion.
/// Name variables after the frames they connect: `base_T_camera = base_T_hand * hand_T_camera`.
template <std::floating_point S>
struct RigidTransform {
  Quaternion<S> q = Quaternion<S>::identity();
  Vector3<S> t = Vector3<S>::Zero();

  static RigidTransform identity() { return {}; }
  /// From a 4x4 homogeneous matrix (upper-left block must be a rotation).
  static RigidTransform from_matrix(const Matrix4<S>& m) {
    return {Quaternion<S>::from_matrix(m.template topLeftCorner<3, 3>()), m.template topRightCorner<3, 1>()};
  }
  /// The 4x4 homogeneous matrix.
  Matrix4<S> to_matrix() const {
    Matrix4<S> m = Matrix4<S>::Identity();
    m.template topLeftCorner<3, 3>() = q.to_matrix();
    m.template topRightCorner<3, 1>() = t;
    return m;
  }
  Matrix3<S> rotation_matrix() const { return q.to_matrix(); }
  /// Inverse transform: Y_T_X from X_T_Y.
  RigidTransform inverse() const {
    const Quaternion<S> qi = q.conjugate();
    return {qi, -qi.rotate(t)};
  }
  /// Applies the transform to a point.
  Vector3<S> operator*(const Vector3<S>& p) const { return q.rotate(p) + t; }
  /// Composition: (a * b) * p == a * (b * p).
  friend RigidTransform operator*(const RigidTransform& a, const RigidTransform& b) {
    return {(a.q * b.q).normalized(), a.q.rotate(b.t) + a.t};
  }
  /// The same transform with its translation multiplied by `s` (change of length unit).
  RigidTransform scaled(S s) const { return {q, t * s}; }
};

using Pose = RigidTransform<double>;

}  // namespace hec
