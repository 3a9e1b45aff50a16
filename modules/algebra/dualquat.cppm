// hec.dualquat: unit dual quaternions h + eps h' for rigid motions (Daniilidis 1999; Schmidt
// et al. 2003, section 3.2). A rigid motion (R, t) is h = q(R), h' = 1/2 (0, t) h.
module;
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <concepts>
export module hec.dualquat;

export import hec.quat;
export import hec.pose;
import hec.check;

export namespace hec {

/// Screw parameters of a rigid motion: rotation by `angle` about the line with direction
/// `direction` and moment `moment` (= point x direction), combined with a translation `pitch`
/// along it (Daniilidis 1999, eq. 5). Class invariant: direction is a unit vector,
/// direction . moment = 0.
template <std::floating_point S>
struct Screw {
  Vector3<S> direction;
  S angle;
  S pitch;
  Vector3<S> moment;
};

/// A dual quaternion real + eps dual (eps^2 = 0).
template <std::floating_point S>
struct DualQuaternion {
  Quaternion<S> real = Quaternion<S>::identity();
  Quaternion<S> dual = Quaternion<S>::zero();

  static DualQuaternion identity() { return {}; }
  /// From rotation q and translation t: h = q, h' = 1/2 (0, t) q.
  static DualQuaternion from_rotation_translation(const Quaternion<S>& q, const Vector3<S>& t) {
    return {q, S(0.5) * (Quaternion<S>::pure(t) * q)};
  }
  static DualQuaternion from_transform(const RigidTransform<S>& T) { return from_rotation_translation(T.q, T.t); }
  static DualQuaternion from_matrix(const Matrix4<S>& m) { return from_transform(RigidTransform<S>::from_matrix(m)); }

  /// From screw parameters (Daniilidis 1999, eq. 5):
  /// h = (cos θ/2, sin θ/2 l), h' = (-d/2 sin θ/2, sin θ/2 m + d/2 cos θ/2 l).
  static DualQuaternion from_screw(const Screw<S>& s) {
    const S c = std::cos(s.angle / S(2)), sn = std::sin(s.angle / S(2));
    const Vector3<S> rv = s.direction * sn;
    const Vector3<S> dv = s.moment * sn + s.direction * (s.pitch / S(2) * c);
    return {{c, rv.x(), rv.y(), rv.z()}, {-s.pitch / S(2) * sn, dv.x(), dv.y(), dv.z()}};
  }

  /// The rotation part (unit quaternion).
  const Quaternion<S>& rotation() const { return real; }
  /// The translation t = 2 h' h̄.
  Vector3<S> translation() const { return (S(2) * (dual * real.conjugate())).vec(); }
  RigidTransform<S> to_transform() const { return {real, translation()}; }
  Matrix4<S> to_matrix() const { return to_transform().to_matrix(); }

  /// Quaternion conjugate (h̄, h̄'): the inverse of a unit dual quaternion.
  DualQuaternion quaternion_conjugate() const { return {real.conjugate(), dual.conjugate()}; }
  /// Dual-number conjugate (h, -h').
  DualQuaternion dual_conjugate() const { return {real, -dual}; }
  /// Both conjugates (h̄, -h̄'); used to transform points: p' = h (1 + eps p) h̄*.
  DualQuaternion full_conjugate() const { return {real.conjugate(), -dual.conjugate()}; }

  /// Inverse: h^-1 + eps (-h^-1 h' h^-1). Precondition: real part non-zero.
  DualQuaternion inverse() const {
    const Quaternion<S> ri = real.inverse();
    return {ri, -(ri * dual * ri)};
  }

  /// The nearest unit dual quaternion: divide by |h|, then remove the part of h' along h so
  /// that h . h' = 0. Precondition: real part non-zero.
  DualQuaternion normalized() const {
    const S n = real.norm();
    ensure(n > S(0), "normalising a dual quaternion with zero real part");
    const Quaternion<S> r = real * (S(1) / n);
    const Quaternion<S> d = dual * (S(1) / n);
    return {r, d - r * r.dot(d)};
  }

  /// |h| = 1 and h . h' = 0 (within tol).
  bool is_unit(S tol = Tolerance<S>::unit) const {
    return std::abs(real.norm() - S(1)) <= tol && std::abs(real.dot(dual)) <= tol;
  }

  /// Transforms a point: R p + t.
  Vector3<S> transform(const Vector3<S>& p) const { return real.rotate(p) + translation(); }

  /// Screw parameters of a unit dual quaternion, angle in [0, pi]. For a pure translation the
  /// direction is that of the translation (or x for the identity), pitch its length, moment 0.
  Screw<S> to_screw() const {
    DualQuaternion h = *this;
    if (h.real.w < S(0)) h = -h;  // same motion; angle in [0, pi]
    const Vector3<S> v = h.real.vec();
    const S sn = v.norm();
    if (sn < Tolerance<S>::small_angle) {
      // No rotation: the screw axis degenerates to the translation direction (any line will do).
      const Vector3<S> t = h.translation();
      const S d = t.norm();
      return {d > S(0) ? Vector3<S>(t / d) : Vector3<S>(Vector3<S>::UnitX()), S(0), d, Vector3<S>::Zero()};
    }
    const S c = h.real.w;
    const S angle = S(2) * std::atan2(sn, c);
    const Vector3<S> l = v / sn;
    const S pitch = S(-2) * h.dual.w / sn;
    const Vector3<S> m = (h.dual.vec() - l * (pitch / S(2) * c)) / sn;
    return {l, angle, pitch, m};
  }

  /// h^tau for a unit dual quaternion, by scaling angle and pitch of its screw.
  DualQuaternion pow(S tau) const {
    Screw<S> s = to_screw();
    s.angle *= tau;
    s.pitch *= tau;
    return from_screw(s);
  }

  friend DualQuaternion operator*(const DualQuaternion& a, const DualQuaternion& b) {
    return {a.real * b.real, a.real * b.dual + a.dual * b.real};
  }
  friend DualQuaternion operator+(const DualQuaternion& a, const DualQuaternion& b) {
    return {a.real + b.real, a.dual + b.dual};
  }
  friend DualQuaternion operator-(const DualQuaternion& a) { return {-a.real, -a.dual}; }
  friend DualQuaternion operator*(const DualQuaternion& a, S s) { return {a.real * s, a.dual * s}; }
  friend DualQuaternion operator*(S s, const DualQuaternion& a) { return a * s; }
};

using DualQuat = DualQuaternion<double>;

/// Screw linear interpolation a (a^-1 b)^t along the shorter path (Kavan et al. 2008); t in [0, 1].
template <std::floating_point S>
DualQuaternion<S> sclerp(const DualQuaternion<S>& a, const DualQuaternion<S>& b, S t) {
  DualQuaternion<S> rel = a.quaternion_conjugate() * b;
  if (rel.real.w < S(0)) rel = -rel;  // shorter path
  return (a * rel.pow(t)).normalized();
}

}  // namespace hec
