// hec.linalg: the quick null-space pair used for RANSAC samples against the full symmetric
// eigen-decomposition, on spectra from well separated to clustered and exactly singular.

#include <doctest/doctest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>

import hec.linalg;

namespace {
using M8 = Eigen::Matrix<double, 8, 8>;

/// Q diag(values) Q^T with a random orthogonal Q.
M8 with_spectrum(const Eigen::Matrix<double, 8, 1>& values, std::mt19937& rng) {
  std::normal_distribution<double> n;
  M8 G;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) G(i, j) = n(rng);
  M8 Q = M8::Zero();  // Gram-Schmidt of G's columns
  for (int j = 0; j < 8; ++j) {
    Eigen::Matrix<double, 8, 1> v = G.col(j);
    for (int k = 0; k < j; ++k)
      v -= Q.col(k) * Q.col(k).dot(v);  // (matrix * scalar: clang-19 modules mis-link scalar * matrix)
    Q.col(j) = v.normalized();
  }
  return Q * values.asDiagonal() * Q.transpose();
}
}  // namespace

TEST_CASE("the two smallest eigenvectors match the full decomposition") {
  std::mt19937 rng(7);
  int cases = 0;
  for (double small : {0.0, 1e-14, 1e-10, 1e-6, 1e-3, 0.1, 0.5}) {
    for (int rep = 0; rep < 20; ++rep) {
      CAPTURE(small);
      // Two small eigenvalues (distinct, so each vector is defined up to sign), six of order one.
      Eigen::Matrix<double, 8, 1> values;
      values << small, 2 * small + (small == 0 ? 0 : small), 1, 1.5, 2, 3, 5, 8;
      if (small == 0) values[1] = 1e-16;
      const M8 N = with_spectrum(values, rng);
      const auto quick = hec::two_smallest_eigenvectors(N);
      const auto full = hec::symmetric_eigen(N);
      REQUIRE(quick.ok);
      // The same subspace, and in it the same vectors up to sign.
      Eigen::Matrix<double, 8, 2> A, B;
      A << full.vectors.col(0), full.vectors.col(1);
      B << quick.smallest, quick.next;
      CHECK(std::abs((A.transpose() * B).determinant()) == doctest::Approx(1).epsilon(1e-9));
      if (small >= 1e-6) {  // separated enough for each vector on its own
        CHECK(std::abs(quick.smallest.dot(full.vectors.col(0))) == doctest::Approx(1).epsilon(1e-9));
        CHECK(std::abs(quick.next.dot(full.vectors.col(1))) == doctest::Approx(1).epsilon(1e-9));
      }
      ++cases;
    }
  }
  CHECK(cases == 140);
}

TEST_CASE("a clustered spectrum, an indefinite and a non-finite matrix still get an answer or a refusal") {
  std::mt19937 rng(3);
  // Eigenvalues 1.0, 1.01, 1.02 ...: the iteration settles slowly; the answer must still be the
  // two smallest.
  Eigen::Matrix<double, 8, 1> values;
  values << 1.0, 1.01, 1.02, 1.03, 1.04, 1.05, 1.06, 1.07;
  const M8 N = with_spectrum(values, rng);
  const auto quick = hec::two_smallest_eigenvectors(N);
  const auto full = hec::symmetric_eigen(N);
  REQUIRE(quick.ok);
  CHECK(std::abs(quick.smallest.dot(full.vectors.col(0))) == doctest::Approx(1).epsilon(1e-6));
  // Not semi-definite (rounding can make a normal matrix so): the full decomposition answers.
  values << -1e-3, 1e-4, 1, 1.5, 2, 3, 5, 8;
  const M8 indefinite = with_spectrum(values, rng);
  const auto quick_indefinite = hec::two_smallest_eigenvectors(indefinite);
  const auto full_indefinite = hec::symmetric_eigen(indefinite);
  REQUIRE(quick_indefinite.ok);
  CHECK(std::abs(quick_indefinite.smallest.dot(full_indefinite.vectors.col(0))) == doctest::Approx(1).epsilon(1e-9));
  CHECK(std::abs(quick_indefinite.next.dot(full_indefinite.vectors.col(1))) == doctest::Approx(1).epsilon(1e-9));
  M8 bad = N;
  bad(2, 3) = bad(3, 2) = std::numeric_limits<double>::quiet_NaN();
  CHECK_FALSE(hec::two_smallest_eigenvectors(bad).ok);
}
