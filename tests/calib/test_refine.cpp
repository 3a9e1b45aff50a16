// The joint refinement's analytic Jacobian against central differences of its residual, in both
// setups, at estimates near and far from the truth and for residual rotations up to near pi; the
// frame-robust covariance against a linear model whose covariance is known.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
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

// FrameRobustCovariance on a linear model with clustered observations, where the truth is
// known: y = A b + e with e ~ N(0, s^2), 6 clusters of 3 rows, 4 parameters. Least squares
// gives b's covariance s^2 (A^T A)^-1; the leverage-adjusted (CR2) estimate is unbiased for it
// here, the plain sandwich is not (it falls short by about the leverage, a third here).
TEST_CASE("frame-robust covariance: unbiased on a linear model with few clusters, the plain sandwich is not") {
  constexpr int clusters = 6, rows = 3, params = 4;
  constexpr double s = 0.5;
  std::mt19937 rng(11);
  std::normal_distribution<double> n01(0, 1);
  Eigen::MatrixXd A(clusters * rows, params);
  for (int r = 0; r < A.rows(); ++r)
    for (int c = 0; c < params; ++c) A(r, c) = n01(rng);
  const Eigen::MatrixXd H = A.transpose() * A;
  const Eigen::MatrixXd truth = H.inverse() * (s * s);
  std::vector<Eigen::MatrixXd> frame_H;
  for (int k = 0; k < clusters; ++k) {
    const Eigen::MatrixXd Ak = A.middleRows(k * rows, rows);
    frame_H.push_back(Ak.transpose() * Ak);
  }
  Eigen::MatrixXd robust = Eigen::MatrixXd::Zero(params, params), plain = robust;
  constexpr int trials = 4000;
  for (int t = 0; t < trials; ++t) {
    Eigen::VectorXd e(A.rows());
    for (int r = 0; r < e.size(); ++r) e[r] = s * n01(rng);
    const Eigen::VectorXd residual = e - A * H.ldlt().solve(A.transpose() * e);  // at the least-squares optimum
    std::vector<Eigen::VectorXd> frame_g;
    for (int k = 0; k < clusters; ++k)
      frame_g.push_back(A.middleRows(k * rows, rows).transpose() * residual.segment(k * rows, rows));
    FrameRobustCovariance estimate{H};
    for (int k = 0; k < clusters; ++k) estimate.add(frame_H[std::size_t(k)], frame_g[std::size_t(k)]);
    const auto C = estimate.covariance();
    REQUIRE(C);
    robust += *C / trials;
    for (const auto& g : frame_g) {
      const Eigen::MatrixXd step = H.ldlt().solve(g);
      plain += step * step.transpose() / trials;
    }
  }
  for (int d = 0; d < params; ++d) {
    MESSAGE("parameter " << d << ": estimate / truth " << robust(d, d) / truth(d, d) << ", plain sandwich "
                         << plain(d, d) / truth(d, d));
    CHECK(robust(d, d) / truth(d, d) == doctest::Approx(1).epsilon(0.06));
    CHECK(plain(d, d) / truth(d, d) < 0.85);
  }
  // A frame that alone determines a direction cannot be weighed by its leverage: no estimate.
  FrameRobustCovariance lone{H};
  lone.add(H, Eigen::VectorXd::Zero(params));  // frame 0 carries all the information
  for (int k = 1; k < clusters; ++k) lone.add(Eigen::MatrixXd::Zero(params, params), Eigen::VectorXd::Zero(params));
  CHECK_FALSE(lone.covariance());
  // The same from Jacobians: parameter 3 is seen by frame 0 only.
  Eigen::MatrixXd A_lone = A;
  A_lone.col(3).segment(rows, A.rows() - rows).setZero();
  using M4 = Eigen::Matrix<double, 4, 4>;
  FrameRobustCovariance<4> lone_rows{M4(A_lone.transpose() * A_lone)};
  for (int k = 0; k < clusters; ++k)
    lone_rows.add(Eigen::Matrix<double, 3, 4>(A_lone.middleRows(k * rows, rows)), Eigen::Vector3d::Zero().eval());
  CHECK_FALSE(lone_rows.covariance());
}

// Up to a leverage of 0.5 FrameRobustCovariance sums the series of (I - A)^-1/2 instead of a
// decomposition per frame: the same as the exact formula, with many frames (leverages near
// 0.01) and with 12 (near 0.3; a frame above 0.5 is decomposed).
TEST_CASE("frame-robust covariance equals the exact leverage adjustment, by the series and by decomposition") {
  constexpr int rows = 3, params = 4;
  for (const int clusters : {500, 12}) {
    CAPTURE(clusters);
    std::mt19937 rng(5);
    std::normal_distribution<double> n01(0, 1);
    Eigen::MatrixXd A(clusters * rows, params);
    for (int r = 0; r < A.rows(); ++r)
      for (int c = 0; c < params; ++c) A(r, c) = n01(rng) * (1 + c);
    Eigen::VectorXd e(A.rows());
    for (int r = 0; r < e.size(); ++r) e[r] = n01(rng) * (r % 7 == 0 ? 3 : 1);  // not homoscedastic
    const Eigen::MatrixXd H = A.transpose() * A;
    const Eigen::VectorXd residual = e - A * H.ldlt().solve(A.transpose() * e);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eh(H);
    const Eigen::MatrixXd H_inv_sqrt =
        eh.eigenvectors() * eh.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * eh.eigenvectors().transpose();
    FrameRobustCovariance estimate{H};
    Eigen::MatrixXd exact = Eigen::MatrixXd::Zero(params, params);
    for (int k = 0; k < clusters; ++k) {
      const Eigen::MatrixXd Ak = A.middleRows(k * rows, rows);
      const Eigen::MatrixXd Hk = Ak.transpose() * Ak;
      const Eigen::VectorXd gk = Ak.transpose() * residual.segment(k * rows, rows);
      estimate.add(Hk, gk);
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ea(Eigen::MatrixXd::Identity(params, params) -
                                                              H_inv_sqrt * Hk * H_inv_sqrt);
      const Eigen::MatrixXd adjust =
          ea.eigenvectors() * ea.eigenvalues().cwiseSqrt().cwiseInverse().asDiagonal() * ea.eigenvectors().transpose();
      const Eigen::MatrixXd step = H_inv_sqrt * (adjust * (H_inv_sqrt * gk));  // (a column: the general product)
      exact += step * step.transpose();
    }
    const auto C = estimate.covariance();
    REQUIRE(C);
    CHECK((*C - exact).norm() < 1e-8 * exact.norm());
    // The fixed-size form from each frame's Jacobian and residuals (one 3 x 3 decomposition per
    // frame instead of a 4 x 4 one): the same.
    using M4 = Eigen::Matrix<double, 4, 4>;
    FrameRobustCovariance<4> from_rows{M4(H)};
    for (int k = 0; k < clusters; ++k) {
      const Eigen::Matrix<double, 3, 4> Jk = A.middleRows(k * rows, rows);
      const Eigen::Vector3d rk = residual.segment(k * rows, rows);
      from_rows.add(Jk, rk);
    }
    const auto C_rows = from_rows.covariance();
    REQUIRE(C_rows);
    CHECK((Eigen::MatrixXd(*C_rows) - exact).norm() < 1e-8 * exact.norm());
  }
}
