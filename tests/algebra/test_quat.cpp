// Property tests of hec.quat: Hamilton convention, round trips, special angles.

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "support/samples.hpp"

import hec.quat;
import hec.check;

using hec::Quaternion;
using hec::Tolerance;

namespace {
template <typename S>
S rotation_distance(const Eigen::Matrix<S, 3, 3>& a, const Eigen::Matrix<S, 3, 3>& b) {
  return (a - b).cwiseAbs().maxCoeff();
}
// Independent reference: Rodrigues' formula.
template <typename S>
Eigen::Matrix<S, 3, 3> rodrigues(const Eigen::Matrix<S, 3, 1>& rv) {
  const S th = rv.norm();
  if (th == S(0)) return Eigen::Matrix<S, 3, 3>::Identity();
  const Eigen::Matrix<S, 3, 1> k = rv / th;
  Eigen::Matrix<S, 3, 3> K;
  K << 0, -k.z(), k.y(), k.z(), 0, -k.x(), -k.y(), k.x(), 0;
  return Eigen::Matrix<S, 3, 3>::Identity() + std::sin(th) * K + (S(1) - std::cos(th)) * K * K;
}
}  // namespace

TEST_CASE("hamilton convention: 90 degrees about z maps x to y") {
  const auto q = hec::Quat::from_axis_angle({0, 0, 1}, std::numbers::pi / 2);
  const Eigen::Vector3d y = q.rotate({1, 0, 0});
  CHECK(y.isApprox(Eigen::Vector3d(0, 1, 0), 1e-15));
  // Hamilton: i * j = k.
  const hec::Quat i{0, 1, 0, 0}, j{0, 0, 1, 0}, k{0, 0, 0, 1};
  CHECK(i * j == k);
  CHECK(j * i == -k);
  CHECK(i * i == hec::Quat{-1, 0, 0, 0});
  // Scalar first in every API.
  CHECK(q.wxyz()[0] == doctest::Approx(std::cos(std::numbers::pi / 4)));
  CHECK(hec::Quat::from_wxyz(Eigen::Vector4d(1, 2, 3, 4)).w == 1);
  // Eigen's storage order is translated in exactly one place.
  const Eigen::Quaterniond e(0.5, 0.5, -0.5, 0.5);
  CHECK(hec::Quat::from_eigen(e) == hec::Quat{0.5, 0.5, -0.5, 0.5});
}

TEST_CASE_TEMPLATE("quaternion round trips and algebra", S, double, float) {
  using Q = Quaternion<S>;
  using V = Eigen::Matrix<S, 3, 1>;
  const S tol = std::is_same_v<S, double> ? S(1e-12) : S(2e-5);
  const auto rvs = hec::testing::sample_rotation_vectors<S>(300);
  const auto pts = hec::testing::sample_translations<S>(rvs.size());
  for (std::size_t n = 0; n < rvs.size(); ++n) {
    CAPTURE(n);
    const V rv = rvs[n];
    const Q q = Q::from_rotation_vector(rv);
    CHECK(q.is_unit());
    // matrix <-> quaternion, against Rodrigues.
    CHECK(rotation_distance<S>(q.to_matrix(), rodrigues<S>(rv)) < tol * 10);
    CHECK(rotation_distance<S>(Q::from_matrix(q.to_matrix()).to_matrix(), q.to_matrix()) < tol * 10);
    // rotation vector round trip (angles up to pi; at pi the sign of the axis is free).
    const V back = q.to_rotation_vector();
    CHECK(rotation_distance<S>(rodrigues<S>(back), rodrigues<S>(rv)) < tol * 10);
    if (rv.norm() < std::numbers::pi_v<S> - S(1e-3)) CHECK((back - rv).norm() < tol * 10);
    // axis-angle round trip.
    const auto aa = q.to_axis_angle();
    CHECK(aa.angle >= S(0));
    CHECK(aa.angle <= std::numbers::pi_v<S> + tol);
    CHECK(std::abs(aa.axis.norm() - S(1)) < tol);
    CHECK(hec::difference_norm(Q::from_axis_angle(aa.axis, aa.angle), q) < tol * 10);
    CHECK(std::abs(q.angle() - rv.norm()) < (std::is_same_v<S, double> ? S(1e-9) : S(1e-3)));
    // rotate = sandwich product = matrix product.
    const V p = pts[n];
    const V sandwich = (q * Q::pure(p) * q.conjugate()).vec();
    CHECK((q.rotate(p) - sandwich).norm() < tol * 10);
    CHECK((q.rotate(p) - q.to_matrix() * p).norm() < tol * 10);
    // inverse, conjugate, normalisation.
    CHECK(hec::difference_norm(q * q.inverse(), Q::identity()) < tol);
    const Q scaled = q * S(3.5);
    CHECK(std::abs(scaled.inverse().norm() - S(1) / S(3.5)) < tol);
    CHECK(hec::difference_norm(scaled.normalized(), q) < tol);
    // composition against the matrix product.
    const Q r = Q::from_rotation_vector(rvs[(n + 1) % rvs.size()]);
    CHECK(rotation_distance<S>((q * r).to_matrix(), q.to_matrix() * r.to_matrix()) < tol * 10);
    // multiplication matrices.
    CHECK(((q * r).wxyz() - hec::left_matrix(q) * r.wxyz()).norm() < tol);
    CHECK(((q * r).wxyz() - hec::right_matrix(r) * q.wxyz()).norm() < tol);
    // q and -q: one rotation.
    CHECK(hec::difference_norm(q, -q) == S(0));
    CHECK(hec::angle_between(q, -q) < (std::is_same_v<S, double> ? S(1e-7) : S(1e-3)));
    CHECK((-q).canonical() == q.canonical());
    // Euler angles round trip (away from gimbal lock).
    const V rpy = q.to_euler_rpy();
    if (std::abs(std::abs(rpy.y()) - std::numbers::pi_v<S> / 2) > S(1e-2))
      CHECK(hec::difference_norm(Q::from_euler_rpy(rpy.x(), rpy.y(), rpy.z()), q) < tol * 10);
  }
}

