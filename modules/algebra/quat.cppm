// hec.quat: Hamilton quaternions for rotations.
//
// Convention (used everywhere in hec): Hamilton product, active rotations, scalar first in
// files and APIs: q = (w, x, y, z) = w + x i + y j + z k. A unit quaternion q rotates a
// point p by p' = q p q̄. q and -q are the same rotation.
module;
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <concepts>
#include <limits>
#include <numbers>
export module hec.quat;

import hec.check;

export namespace hec {

/// One degree in radians: angles in degrees are written `30 * deg`, and `a / deg` gives degrees.
inline constexpr double deg = std::numbers::pi / 180;

/// How far from 1 the norm of a stored quaternion may be before it is refused rather than
/// normalised (rounding of printed numbers and small drift): |q| in [0.9, 1.1].
inline constexpr double quaternion_norm_tolerance = 0.1;

template <std::floating_point S>
using Vector3 = Eigen::Matrix<S, 3, 1>;
template <std::floating_point S>
using Matrix3 = Eigen::Matrix<S, 3, 3>;
template <std::floating_point S>
using Vector4 = Eigen::Matrix<S, 4, 1>;

/// Tolerances named per scalar type, for the library's small-angle branches and for tests.
template <std::floating_point S>
struct Tolerance;
template <>
struct Tolerance<double> {
  static constexpr double small_angle = 1e-10;  ///< below this, use Taylor expansions
  /// |v| / w below which the log map's series is exact to rounding
  static constexpr double log_series = 1e-5;
  static constexpr double unit = 1e-9;   ///< |q| - 1 accepted as unit
  static constexpr double test = 1e-12;  ///< round trips in tests
};
template <>
struct Tolerance<float> {
  static constexpr float small_angle = 1e-5f;
  static constexpr float log_series = 1e-2f;
  static constexpr float unit = 1e-5f;
  static constexpr float test = 1e-5f;
};

/// Rotation axis and angle; the angle is in [0, pi] once canonicalised.
template <std::floating_point S>
struct AxisAngle {
  Vector3<S> axis;
  S angle;
};

/// A quaternion w + x i + y j + z k (not necessarily of unit norm: dual quaternions need the
/// general algebra). Class invariant: none; unit-ness is checked where it is required.
template <std::floating_point S>
struct Quaternion {
  S w{1}, x{0}, y{0}, z{0};

  /// The identity rotation (1, 0, 0, 0).
  static constexpr Quaternion identity() { return {S(1), S(0), S(0), S(0)}; }
  /// The zero quaternion.
  static constexpr Quaternion zero() { return {S(0), S(0), S(0), S(0)}; }
  /// The pure quaternion (0, v).
  static Quaternion pure(const Vector3<S>& v) { return {S(0), v.x(), v.y(), v.z()}; }
  /// From coefficients in hec's order (w, x, y, z).
  /// \warning Eigen's Quaterniond stores (x, y, z, w); never pass its coeffs() here.
  static Quaternion from_wxyz(const Vector4<S>& c) { return {c[0], c[1], c[2], c[3]}; }
  /// From Eigen's quaternion (the one place where Eigen's storage order is translated).
  static Quaternion from_eigen(const Eigen::Quaternion<S>& q) { return {q.w(), q.x(), q.y(), q.z()}; }

  /// Rotation by `angle` (radians) about `axis` (need not be unit; must be non-zero).
  static Quaternion from_axis_angle(const Vector3<S>& axis, S angle) {
    const S n = axis.norm();
    ensure(n > S(0), "rotation axis must be non-zero");
    const Vector3<S> v = axis * (std::sin(angle / S(2)) / n);
    return {std::cos(angle / S(2)), v.x(), v.y(), v.z()};
  }

  /// From the rotation vector theta*u (the "theta-u" of ViSP): exp map.
  static Quaternion from_rotation_vector(const Vector3<S>& theta_u) {
    const S theta = theta_u.norm();
    // Small angle: sin(theta/2)/theta = 1/2 - theta^2/48 + O(theta^4).
    const S k = theta < Tolerance<S>::small_angle ? S(0.5) - theta * theta / S(48) : std::sin(theta / S(2)) / theta;
    return {std::cos(theta / S(2)), k * theta_u.x(), k * theta_u.y(), k * theta_u.z()};
  }

  /// From a rotation matrix (orthonormal, det +1). Result has w >= 0.
  static Quaternion from_matrix(const Matrix3<S>& R) { return from_eigen(Eigen::Quaternion<S>(R)).canonical(); }

