// The joint refinement's analytic Jacobian against central differences of its residual, in both
// setups, at estimates near and far from the truth and for residual rotations up to near pi.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::make_synthetic;

namespace {
/// Central differences of joint_residual in the coordinates of perturb_joint, with the step
/// that balances truncation (h^2) and rounding (eps / h).
Eigen::Matrix<double, 6, 12> numeric_jacobian(const Pose& X, const Pose& Y, const Observation& f, Setup setup,
                                              double sr, double st) {
  constexpr double h = 5e-6;
  Eigen::Matrix<double, 6, 12> J;
  for (int d = 0; d < 12; ++d) {
    Eigen::Matrix<double, 12, 1> delta = Eigen::Matrix<double, 12, 1>::Zero();
    delta[d] = h;
    const auto [Xp, Yp] = perturb_joint(X, Y, delta);
    const auto [Xm, Ym] = perturb_joint(X, Y, -delta);
    J.col(d) = (joint_residual(Xp, Yp, f, setup, sr, st) - joint_residual(Xm, Ym, f, setup, sr, st)) / (2 * h);
  }
  return J;
}
}  // namespace

TEST_CASE("analytic Jacobian of the joint residual equals central differences") {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  int checked = 0;
  for (Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    const auto s = make_synthetic(12, 3, setup, 0.05, 0.002, 0.05, 0.002);
    // Estimates off the truth by up to ~170 degrees, so the residual rotations cover (0, pi).
    for (double off : {0.0, 0.01, 0.3, 1.5, 2.9}) {
      const Pose X{
          (Quat::from_rotation_vector(Vector3<double>(n(rng), n(rng), n(rng)).normalized() * off) * s.X.q).normalized(),
          s.X.t + Vector3<double>(n(rng), n(rng), n(rng)) * (0.05 * off)};
      const Pose Y{s.Y.q, s.Y.t + Vector3<double>(n(rng), n(rng), n(rng)) * (0.05 * off)};
      for (const auto& f : s.frames) {
        for (double scale : {1.0, 1e-3}) {  // the residual weights, as the refinement's robust scales
          CAPTURE(off);
          CAPTURE(scale);
          const auto r = joint_residual(X, Y, f, setup, scale, 10 * scale);
          if (r.head<3>().norm() * scale > 3.1) continue;  // at pi the log map jumps: no derivative
          const auto analytic = joint_residual_with_jacobian(X, Y, f, setup, scale, 10 * scale);
          CHECK((analytic.residual - r).norm() <= 1e-12 * (1 + r.norm()));
          const Eigen::Matrix<double, 6, 12> numeric = numeric_jacobian(X, Y, f, setup, scale, 10 * scale);
          CHECK((analytic.J - numeric).norm() <= 1e-6 * (1 + numeric.norm()));
          ++checked;
        }
      }
    }
  }
  CHECK(checked > 150);
}