TEST_CASE_TEMPLATE("log map near the identity: the series branch agrees with 2 atan2(n, w) / n to rounding", S, double,
                   float) {
  using Q = Quaternion<S>;
  const S eps = std::numeric_limits<S>::epsilon();
  auto L = [](S v) { return static_cast<long double>(v); };
  // Angles from far below to just above the series' threshold, about a skew axis.
  const Eigen::Matrix<long double, 3, 1> axis = Eigen::Matrix<long double, 3, 1>(0.48L, -0.6L, 0.64L).normalized();
  for (long double ratio = 0.97L * Tolerance<S>::log_series; ratio > 1e-9L; ratio /= 3) {
    for (long double f : {1.0L, 1.05L}) {  // just below, and (for the largest) just above the threshold
      const long double half = std::atan(ratio * f);
      const Q q = Q::from_wxyz({S(std::cos(half)), S(std::sin(half) * axis.x()), S(std::sin(half) * axis.y()),
                                S(std::sin(half) * axis.z())});
      // Reference from the stored (rounded) quaternion, in long double.
      const long double n = std::hypot(std::hypot(L(q.x), L(q.y)), L(q.z));
      const long double k = 2 * std::atan2(n, L(q.w)) / n;
      const auto rv = q.to_rotation_vector();
      CAPTURE(ratio);
      for (int i = 0; i < 3; ++i) {
        const long double want = L(q.vec()[i]) * k;
        CHECK(std::abs(L(rv[i]) - want) <= 4 * eps * std::abs(want));
      }
    }
  }
}

TEST_CASE("angle between rotations and difference quaternion") {
  const auto a = hec::Quat::from_axis_angle({1, 2, 3}, 0.7);
  const auto b = a * hec::Quat::from_axis_angle({0, 1, 0}, 0.25);
  CHECK(hec::angle_between(a, b) == doctest::Approx(0.25).epsilon(1e-12));
  CHECK(hec::angle_between(a, -b) == doctest::Approx(0.25).epsilon(1e-12));
  // |q1 - q2| = 2 sin(theta/4) for unit quaternions theta apart.
  CHECK(hec::difference_norm(a, b) == doctest::Approx(2 * std::sin(0.25 / 4)).epsilon(1e-12));
  CHECK(hec::difference_norm(a, -b) == doctest::Approx(2 * std::sin(0.25 / 4)).epsilon(1e-12));
  // Tiny angles stay resolved: 1e-8 rad is not rounded to zero.
  const auto c = a * hec::Quat::from_axis_angle({0, 0, 1}, 1e-8);
  CHECK(hec::angle_between(a, c) == doctest::Approx(1e-8).epsilon(1e-6));
}

TEST_CASE("euler differences in degrees") {
  const auto a = hec::Quat::from_euler_rpy(0.1, -0.2, 0.3);
  const auto b = a * hec::Quat::from_euler_rpy(0.01, 0, 0);
  const Eigen::Vector3d d = hec::euler_difference_deg(a, b);
  CHECK(d.x() == doctest::Approx(0.01 * 180 / std::numbers::pi).epsilon(1e-9));
  CHECK(d.y() == doctest::Approx(0).epsilon(1e-9));
  CHECK(d.z() == doctest::Approx(0).epsilon(1e-9));
  // Order: R = Rz(yaw) Ry(pitch) Rx(roll), matching Eigen's AngleAxis composition.
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  CHECK((a.to_matrix() - R).norm() < 1e-14);
  CHECK((a.to_euler_rpy() - Eigen::Vector3d(0.1, -0.2, 0.3)).norm() < 1e-14);
}

TEST_CASE("slerp") {
  const auto a = hec::Quat::from_axis_angle({0, 0, 1}, 0.2);
  const auto b = hec::Quat::from_axis_angle({0, 0, 1}, 1.4);
  for (double t : {0.0, 0.25, 0.5, 1.0}) {
    const auto s = hec::slerp(a, b, t);
    CHECK(s.is_unit());
    CHECK(hec::angle_between(s, hec::Quat::from_axis_angle({0, 0, 1}, 0.2 + 1.2 * t)) < 1e-12);
  }
  // shorter arc: -b is the same rotation, the path must not go the long way round.
  CHECK(hec::angle_between(hec::slerp(a, -b, 0.5), hec::Quat::from_axis_angle({0, 0, 1}, 0.8)) < 1e-12);
  // nearly equal inputs take the small-angle branch.
  const auto c = a * hec::Quat::from_axis_angle({1, 0, 0}, 1e-12);
  CHECK(hec::slerp(a, c, 0.5).is_unit());
  CHECK(hec::angle_between(hec::slerp(a, c, 0.5), a) < 1e-11);
}

TEST_CASE("preconditions are checked") {
  CHECK_THROWS_AS(hec::Quat::zero().normalized(), hec::PreconditionError);
  CHECK_THROWS_AS(hec::Quat::zero().inverse(), hec::PreconditionError);
  CHECK_THROWS_AS(hec::Quat::from_axis_angle(Eigen::Vector3d::Zero(), 1.0), hec::PreconditionError);
}