  /// From Euler angles (radians), R = Rz(yaw) * Ry(pitch) * Rx(roll) (aerospace / ROS rpy).
  static Quaternion from_euler_rpy(S roll, S pitch, S yaw) {
    return from_axis_angle(Vector3<S>::UnitZ(), yaw) * from_axis_angle(Vector3<S>::UnitY(), pitch) *
           from_axis_angle(Vector3<S>::UnitX(), roll);
  }

  /// Coefficients (w, x, y, z).
  Vector4<S> wxyz() const { return {w, x, y, z}; }
  /// Vector part (x, y, z).
  Vector3<S> vec() const { return {x, y, z}; }
  /// As Eigen's quaternion.
  Eigen::Quaternion<S> to_eigen() const { return Eigen::Quaternion<S>(w, x, y, z); }

  S squared_norm() const { return w * w + x * x + y * y + z * z; }
  S norm() const { return std::sqrt(squared_norm()); }
  /// 4D dot product.
  S dot(const Quaternion& o) const { return w * o.w + x * o.x + y * o.y + z * o.z; }

  /// Conjugate q̄ = (w, -x, -y, -z).
  Quaternion conjugate() const { return {w, -x, -y, -z}; }
  /// Multiplicative inverse q̄ / |q|^2. Precondition: q != 0.
  Quaternion inverse() const {
    const S n2 = squared_norm();
    ensure(n2 > S(0), "inverse of the zero quaternion");
    return conjugate() * (S(1) / n2);
  }
  /// q / |q|. Precondition: q != 0.
  Quaternion normalized() const {
    const S n = norm();
    ensure(n > S(0), "normalising the zero quaternion");
    return *this * (S(1) / n);
  }
  /// The same rotation with w >= 0 (ties broken by the first non-zero of x, y, z being
  /// positive), so that q and -q map to one representative.
  Quaternion canonical() const {
    const S s[4] = {w, x, y, z};
    for (S c : s) {
      if (c > S(0)) return *this;
      if (c < S(0)) return -*this;
    }
    return *this;
  }
  bool is_unit(S tol = Tolerance<S>::unit) const { return std::abs(norm() - S(1)) <= tol; }

  /// Rotates p by p' = q p q̄ (q must be unit). Evaluated as
  /// p + 2w (v x p) + 2 v x (v x p), which equals the quaternion sandwich.
  Vector3<S> rotate(const Vector3<S>& p) const {
    const Vector3<S> v = vec();
    const Vector3<S> t = v.cross(p) * S(2);
    return p + t * w + v.cross(t);
  }

  /// Rotation matrix of a unit quaternion.
  Matrix3<S> to_matrix() const { return to_eigen().toRotationMatrix(); }

  /// Axis and angle in [0, pi]. For the identity the axis is the x axis (any would do).
  AxisAngle<S> to_axis_angle() const {
    const Quaternion q = canonical();
    const S n = q.vec().norm();
    if (n < Tolerance<S>::small_angle) {
      // Near the identity the axis is ill-defined; keep the direction of v if it has one.
      return {n > S(0) ? Vector3<S>(q.vec() / n) : Vector3<S>(Vector3<S>::UnitX()), S(2) * std::atan2(n, q.w)};
    }
    // atan2 stays accurate near 0 and near pi, unlike acos(w).
    return {q.vec() / n, S(2) * std::atan2(n, q.w)};
  }

  /// Rotation vector theta*u with theta in [0, pi]: log map.
  Vector3<S> to_rotation_vector() const {
    const Quaternion q = canonical();
    const S n = q.vec().norm();
    // theta / n = 2 atan(n / w) / n = 2 / w * (1 - n^2 / (3 w^2) + n^4 / (5 w^4) - ...); the
    // first two terms are exact to rounding while (n / w)^4 / 5 < eps (as Sophus' logAndTheta).
    const S k = n < Tolerance<S>::log_series * q.w ? S(2) / q.w * (S(1) - n * n / (S(3) * q.w * q.w))
                                                   : S(2) * std::atan2(n, q.w) / n;
    return q.vec() * k;
  }

  /// Rotation angle in [0, pi].
  S angle() const { return S(2) * std::atan2(vec().norm(), std::abs(w)); }

