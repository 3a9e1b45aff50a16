// Property tests of hec.dualquat and hec.pose: matrix <-> quaternion <-> dual quaternion <->
// screw round trips, composition against the 4x4 product, inverse, point transforms.

#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "support/samples.hpp"

import hec.dualquat;
import hec.check;

using hec::DualQuaternion;
using hec::Quaternion;
using hec::RigidTransform;

TEST_CASE_TEMPLATE("dual quaternion round trips and algebra", S, double, float) {
  using DQ = DualQuaternion<S>;
  using Q = Quaternion<S>;
  using V = Eigen::Matrix<S, 3, 1>;
  using M4 = Eigen::Matrix<S, 4, 4>;
  const bool dbl = std::is_same_v<S, double>;
  const S tol = dbl ? S(1e-11) : S(5e-5);
  const auto rvs = hec::testing::sample_rotation_vectors<S>(300);
  const auto ts = hec::testing::sample_translations<S>(rvs.size());
  for (std::size_t n = 0; n < rvs.size(); ++n) {
    CAPTURE(n);
    const Q q = Q::from_rotation_vector(rvs[n]);
    const V t = ts[n];
    const DQ h = DQ::from_rotation_translation(q, t);
    CHECK(h.is_unit(dbl ? S(1e-12) : S(1e-6)));
    // h' = 1/2 (0, t) h  and back  t = 2 h' h̄.
    CHECK((h.translation() - t).norm() < tol);
    // matrix round trip, against an independently assembled 4x4.
    M4 m = M4::Identity();
    m.template topLeftCorner<3, 3>() = q.to_matrix();
    m.template topRightCorner<3, 1>() = t;
    CHECK((h.to_matrix() - m).norm() < tol);
    CHECK((DQ::from_matrix(m).to_matrix() - m).norm() < tol);
    // point transform = 4x4 product = dual-quaternion sandwich h (1 + eps p) h̄*.
    const V p = ts[(n + 3) % ts.size()];
    const V expect = (m * p.homogeneous()).template head<3>();
    CHECK((h.transform(p) - expect).norm() < tol);
    const DQ point{Q::identity(), Q::pure(p)};
    CHECK(((h * point * h.full_conjugate()).dual.vec() - expect).norm() < tol);
    // composition against the 4x4 product, for dual quaternions and RigidTransform.
    const std::size_t k = (n + 1) % rvs.size();
    const RigidTransform<S> a{q, t}, b{Q::from_rotation_vector(rvs[k]), ts[k]};
    const DQ hb = DQ::from_transform(b);
    CHECK(((h * hb).to_matrix() - a.to_matrix() * b.to_matrix()).norm() < tol * 10);
    CHECK(((a * b).to_matrix() - a.to_matrix() * b.to_matrix()).norm() < tol * 10);
    CHECK(((a * p) - expect).norm() < tol);
    // inverse (general and conjugate form) against the matrix inverse.
    CHECK((h.inverse().to_matrix() - m.inverse()).norm() < tol * 10);
    CHECK((h.quaternion_conjugate().to_matrix() - m.inverse()).norm() < tol * 10);
    CHECK((a.inverse().to_matrix() - m.inverse()).norm() < tol * 10);
    // normalisation restores the unit constraints of a perturbed dual quaternion.
    DQ off{h.real * S(2), h.dual * S(2) + h.real * S(0.1)};
    CHECK_FALSE(off.is_unit());
    const DQ fixed = off.normalized();
    CHECK(fixed.is_unit(dbl ? S(1e-12) : S(1e-6)));
    CHECK(hec::difference_norm(fixed.real, h.real) < tol);
    // screw round trip; screw invariants.
    const auto s = h.to_screw();
    CHECK(std::abs(s.direction.norm() - S(1)) < tol);
    // near-zero angles put the axis far away (large moment): compare relative to it.
    CHECK(std::abs(s.direction.dot(s.moment)) < tol * 10 * (S(1) + s.moment.norm()));
    CHECK(s.angle >= S(0));
    const DQ hs = DQ::from_screw(s);
    CHECK((hs.to_matrix() - m).norm() < (dbl ? S(1e-8) : S(5e-3)));
    // the pitch is the translation along the axis; the moment locates it.
    if (s.angle > S(1e-3)) CHECK(std::abs(s.pitch - s.direction.dot(t)) < (dbl ? S(1e-8) : S(1e-3)));
    // conjugates.
    CHECK(h.dual_conjugate().dual == -h.dual);
    CHECK(h.full_conjugate().real == h.real.conjugate());
  }
}

TEST_CASE("screw parameters of known motions") {
  // Rotation by 90 degrees about the z axis through (1, 0, 0), with 0.5 along z.
  const double pi = std::numbers::pi;
  const hec::Quat q = hec::Quat::from_axis_angle({0, 0, 1}, pi / 2);
  const Eigen::Vector3d c(1, 0, 0);
  // p' = R (p - c) + c + d z  =>  t = c - R c + d z
  const Eigen::Vector3d t = c - q.rotate(c) + Eigen::Vector3d(0, 0, 0.5);
  const auto s = hec::DualQuat::from_rotation_translation(q, t).to_screw();
  CHECK(s.angle == doctest::Approx(pi / 2));
  CHECK((s.direction - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);
  CHECK(s.pitch == doctest::Approx(0.5));
  CHECK((s.moment - c.cross(Eigen::Vector3d(0, 0, 1))).norm() < 1e-12);
  // Pure translation: degenerate screw, still round trips.
  const auto st = hec::DualQuat::from_rotation_translation(hec::Quat::identity(), {0, 3, 4}).to_screw();
  CHECK(st.angle == 0);
  CHECK(st.pitch == doctest::Approx(5));
  CHECK((hec::DualQuat::from_screw(st).translation() - Eigen::Vector3d(0, 3, 4)).norm() < 1e-12);
}

TEST_CASE("sclerp follows the screw") {
  const double pi = std::numbers::pi;
  const auto a = hec::DualQuat::identity();
  const auto b = hec::DualQuat::from_rotation_translation(hec::Quat::from_axis_angle({0, 0, 1}, pi / 2), {0, 0, 2});
  const auto mid = hec::sclerp(a, b, 0.5);
  CHECK(mid.is_unit());
  CHECK(hec::angle_between(mid.real, hec::Quat::from_axis_angle({0, 0, 1}, pi / 4)) < 1e-12);
  CHECK((mid.translation() - Eigen::Vector3d(0, 0, 1)).norm() < 1e-12);
  CHECK((hec::sclerp(a, b, 1.0).to_matrix() - b.to_matrix()).norm() < 1e-12);
  CHECK((hec::sclerp(a, b, 0.0).to_matrix() - a.to_matrix()).norm() < 1e-12);
  // -b is the same motion: the interpolation must not take the long way.
  const auto mid2 = hec::sclerp(a, -b, 0.5);
  CHECK((mid2.to_matrix() - mid.to_matrix()).norm() < 1e-12);
}

TEST_CASE("dual quaternion preconditions") {
  const hec::DualQuat zero{hec::Quat::zero(), hec::Quat::zero()};
  CHECK_THROWS_AS(zero.normalized(), hec::PreconditionError);
  CHECK_THROWS_AS(zero.inverse(), hec::PreconditionError);
}
