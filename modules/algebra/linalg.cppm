// hec.linalg: the symmetric eigen-decompositions, the QR and the SVD the library needs, in one place,
// and the cross-product matrix.
// (Eigen's Eigenvalues header is included here only: clang-19 mis-merges its templates when
// several modules that import each other include it in their global module fragments.)
module;
#include <Eigen/Core>
#include <cmath>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
export module hec.linalg;

export namespace hec {

/// Eigenvalues ascending, eigenvectors as the matching columns.
template <int N>
struct SymmetricEigen {
  Eigen::Matrix<double, N, 1> values;
  Eigen::Matrix<double, N, N> vectors;
  bool ok = true;
};

}  // namespace hec

namespace hec::detail {
template <int N>
SymmetricEigen<N> symmetric_eigen_of(const Eigen::Matrix<double, N, N>& m) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(m);
  return {es.eigenvalues(), es.eigenvectors(), es.info() == Eigen::Success};
}
}  // namespace hec::detail

export namespace hec {

// One overload per size the library decomposes (the solver is instantiated here only).
SymmetricEigen<2> symmetric_eigen(const Eigen::Matrix<double, 2, 2>& m) { return detail::symmetric_eigen_of<2>(m); }
SymmetricEigen<3> symmetric_eigen(const Eigen::Matrix<double, 3, 3>& m) { return detail::symmetric_eigen_of<3>(m); }
SymmetricEigen<4> symmetric_eigen(const Eigen::Matrix<double, 4, 4>& m) { return detail::symmetric_eigen_of<4>(m); }
SymmetricEigen<6> symmetric_eigen(const Eigen::Matrix<double, 6, 6>& m) { return detail::symmetric_eigen_of<6>(m); }
SymmetricEigen<8> symmetric_eigen(const Eigen::Matrix<double, 8, 8>& m) { return detail::symmetric_eigen_of<8>(m); }
SymmetricEigen<9> symmetric_eigen(const Eigen::Matrix<double, 9, 9>& m) { return detail::symmetric_eigen_of<9>(m); }
SymmetricEigen<12> symmetric_eigen(const Eigen::Matrix<double, 12, 12>& m) { return detail::symmetric_eigen_of<12>(m); }
SymmetricEigen<Eigen::Dynamic> symmetric_eigen(const Eigen::MatrixXd& m) {
  return detail::symmetric_eigen_of<Eigen::Dynamic>(m);
}

/// Eigenvectors of the two smallest eigenvalues of a positive semi-definite 8 x 8 matrix (`smallest`
/// first), by inverse subspace iteration (the inverse from a Cholesky factor): several times quicker
/// than the full decomposition when those two lie far below the rest, as for the normal matrix of a
/// hand-eye sample, where it settles in about three steps. Where the iteration does not settle (eigenvalues close
/// together), or the matrix is not semi-definite, the full decomposition answers.
struct SmallestPair8 {
  Eigen::Matrix<double, 8, 1> smallest, next;
  bool ok = true;
};

SmallestPair8 two_smallest_eigenvectors(const Eigen::Matrix<double, 8, 8>& m) {
  using Matrix8 = Eigen::Matrix<double, 8, 8>;
  using Basis = Eigen::Matrix<double, 8, 2>;
  auto full = [&] {
    const auto e = symmetric_eigen(m);
    return SmallestPair8{e.vectors.col(0), e.vectors.col(1), e.ok && e.values.allFinite()};
  };
  // A shift far below any eigenvalue that matters keeps an exactly singular matrix factorable.
  const double shift = 1e-13 * m.trace() + 1e-300;
  if (!std::isfinite(m.trace())) return full();
  // The inverse of m + shift I once, from its Cholesky factor L (inverse = L^-T L^-1), so that
  // each step is one small product. Written out: at 8 x 8, Eigen's solvers go through blocked
  // kernels that cost several times the arithmetic.
  double L[8][8] = {}, L_inv[8][8] = {};
  for (int j = 0; j < 8; ++j) {
    double d = m(j, j) + shift;
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0)) return full();  // not positive definite
    L[j][j] = std::sqrt(d);
    for (int i = j + 1; i < 8; ++i) {
      double x = m(i, j);
      for (int k = 0; k < j; ++k) x -= L[i][k] * L[j][k];
      L[i][j] = x / L[j][j];
    }
  }
  for (int j = 0; j < 8; ++j) {
    L_inv[j][j] = 1 / L[j][j];
    for (int i = j + 1; i < 8; ++i) {
      double x = 0;
      for (int k = j; k < i; ++k) x -= L[i][k] * L_inv[k][j];
      L_inv[i][j] = x / L[i][i];
    }
  }
  Matrix8 inverse;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j <= i; ++j) {
      double x = 0;
      for (int k = i; k < 8; ++k) x += L_inv[k][i] * L_inv[k][j];
      inverse(i, j) = inverse(j, i) = x;
    }
  auto orthonormalise = [](Basis& b) {
    b.col(0).normalize();
    b.col(1) -= b.col(0).dot(b.col(1)) * b.col(0);
    b.col(1).normalize();
  };
  Basis X;  // a fixed start, with a share of every direction but in contrived cases
  for (int i = 0; i < 8; ++i) {
    X(i, 0) = 1.0 + 0.1 * i;
    X(i, 1) = (i % 2 ? -1.0 : 1.0) * (1.0 + 0.07 * i * i);
  }
  orthonormalise(X);
  bool settled = false;
  for (int it = 0; it < 60 && !settled; ++it) {
    Basis Y = inverse.lazyProduct(X);
    orthonormalise(Y);
    // The subspaces agree when X^T Y is a rotation: |det| = 1.
    const Eigen::Matrix2d overlap = X.transpose().lazyProduct(Y);
    settled = std::abs(1 - std::abs(overlap.determinant())) < 1e-15;
    X = Y;
  }
  if (!settled || !X.allFinite()) return full();
  // Rayleigh-Ritz in the subspace found. (A start without a share of it would still get one
  // from rounding, which each step then magnifies.)
  const Basis mX = m.lazyProduct(X);
  const Eigen::Matrix2d small = X.transpose().lazyProduct(mX);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es;
  es.computeDirect(small);
  return {X.lazyProduct(es.eigenvectors().col(0)), X.lazyProduct(es.eigenvectors().col(1)), true};
}

