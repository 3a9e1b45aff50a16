// hec.linalg: the symmetric eigen-decompositions the library needs, in one place.
// (Eigen's Eigenvalues header is included here only: clang-19 mis-merges its templates when
// several modules that import each other include it in their global module fragments.)
module;
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
export module hec.linalg;

export namespace hec {

/// Eigenvalues ascending, eigenvectors as the matching columns.
template <int N>
struct SymmetricEigen {
  Eigen::Matrix<double, N, 1> values;
  Eigen::Matrix<double, N, N> vectors;
  bool ok = true;
};

SymmetricEigen<3> symmetric_eigen(const Eigen::Matrix<double, 3, 3>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 3, 3>> es(m);
  return {es.eigenvalues(), es.eigenvectors(), es.info() == Eigen::Success};
}
SymmetricEigen<4> symmetric_eigen(const Eigen::Matrix<double, 4, 4>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 4, 4>> es(m);
  return {es.eigenvalues(), es.eigenvectors(), es.info() == Eigen::Success};
}
SymmetricEigen<8> symmetric_eigen(const Eigen::Matrix<double, 8, 8>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 8, 8>> es(m);
  return {es.eigenvalues(), es.eigenvectors(), es.info() == Eigen::Success};
}

}  // namespace hec