  /// Euler angles (roll, pitch, yaw) in radians with R = Rz(yaw) Ry(pitch) Rx(roll);
  /// pitch in [-pi/2, pi/2].
  Vector3<S> to_euler_rpy() const {
    const Matrix3<S> R = to_matrix();
    const S pitch = std::asin(std::clamp(-R(2, 0), S(-1), S(1)));
    // Gimbal lock (|pitch| = pi/2): roll and yaw are not separable; put it all in yaw.
    if (std::abs(R(2, 0)) > S(1) - S(16) * std::numeric_limits<S>::epsilon()) {
      return {S(0), pitch, std::atan2(-R(0, 1), R(1, 1))};
    }
    return {std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0))};
  }

  friend Quaternion operator*(const Quaternion& a, const Quaternion& b) {
    // Hamilton product.
    // clang-format off
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
    // clang-format on
  }
  friend Quaternion operator+(const Quaternion& a, const Quaternion& b) {
    return {a.w + b.w, a.x + b.x, a.y + b.y, a.z + b.z};
  }
  friend Quaternion operator-(const Quaternion& a, const Quaternion& b) {
    return {a.w - b.w, a.x - b.x, a.y - b.y, a.z - b.z};
  }
  friend Quaternion operator-(const Quaternion& a) { return {-a.w, -a.x, -a.y, -a.z}; }
  friend Quaternion operator*(const Quaternion& a, S s) { return {a.w * s, a.x * s, a.y * s, a.z * s}; }
  friend Quaternion operator*(S s, const Quaternion& a) { return a * s; }
  friend bool operator==(const Quaternion&, const Quaternion&) = default;
};

using Quat = Quaternion<double>;

/// Left-multiplication matrix: (a * b).wxyz() == left_matrix(a) * b.wxyz().
template <std::floating_point S>
Eigen::Matrix<S, 4, 4> left_matrix(const Quaternion<S>& a) {
  Eigen::Matrix<S, 4, 4> m;
  // clang-format off
  m << a.w, -a.x, -a.y, -a.z,
       a.x,  a.w, -a.z,  a.y,
       a.y,  a.z,  a.w, -a.x,
       a.z, -a.y,  a.x,  a.w;
  // clang-format on
  return m;
}
/// Right-multiplication matrix: (a * b).wxyz() == right_matrix(b) * a.wxyz().
template <std::floating_point S>
Eigen::Matrix<S, 4, 4> right_matrix(const Quaternion<S>& b) {
  Eigen::Matrix<S, 4, 4> m;
  // clang-format off
  m << b.w, -b.x, -b.y, -b.z,
       b.x,  b.w,  b.z, -b.y,
       b.y, -b.z,  b.w,  b.x,
       b.z,  b.y, -b.x,  b.w;
  // clang-format on
  return m;
}

/// Rotation angle (radians, in [0, pi]) of a^-1 b: the angle between two rotations.
template <std::floating_point S>
S angle_between(const Quaternion<S>& a, const Quaternion<S>& b) {
  return (a.conjugate() * b).angle();
}

/// Schmidt et al. 2003, Table 1: norm of the difference quaternion |a - b|, sign-canonicalised
/// so that q and -q compare equal: min(|a - b|, |a + b|). Both must be unit.
template <std::floating_point S>
S difference_norm(const Quaternion<S>& a, const Quaternion<S>& b) {
  return std::min((a - b).norm(), (a + b).norm());
}

/// Euler-angle differences in degrees: |roll|, |pitch|, |yaw| of the relative rotation a^-1 b
/// (Schmidt et al. 2003, Table 1 "Euler angles").
template <std::floating_point S>
Vector3<S> euler_difference_deg(const Quaternion<S>& a, const Quaternion<S>& b) {
  return ((a.conjugate() * b).to_euler_rpy() * (S(180) / std::numbers::pi_v<S>)).cwiseAbs();
}

/// Spherical linear interpolation along the shorter arc; t in [0, 1].
template <std::floating_point S>
Quaternion<S> slerp(const Quaternion<S>& a, const Quaternion<S>& b, S t) {
  S d = a.dot(b);
  const Quaternion<S> b2 = d < S(0) ? -b : b;  // shorter arc
  d = std::abs(d);
  if (d > S(1) - Tolerance<S>::small_angle) {
    // Nearly identical rotations: sin(theta) ~ 0, linear interpolation is exact to O(theta^2).
    return (a * (S(1) - t) + b2 * t).normalized();
  }
  const S theta = std::acos(std::clamp(d, S(-1), S(1)));
  const S s = std::sin(theta);
  return a * (std::sin((S(1) - t) * theta) / s) + b2 * (std::sin(t * theta) / s);
}

}  // namespace hec