/// [v]x, the matrix of the cross product: [v]x w = v x w.
Eigen::Matrix<double, 3, 3> cross_matrix(const Eigen::Matrix<double, 3, 1>& v) {
  Eigen::Matrix<double, 3, 3> m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

/// The 8 x 8 upper-triangular factor R of a tall matrix T with 8 columns whose rows arrive in
/// blocks (T = Q R, so T and R have the same singular values and right singular vectors, and
/// nothing is squared as in T^T T). Rows are gathered and folded into R by Householder QR every
/// `fold_rows` rows, so memory stays fixed however many rows arrive.
class TriangularFactor8 {
 public:
  static constexpr int fold_rows = 240;

  template <int Rows>
  void add(const Eigen::Matrix<double, Rows, 8>& rows) {
    if (used_ + Rows > buffer_.rows()) fold();
    buffer_.middleRows<Rows>(used_) = rows;
    used_ += Rows;
  }

  /// R; T^T T = R^T R.
  Eigen::Matrix<double, 8, 8> factor() {
    fold();
    return buffer_.topRows<8>();
  }

 private:
  void fold() {
    if (used_ <= 8) return;
    // A bounded-size matrix type: no heap allocation per fold.
    using Rows = Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::ColMajor, fold_rows + 8, 8>;
    const Eigen::HouseholderQR<Rows> qr(Rows(buffer_.topRows(used_)));
    const Eigen::Matrix<double, 8, 8> R = qr.matrixQR().topRows<8>().template triangularView<Eigen::Upper>();
    buffer_.topRows<8>() = R;
    used_ = 8;
  }

  Eigen::Matrix<double, fold_rows + 8, 8> buffer_ = initial_buffer();
  int used_ = 8;  // the first 8 rows hold R (zero at first); rows beyond used_ are not read

  static Eigen::Matrix<double, fold_rows + 8, 8> initial_buffer() {
    Eigen::Matrix<double, fold_rows + 8, 8> b;  // uninitialised but for R's rows
    b.topRows<8>().setZero();
    return b;
  }
};

/// Singular values (descending) and right singular vectors (matching columns) of an 8 x 8 matrix,
/// by one-sided Jacobi rotations: accurate also for the smallest values.
struct SingularValues8 {
  Eigen::Matrix<double, 8, 1> values;
  Eigen::Matrix<double, 8, 8> V;
  bool ok = true;
};

SingularValues8 singular_values(const Eigen::Matrix<double, 8, 8>& m) {
  // Square: no QR preconditioning needed (the caller passes a triangular factor already).
  const Eigen::JacobiSVD<Eigen::Matrix<double, 8, 8>, Eigen::NoQRPreconditioner> svd(m, Eigen::ComputeFullV);
  return {svd.singularValues(), svd.matrixV(), svd.info() == Eigen::Success && svd.singularValues().allFinite()};
}

/// The orthogonal matrix nearest to m (Frobenius norm): U V^T of m = U S V^T, the polar factor.
Eigen::Matrix<double, 3, 3> orthogonal_polar_factor(const Eigen::Matrix<double, 3, 3>& m) {
  const Eigen::JacobiSVD<Eigen::Matrix<double, 3, 3>> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

}  // namespace hec
