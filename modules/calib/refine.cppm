// hec.refine: non-linear refinement (the step Schmidt et al. 2003 announce as future work):
// Levenberg-Marquardt on SE(3) x SE(3) for X and the by-product Y together, minimising the
// per-frame error between measured and predicted camera_T_target, weighted by the robust
// scales of its rotation and translation parts (so the result does not depend on units), and
// the first-order covariance of X at the optimum.
module;
#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>
export module hec.refine;

export import hec.observation;
import hec.check;
import hec.linalg;
import hec.model;

export namespace hec {

/// A pose perturbed by delta = (rotation vector, translation), applied on the left: the
/// coordinates of the refinements' steps and covariances (hec.refine, hec.image).
Pose perturb_left(const Pose& X, const Eigen::Matrix<double, 6, 1>& delta) {
  return {(Quat::from_rotation_vector(delta.head<3>()) * X.q).normalized(), X.t + delta.tail<3>()};
}

/// Frame-robust covariance of the parameters at an optimum of a sum of per-frame costs: the
/// sandwich H^-1 (sum_i u_i u_i^T) H^-1 over the frames as independent clusters, each frame's
/// gradient g_i first scaled by its leverage, u_i = (I - H_i H^-1)^-1/2 g_i (H the information
/// of all frames, H_i frame i's share of it; Bell & McCaffrey's CR2). Like the plain sandwich it
/// needs no residual weights to be right (noise from the robot rather than the camera); unlike
/// it, it does not shrink on few frames, where the plain sandwich falls short by about the
/// leverage and the jackknife (the power -1) overshoots. Frames are added one at a time, so
/// nothing per frame is kept. P: the parameter count when fixed (the joint refinement's 12),
/// Eigen::Dynamic otherwise.
template <int P = Eigen::Dynamic>
class FrameRobustCovariance {
 public:
  using Matrix = Eigen::Matrix<double, P, P>;
  using Vector = Eigen::Matrix<double, P, 1>;

  /// H: the information of all frames; not positive definite leaves the estimate empty.
  explicit FrameRobustCovariance(const Matrix& H) : C_(Matrix::Zero(H.rows(), H.cols())) {
    const auto e = symmetric_eigen(H);
    ok_ = e.ok && e.values.minCoeff() > 0;
    if (!ok_) return;
    H_inv_ = times(e.vectors * e.values.cwiseInverse().asDiagonal(), e.vectors.transpose());
    H_inv_sqrt_ = times(e.vectors * e.values.cwiseSqrt().cwiseInverse().asDiagonal(), e.vectors.transpose());
  }

  /// Frame i's share of the information and of the gradient at the optimum.
  void add(const Matrix& H_i, const Vector& g_i) {
    if (!ok_) return;
    ++frames_;
    // tr A_i, A_i = H^-1/2 H_i H^-1/2 (both symmetric): A_i's eigenvalues lie in [0, 1], and
    // below the trace.
    const double leverage = H_inv_.cwiseProduct(H_i).sum();
    Column step;  // H^-1 u_i
    if (leverage <= series_leverage) {
      // H^-1/2 (I - A_i)^-1/2 H^-1/2 g_i = sum_k c_k (H^-1 H_i)^k H^-1 g_i, c_k = binom(2k, k) / 4^k:
      // a few products with a vector instead of a decomposition per frame. The terms stop once
      // what the rest can add, at most c_k tr^k / (1 - tr) of the first term, is below 1e-10.
      Column term = times(H_inv_, Column(g_i));
      step = term;
      double c = 1, power = 1;
      for (int k = 1; c * power / (1 - leverage) > 1e-10; ++k) {
        term = times(H_inv_, times(H_i, term));
        c *= (2.0 * k - 1) / (2.0 * k);
        power *= leverage;
        step += term * c;
      }
    } else {
      // In the symmetric form H^-1 u_i = H^-1/2 (I - A_i)^-1/2 H^-1/2 g_i.
      const Matrix I_minus_A = Matrix::Identity(H_i.rows(), H_i.cols()) - times(times(H_inv_sqrt_, H_i), H_inv_sqrt_);
      const auto e = symmetric_eigen(I_minus_A);
      if (!e.ok || !(e.values.minCoeff() > 1e-12)) {  // this frame alone determines a direction
        ok_ = false;
        return;
      }
      const Matrix adjust = times(e.vectors * e.values.cwiseSqrt().cwiseInverse().asDiagonal(), e.vectors.transpose());
      step = times(H_inv_sqrt_, times(adjust, times(H_inv_sqrt_, Column(g_i))));
    }
    C_ += times(step, step.transpose());
  }

  /// The same from frame i's Jacobian J_i (M residuals) and residuals r_i, H_i = J_i^T J_i and
  /// g_i = J_i^T r_i, when M < P: A_i = B^T B with B = J_i H^-1/2, so (I - A_i)^-1/2 =
  /// I + B^T f(K) B with K = B B^T = J_i H^-1 J_i^T and f(k) = ((1 - k)^-1/2 - 1) / k
  /// = 1 / (s (1 + s)), s = sqrt(1 - k) (no cancellation at small k), which gives
  ///   H^-1 u_i = z + H^-1 J_i^T f(K) J_i z,  z = H^-1 g_i:
  /// one M x M decomposition per frame instead of a P x P one.
  template <int M>
  void add(const Eigen::Matrix<double, M, P>& J_i, const Eigen::Matrix<double, M, 1>& r_i)
    requires(P != Eigen::Dynamic && M < P)
  {
    if (!ok_) return;
    ++frames_;
    using MatrixM = Eigen::Matrix<double, M, M>;
    const Eigen::Matrix<double, M, P> JH = times(J_i, H_inv_);
    const MatrixM K = times(JH, J_i.transpose());
    const auto e = symmetric_eigen(K);
    // K's eigenvalues are A_i's non-zero ones, in [0, 1]; one at 1: this frame alone determines
    // a direction.
    if (!e.ok || !(e.values.maxCoeff() < 1 - 1e-12)) {
      ok_ = false;
      return;
    }
    Eigen::Matrix<double, M, 1> f;
    for (int k = 0; k < M; ++k) {
      const double s = std::sqrt(1 - std::max(0.0, e.values[k]));
      f[k] = 1 / (s * (1 + s));
    }
    const MatrixM fK = times(e.vectors * f.asDiagonal(), e.vectors.transpose());
    const Vector z = times(JH.transpose(), r_i);  // H^-1 J_i^T r_i (H^-1 is symmetric)
    const Vector step = z + times(JH.transpose(), times(fK, times(J_i, z)));
    C_ += times(step, step.transpose());
  }

  /// Empty when H was not positive definite, a frame alone determined a direction, or fewer
  /// than two frames were added.
  std::optional<Matrix> covariance() const {
    if (!ok_ || frames_ < 2 || !C_.allFinite()) return std::nullopt;
    return C_;
  }

 private:
  /// A vector as a one-column matrix: with dynamic sizes Eigen's general product, not its
  /// outer-product path, and the transposed one-row matrix alike.
  using Column = std::conditional_t<P == Eigen::Dynamic, Eigen::MatrixXd, Vector>;
  /// Products evaluated coefficient by coefficient when the sizes are fixed (Eigen's blocked
  /// kernels cost more than the arithmetic at 12 x 12), by the general kernels otherwise.
  template <class A, class B>
  static auto times(const A& a, const B& b) {
    if constexpr (P == Eigen::Dynamic)
      return Eigen::MatrixXd(a * b);
    else
      return typename Eigen::internal::plain_matrix_type<decltype(a.lazyProduct(b))>::type(a.lazyProduct(b));
  }
  /// Up to this leverage the series (at most about 40 terms), above it a decomposition.
  static constexpr double series_leverage = 0.5;
  Matrix C_, H_inv_, H_inv_sqrt_;
  bool ok_ = false;
  std::size_t frames_ = 0;
};
FrameRobustCovariance(const Eigen::MatrixXd&) -> FrameRobustCovariance<Eigen::Dynamic>;

/// Result of the joint refinement of X and Y.
struct JointRefinementResult {
  Pose X, Y;
  int iterations = 0;
  double initial_cost = 0, final_cost = 0;
  /// Covariance of X at the optimum, in the coordinates of perturb_left (rotation vector in
  /// radians, then translation): (J^T J)^-1 times the variance factor final_cost / (6n - 12),
  /// so the residual weights need only be right in their ratio. Empty when n < 3 or J^T J is
  /// singular.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance;
  /// The same from the spread of the frames' own gradients (FrameRobustCovariance): right
  /// also when the residual weights are wrong in their ratio or frame (noise from the robot
  /// rather than the camera), noisier on few frames. Empty when a frame alone determines a
  /// direction.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance_frames;
};

/// Weighted per-frame residual of the joint refinement: the error between the measured and the
/// predicted camera_T_target, E = C_f^-1 C_pred with C_pred = predicted_camera_T_target(
/// base_T_hand_f, X, Y), as (rotation vector of E / rotation_scale, translation of E /
/// translation_scale). Precondition: f has a camera pose.
Eigen::Matrix<double, 6, 1> joint_residual(const Pose& X, const Pose& Y, const Observation& f, Setup setup,
                                           double rotation_scale, double translation_scale) {
  const Pose e = f.camera_T_target->inverse() * predicted_camera_T_target(f.base_T_hand, X, Y, setup);
  Eigen::Matrix<double, 6, 1> r;
  r << e.q.to_rotation_vector() * (1 / rotation_scale), e.t * (1 / translation_scale);
  return r;
}

/// X and Y both perturbed by a 12-vector (X's 6 first), each as in perturb_left.
std::pair<Pose, Pose> perturb_joint(const Pose& X, const Pose& Y, const Eigen::Matrix<double, 12, 1>& d) {
  return {perturb_left(X, d.head<6>()), perturb_left(Y, d.tail<6>())};
}

/// The weights of the joint refinement's residuals: the rotation part divided by
/// rotation_scale, the translation part (target frame) by translation_scale; or, per frame (in
/// the order of the frames refined), a 6 x 6 weight M_f applied to the unweighted residual
/// (log R_E, t_E): M_f = Sigma_f^-1/2 of the frame's noise (frame_noise_weights), the
/// maximum-likelihood weight, which also weighs an anisotropic camera translation noise (PnP's
/// depth is the least certain) and the correlation of rotation and translation errors that the
/// robot's rotation noise brings through its lever arm.
struct JointWeights {
  double rotation_scale = 1, translation_scale = 1;
  std::vector<Eigen::Matrix<double, 6, 6>> frame_weights;  ///< empty: the scales
};

/// The noise of the frames, as the joint refinement's maximum-likelihood weights need it: the
/// camera's rotation noise (isotropic, about the target: radians) and translation noise
/// (covariance in the camera frame), and the robot's rotation and translation noise (isotropic,
/// at the hand). Lengths in the unit of the frames.
struct FrameNoise {
  double camera_rotation_sigma = 0;
  Matrix3<double> camera_translation_covariance = Matrix3<double>::Zero();
  double robot_rotation_sigma = 0, robot_translation_sigma = 0;
};

/// The covariance of a frame's unweighted residual (log R_E, t_E) in the target frame at (X, Y):
/// the camera's noise as it is, the robot's through the adjoint of target_T_hand (a rotation of the
/// hand by phi turns the target by R phi and moves it by t x R phi, t the hand in the target frame).
Eigen::Matrix<double, 6, 6> frame_residual_covariance(const FrameNoise& noise, const Pose& X, const Pose& Y,
                                                      const Observation& f, Setup setup) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  const Pose& C = *f.camera_T_target;
  const Matrix3<double> Rc = C.q.to_matrix();
  Mat6 S = Mat6::Zero();
  S.topLeftCorner<3, 3>() = Matrix3<double>::Identity() * (noise.camera_rotation_sigma * noise.camera_rotation_sigma);
  S.bottomRightCorner<3, 3>() = Rc.transpose() * noise.camera_translation_covariance * Rc;
  const Pose target_T_hand = setup == Setup::eye_in_hand ? C.inverse() * X.inverse() : Y.inverse();
  const Matrix3<double> R = target_T_hand.rotation_matrix();
  Eigen::Matrix<double, 6, 6> A = Mat6::Zero();
  A.topLeftCorner<3, 3>() = R;
  A.bottomLeftCorner<3, 3>() = cross_matrix(target_T_hand.t) * R;
  A.bottomRightCorner<3, 3>() = R;
  Mat6 D = Mat6::Zero();
  D.topLeftCorner<3, 3>() = Matrix3<double>::Identity() * (noise.robot_rotation_sigma * noise.robot_rotation_sigma);
  D.bottomRightCorner<3, 3>() =
      Matrix3<double>::Identity() * (noise.robot_translation_sigma * noise.robot_translation_sigma);
  S += A * D * A.transpose();
  return S;
}

/// The frames' noise that their residuals at (X, Y) show: a moment fit of the residuals' second
/// moments r_f r_f^T to frame_residual_covariance, which is linear in the camera's rotation
/// variance, the six entries of its translation covariance, and the robot's rotation and
/// translation variances. Directions the frames cannot tell apart (an isotropic robot translation
/// noise of an eye-in-hand camera is one with the camera's) are split by the least-norm solution;
/// negative variances are set to zero and the rest fitted again; the camera's covariance is kept
/// positive definite. Empty with fewer than 30 frames (within the trimming) or when nothing
/// positive is left. With `isotropic_camera`, the camera's translation noise is one variance
/// (four unknowns in all), which 10 frames determine.
std::optional<FrameNoise> estimate_frame_noise(const Pose& X, const Pose& Y, std::span<const Observation> frames,
                                               Setup setup, bool isotropic_camera = false) {
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  constexpr int K = 9;  // a, then S_xx S_yy S_zz S_xy S_xz S_yz (camera frame), then b, c
  // Nine variances from fewer frames are too uncertain to weigh by (the isotropic weights do
  // better there).
  const std::size_t min_frames = isotropic_camera ? 10 : 30;
  if (frames.size() < min_frames) return std::nullopt;
  std::vector<std::array<Mat6, K>> bases;
  std::vector<Mat6> moments;
  bases.reserve(frames.size());
  // The fit in residuals scaled by their typical sizes (rotation and translation alike), so that
  // neither part's entries outweigh the other's.
  std::vector<Eigen::Matrix<double, 6, 1>> residuals;
  std::vector<double> rot_len, trans_len;
  for (const auto& f : frames) {
    const Pose E = f.camera_T_target->inverse() * predicted_camera_T_target(f.base_T_hand, X, Y, setup);
    Eigen::Matrix<double, 6, 1> r;
    r << E.q.to_rotation_vector(), E.t;
    residuals.push_back(r);
    rot_len.push_back(r.head<3>().norm());
    trans_len.push_back(r.tail<3>().norm());
  }
  std::nth_element(rot_len.begin(), rot_len.begin() + std::ptrdiff_t(rot_len.size() / 2), rot_len.end());
  std::nth_element(trans_len.begin(), trans_len.begin() + std::ptrdiff_t(trans_len.size() / 2), trans_len.end());
  const double s_r = rot_len[rot_len.size() / 2], s_t = trans_len[trans_len.size() / 2];
  if (!(s_r > 0 && s_t > 0)) return std::nullopt;
  Eigen::Matrix<double, 6, 1> scale;
  scale << 1 / s_r, 1 / s_r, 1 / s_r, 1 / s_t, 1 / s_t, 1 / s_t;
  const Mat6 Ds = scale.asDiagonal();
  // Frames whose scaled residual is beyond 3 times the median do not enter the moments (their
  // squares would decide them): the spikes that RANSAC let through.
  std::vector<double> len(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) len[i] = (Ds * residuals[i]).norm();
  std::vector<double> sorted(len);
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
  const double cut = 3 * sorted[sorted.size() / 2];
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (!(len[i] <= cut)) continue;
    const Observation& f = frames[i];
    const Pose& C = *f.camera_T_target;
    const Eigen::Matrix<double, 6, 1> r = Ds * residuals[i];
    moments.push_back(r * r.transpose());
    const Matrix3<double> Rc = C.q.to_matrix();
    const Pose target_T_hand = setup == Setup::eye_in_hand ? C.inverse() * X.inverse() : Y.inverse();
    const Matrix3<double> R = target_T_hand.rotation_matrix();
    Mat6 A = Mat6::Zero();
    A.topLeftCorner<3, 3>() = R;
    A.bottomLeftCorner<3, 3>() = cross_matrix(target_T_hand.t) * R;
    A.bottomRightCorner<3, 3>() = R;
    std::array<Mat6, K> B;
    for (auto& b : B) b.setZero();
    B[0].topLeftCorner<3, 3>().setIdentity();
    const std::array<std::pair<int, int>, 6> entries{{{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}}};
    for (int k = 0; k < 6; ++k) {
      Matrix3<double> U = Matrix3<double>::Zero();
      U(entries[std::size_t(k)].first, entries[std::size_t(k)].second) = 1;
      U(entries[std::size_t(k)].second, entries[std::size_t(k)].first) = 1;
      B[std::size_t(1 + k)].bottomRightCorner<3, 3>() = Rc.transpose() * U * Rc;
    }
    if (isotropic_camera) {
      // S = s I: one unknown (S_xx), the others zero.
      for (int k = 1; k <= 6; ++k) B[std::size_t(k)].setZero();
      B[1].bottomRightCorner<3, 3>().setIdentity();
    }
    Mat6 Dr = Mat6::Zero(), Dt = Mat6::Zero();
    Dr.topLeftCorner<3, 3>().setIdentity();
    Dt.bottomRightCorner<3, 3>().setIdentity();
    B[7] = A * Dr * A.transpose();
    B[8] = A * Dt * A.transpose();
    for (auto& b : B) b = Ds * b * Ds;
    bases.push_back(B);
  }
  if (moments.size() < min_frames) return std::nullopt;
  std::array<bool, K> active;
  active.fill(true);
  if (isotropic_camera)
    for (int k = 2; k <= 6; ++k) active[std::size_t(k)] = false;
  Eigen::Matrix<double, K, 1> theta = Eigen::Matrix<double, K, 1>::Zero();
  for (int round = 0; round < 4; ++round) {
    Eigen::Matrix<double, K, K> G = Eigen::Matrix<double, K, K>::Zero();
    Eigen::Matrix<double, K, 1> h = Eigen::Matrix<double, K, 1>::Zero();
    for (std::size_t f = 0; f < moments.size(); ++f)
      for (int k = 0; k < K; ++k) {
        if (!active[std::size_t(k)]) continue;
        h[k] += (bases[f][std::size_t(k)].array() * moments[f].array()).sum();
        for (int l = 0; l < K; ++l)
          if (active[std::size_t(l)])
            G(k, l) += (bases[f][std::size_t(k)].array() * bases[f][std::size_t(l)].array()).sum();
      }
    for (int k = 0; k < K; ++k)
      if (!active[std::size_t(k)]) G(k, k) = 1;
    // The least-norm solution in Jacobi-scaled unknowns: directions of G below 1e-9 of its largest
    // (those the frames cannot tell apart) left out.
    Eigen::Matrix<double, K, 1> d = G.diagonal().cwiseMax(1e-300).cwiseSqrt();
    const Eigen::Matrix<double, K, K> Gs = d.cwiseInverse().asDiagonal() * G * d.cwiseInverse().asDiagonal();
    const Eigen::Matrix<double, K, 1> hs = d.cwiseInverse().asDiagonal() * h;
    const auto e = symmetric_eigen(Eigen::Matrix<double, K, K>((Gs + Gs.transpose()) * 0.5));
    if (!e.ok) return std::nullopt;
    Eigen::Matrix<double, K, 1> u = Eigen::Matrix<double, K, 1>::Zero();
    const double top = e.values.maxCoeff();
    for (int k = 0; k < K; ++k)
      if (e.values[k] > 1e-9 * top) u += e.vectors.col(k) * (e.vectors.col(k).dot(hs) / e.values[k]);
    theta = d.cwiseInverse().asDiagonal() * u;
    for (int k = 0; k < K; ++k)
      if (!active[std::size_t(k)]) theta[k] = 0;
    bool changed = false;
    for (int k : {0, 1, 7, 8})
      if ((k != 1 || isotropic_camera) && active[std::size_t(k)] && theta[k] < 0) {
        active[std::size_t(k)] = false;
        changed = true;
      }
    if (!changed) break;
  }
  FrameNoise n;
  n.camera_rotation_sigma = std::sqrt(std::max(0.0, theta[0]));
  Matrix3<double> S;
  if (isotropic_camera) theta[2] = theta[3] = theta[1];
  S << theta[1], theta[4], theta[5], theta[4], theta[2], theta[6], theta[5], theta[6], theta[3];
  const auto es = symmetric_eigen(S);
  if (!es.ok) return std::nullopt;
  // Positive definite: eigenvalues at least 1 % of the largest.
  const double largest = es.values.maxCoeff();
  if (!(largest > 0)) return std::nullopt;
  Eigen::Vector3d v = es.values.cwiseMax(0.01 * largest);
  n.camera_translation_covariance = es.vectors * v.asDiagonal() * es.vectors.transpose();
  n.robot_rotation_sigma = std::sqrt(std::max(0.0, theta[7]));
  n.robot_translation_sigma = std::sqrt(std::max(0.0, theta[8]));
  if (!(n.camera_rotation_sigma > 0 || n.robot_rotation_sigma > 0)) return std::nullopt;
  return n;
}

/// The frames' maximum-likelihood weights for JointWeights::frame_weights: Sigma_f^-1/2 of
/// frame_residual_covariance; empty when a frame's covariance is not positive definite.
std::vector<Eigen::Matrix<double, 6, 6>> frame_noise_weights(const FrameNoise& noise, const Pose& X, const Pose& Y,
                                                             std::span<const Observation> frames, Setup setup) {
  std::vector<Eigen::Matrix<double, 6, 6>> out;
  out.reserve(frames.size());
  for (const auto& f : frames) {
    const Eigen::Matrix<double, 6, 6> S = frame_residual_covariance(noise, X, Y, f, setup);
    const auto e = symmetric_eigen(Eigen::Matrix<double, 6, 6>((S + S.transpose()) * 0.5));
    if (!e.ok || !(e.values.minCoeff() > 0)) return {};
    out.push_back(e.vectors * e.values.cwiseSqrt().cwiseInverse().asDiagonal() * e.vectors.transpose());
  }
  return out;
}

}  // namespace hec

// Not exported: the implementation's own pieces.
namespace hec::detail {
/// Inverse of SO(3)'s left Jacobian at the rotation vector w: d log(exp(e) exp(w)) / de at e = 0,
///   J_l^-1(w) = I - [w]x / 2 + (1 / t^2 - (1 + cos t) / (2 t sin t)) [w]x^2,  t = |w|
/// (Barfoot, State Estimation for Robotics, section 7.1.3; Sophus' SO3::leftJacobianInverse). The
/// coefficient tends to 1/12 + t^2 / 720 for small t.
Matrix3<double> so3_left_jacobian_inverse(const Vector3<double>& w) {
  const double t = w.norm();
  const Matrix3<double> W = cross_matrix(w);
  const double c = t < 1e-4 ? 1.0 / 12 + t * t / 720 : 1 / (t * t) - (1 + std::cos(t)) / (2 * t * std::sin(t));
  return Matrix3<double>::Identity() - W * 0.5 + (W * W) * c;
}
}  // namespace hec::detail

export namespace hec {

/// The residual of joint_residual and its Jacobian with respect to (X, Y) perturbed as in
/// perturb_joint, analytically. With C the measured and P the predicted camera_T_target,
/// P = X^-1 G Y where G = base_T_hand^-1 (eye-in-hand) or base_T_hand (eye-to-hand), and
/// E = C^-1 P, perturbing X = (R_x, t_x) to (exp(phi_x) R_x, t_x + d_x) and Y likewise gives
///   rotation of P:     exp(-R_x^T phi_x) and exp(R_x^T R_G phi_y) on the left,
///   translation of P:  t_P = R_x^T (t_GY - t_x) moves by R_x^T [t_GY - t_x]x phi_x - R_x^T d_x
///                      + R_x^T R_G d_y,
/// and the residual (log R_E / s_r, t_E / s_t), R_E = R_C^T R_P, t_E = R_C^T (t_P - t_C), moves by
/// J_l^-1(log R_E) R_C^T (rotation of P) / s_r and R_C^T (translation of P) / s_t.
struct JointResidualJacobian {
  Eigen::Matrix<double, 6, 1> residual;
  Eigen::Matrix<double, 6, 12> J;
};

JointResidualJacobian joint_residual_with_jacobian(const Pose& X, const Pose& Y, const Observation& f, Setup setup,
                                                   const JointWeights& w,
                                                   const Eigen::Matrix<double, 6, 6>* frame_weight = nullptr) {
  const Pose G = setup == Setup::eye_in_hand ? f.base_T_hand.inverse() : f.base_T_hand;
  const Pose GY = G * Y;
  const Pose P = X.inverse() * GY;
  const Pose& C = *f.camera_T_target;
  const Pose E = C.inverse() * P;
  JointResidualJacobian out;
  const Vector3<double> log_E = E.q.to_rotation_vector();
  const Matrix3<double> Rx_T = X.q.to_matrix().transpose();
  const Matrix3<double> Rc_T = C.q.to_matrix().transpose();
  const Matrix3<double> RcRx = Rc_T * Rx_T;
  const Matrix3<double> RcRxRg = RcRx * G.q.to_matrix();
  if (frame_weight) {
    // The unweighted residual (log R_E, t_E = R_C^T (t_P - t_C)) and its Jacobian, then M_f.
    Eigen::Matrix<double, 6, 1> r0;
    r0 << log_E, Rc_T * (P.t - C.t);
    Eigen::Matrix<double, 6, 12> J0 = Eigen::Matrix<double, 6, 12>::Zero();
    const Matrix3<double> rot0 = detail::so3_left_jacobian_inverse(log_E);
    J0.block<3, 3>(0, 0) = -(rot0 * RcRx);
    J0.block<3, 3>(0, 6) = rot0 * RcRxRg;
    J0.block<3, 3>(3, 0) = RcRx * cross_matrix(GY.t - X.t);
    J0.block<3, 3>(3, 3) = -RcRx;
    J0.block<3, 3>(3, 9) = RcRxRg;
    out.residual = *frame_weight * r0;
    out.J = frame_weight->lazyProduct(J0);
    return out;
  }
  out.residual << log_E * (1 / w.rotation_scale), E.t * (1 / w.translation_scale);
  const Matrix3<double> rot = detail::so3_left_jacobian_inverse(log_E) * (1 / w.rotation_scale);
  out.J.setZero();
  out.J.block<3, 3>(0, 0) = -(rot * RcRx);
  out.J.block<3, 3>(0, 6) = rot * RcRxRg;
  const double k = 1 / w.translation_scale;
  out.J.block<3, 3>(3, 0) = (RcRx * cross_matrix(GY.t - X.t)) * k;
  out.J.block<3, 3>(3, 3) = -(RcRx * k);
  out.J.block<3, 3>(3, 9) = RcRxRg * k;
  return out;
}

JointResidualJacobian joint_residual_with_jacobian(const Pose& X, const Pose& Y, const Observation& f, Setup setup,
                                                   double rotation_scale, double translation_scale) {
  return joint_residual_with_jacobian(X, Y, f, setup, JointWeights{rotation_scale, translation_scale, {}});
}

/// Jacobian of joint_residual with respect to (X, Y) perturbed as in perturb_joint.
Eigen::Matrix<double, 6, 12> joint_residual_jacobian(const Pose& X, const Pose& Y, const Observation& f, Setup setup,
                                                     double rotation_scale, double translation_scale) {
  return joint_residual_with_jacobian(X, Y, f, setup, rotation_scale, translation_scale).J;
}

/// The Gauss-Newton information matrix J^T J of (X, Y) from `frames` (all with camera poses),
/// in the coordinates of perturb_joint. Adding a frame adds its own J^T J: this is what the
/// next-pose guidance uses to predict the uncertainty after a frame that is not recorded yet.
Eigen::Matrix<double, 12, 12> joint_information(const Pose& X, const Pose& Y, std::span<const Observation> frames,
                                                Setup setup, double rotation_scale, double translation_scale) {
  Eigen::Matrix<double, 12, 12> H = Eigen::Matrix<double, 12, 12>::Zero();
  for (const auto& f : frames) {
    const Eigen::Matrix<double, 6, 12> J = joint_residual_jacobian(X, Y, f, setup, rotation_scale, translation_scale);
    H += J.transpose().lazyProduct(J);
  }
  return H;
}

/// Refines X and the by-product Y together over absolute frames (all with camera poses),
/// minimising the error between measured and predicted camera_T_target (the per-frame error
/// of Table 1):  sum_f |log(C_f^-1 C_pred)|^2 / s_r^2 + |t(C_f^-1 C_pred)|^2 / s_t^2, where
/// C_pred = predicted_camera_T_target(base_T_hand_f, X, Y). Each frame's noise enters once,
/// unlike in relative motions, where it enters every motion that the frame takes part in.
JointRefinementResult refine_hand_eye_joint(const Pose& X0, const Pose& Y0, std::span<const Observation> frames,
                                            Setup setup, const JointWeights& weights, int max_iterations = 100) {
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  const bool per_frame = !weights.frame_weights.empty();
  ensure(!per_frame || weights.frame_weights.size() == frames.size(), "one frame weight per frame");
  auto weight_of = [&](const Observation& f) {
    return per_frame ? &weights.frame_weights[std::size_t(&f - frames.data())] : nullptr;
  };
  auto residual = [&](const Pose& X, const Pose& Y, const Observation& f) {
    return joint_residual_with_jacobian(X, Y, f, setup, weights, weight_of(f)).residual;
  };
  const auto apply = perturb_joint;
  auto cost = [&](const Pose& X, const Pose& Y) {
    double c = 0;
    for (const auto& f : frames) c += residual(X, Y, f).squaredNorm();
    return c;
  };
  JointRefinementResult res{X0, Y0, 0, cost(X0, Y0), 0, std::nullopt, std::nullopt};
  double current = res.initial_cost, lambda = 1e-3;
  // Gauss-Newton normal equations H = J^T J, g = J^T r at the current estimate.
  auto normal_equations = [&](Eigen::Matrix<double, 12, 12>& H, Vec12& g) {
    H.setZero();
    g.setZero();
    for (const auto& f : frames) {
      const auto [r, J] = joint_residual_with_jacobian(res.X, res.Y, f, setup, weights, weight_of(f));
      // (lazyProduct: at 12 x 6 Eigen's blocked kernels cost more than the arithmetic.)
      H += J.transpose().lazyProduct(J);
      g += J.transpose().lazyProduct(r);
    }
  };
  Eigen::Matrix<double, 12, 12> H;
  Vec12 g;
  for (int it = 0; it < max_iterations; ++it) {
    normal_equations(H, g);
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 12, 12> Hd = H;
      Hd.diagonal() *= 1 + lambda;
      const Vec12 step = -Hd.ldlt().solve(g);
      const auto [Xc, Yc] = apply(res.X, res.Y, step);
      const double c = cost(Xc, Yc);
      if (c < current) {
        const double gain = current - c;
        res.X = Xc;
        res.Y = Yc;
        current = c;
        lambda = std::max(1e-9, lambda / 10);
        improved = true;
        res.iterations = it + 1;
        if (gain < 1e-15 * (1 + c) || step.norm() < 1e-13) it = max_iterations;  // converged
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  // Near the minimum the cost is flat to rounding, so a decrease of the cost can only place the
  // estimate to about sqrt(machine epsilon). A few plain Gauss-Newton steps, which follow the
  // gradient J^T r (accurate to rounding, not to its square root), settle it on the minimum to
  // close to machine precision: the same answer on every platform's libm (native and wasm).
  for (int polish = 0; polish < 4; ++polish) {
    normal_equations(H, g);
    const Vec12 step = -H.ldlt().solve(g);
    if (!step.allFinite() || step.norm() > 1e-6) break;  // not in the quadratic basin: keep LM's answer
    const auto [Xc, Yc] = apply(res.X, res.Y, step);
    res.X = Xc;
    res.Y = Yc;
    if (step.norm() < 1e-15) break;
  }
  current = cost(res.X, res.Y);
  // First-order covariance of the estimate: H^-1 scaled by the residual variance per degree of
  // freedom (6 residuals per frame, 12 parameters), and the frame-robust estimate.
  const std::ptrdiff_t dof = 6 * std::ptrdiff_t(frames.size()) - 12;
  if (dof > 0) {
    normal_equations(H, g);
    const Eigen::FullPivLU<Eigen::Matrix<double, 12, 12>> lu(H);
    if (lu.isInvertible()) {
      const Eigen::Matrix<double, 12, 12> C = lu.inverse() * (current / double(dof));
      FrameRobustCovariance<12> robust{H};
      for (const auto& f : frames) {
        const auto [r, J] = joint_residual_with_jacobian(res.X, res.Y, f, setup, weights, weight_of(f));
        robust.add(J, r);
      }
      const auto C_frames = robust.covariance();
      if (C.allFinite()) {
        res.X_covariance = C.topLeftCorner<6, 6>();
        if (C_frames) res.X_covariance_frames = C_frames->topLeftCorner<6, 6>();
      }
    }
  }
  res.X.q = res.X.q.canonical();
  res.Y.q = res.Y.q.canonical();
  res.final_cost = current;
  return res;
}

/// What is known of X before the frames: its mean and covariance (coordinates of perturb_left),
/// e.g. a stored calibration with the spread of a re-mount added.
struct XPrior {
  Pose X;
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Identity();
};

/// X and Y refined over the frames and a prior on X: the maximum a posteriori estimate for
/// whitened frame residuals (frame_weights from the frames' noise, each residual of unit variance)
/// and the prior's term |C_p^-1/2 e|^2, e = (log(R R_p^T), t - t_p), whose Jacobian is
/// (J_l^-1(log(R R_p^T)), I). The covariance of (X, Y) is the inverse of the whole information
/// (no variance factor: the weights are absolute); empty when it is singular.
struct PriorRefinementResult {
  Pose X, Y;
  std::optional<Eigen::Matrix<double, 12, 12>> covariance;
};

PriorRefinementResult refine_hand_eye_with_prior(const Pose& X0, const Pose& Y0, std::span<const Observation> frames,
                                                 Setup setup, const std::vector<Eigen::Matrix<double, 6, 6>>& weights,
                                                 const XPrior& prior, int max_iterations = 50) {
  using Mat12 = Eigen::Matrix<double, 12, 12>;
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  ensure(weights.size() == frames.size(), "one frame weight per frame");
  const auto es = symmetric_eigen(Eigen::Matrix<double, 6, 6>((prior.covariance + prior.covariance.transpose()) * 0.5));
  ensure(es.ok && es.values.minCoeff() > 0, "the prior's covariance must be positive definite");
  const Eigen::Matrix<double, 6, 6> Wp =
      es.vectors * es.values.cwiseSqrt().cwiseInverse().asDiagonal() * es.vectors.transpose();
  const JointWeights unit{1, 1, {}};
  auto prior_residual = [&](const Pose& X, Eigen::Matrix<double, 6, 6>* J) {
    const Vector3<double> e_rot = (X.q * prior.X.q.conjugate()).to_rotation_vector();
    Eigen::Matrix<double, 6, 1> e;
    e << e_rot, X.t - prior.X.t;
    if (J) {
      J->setZero();
      J->topLeftCorner<3, 3>() = detail::so3_left_jacobian_inverse(e_rot);
      J->bottomRightCorner<3, 3>().setIdentity();
      *J = Wp * *J;
    }
    return Eigen::Matrix<double, 6, 1>(Wp * e);
  };
  auto cost = [&](const Pose& X, const Pose& Y) {
    double c = prior_residual(X, nullptr).squaredNorm();
    for (std::size_t i = 0; i < frames.size(); ++i)
      c += joint_residual_with_jacobian(X, Y, frames[i], setup, unit, &weights[i]).residual.squaredNorm();
    return c;
  };
  auto normal_equations = [&](const Pose& X, const Pose& Y, Mat12& H, Vec12& g) {
    H.setZero();
    g.setZero();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto [r, J] = joint_residual_with_jacobian(X, Y, frames[i], setup, unit, &weights[i]);
      H += J.transpose().lazyProduct(J);
      g += J.transpose().lazyProduct(r);
    }
    Eigen::Matrix<double, 6, 6> Jp;
    const Eigen::Matrix<double, 6, 1> rp = prior_residual(X, &Jp);
    H.topLeftCorner<6, 6>() += Jp.transpose() * Jp;
    g.head<6>() += Jp.transpose() * rp;
  };
  PriorRefinementResult out{X0, Y0, std::nullopt};
  double current = cost(X0, Y0), lambda = 1e-3;
  Mat12 H;
  Vec12 g;
  for (int it = 0; it < max_iterations; ++it) {
    normal_equations(out.X, out.Y, H, g);
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Mat12 Hd = H;
      Hd.diagonal() *= 1 + lambda;
      const Vec12 step = -Hd.ldlt().solve(g);
      const auto [Xc, Yc] = perturb_joint(out.X, out.Y, step);
      const double c = cost(Xc, Yc);
      if (c < current) {
        const double gain = current - c;
        out.X = Xc;
        out.Y = Yc;
        current = c;
        lambda = std::max(1e-9, lambda / 10);
        improved = true;
        if (gain < 1e-15 * (1 + c) || step.norm() < 1e-13) it = max_iterations;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  normal_equations(out.X, out.Y, H, g);
  const Eigen::FullPivLU<Mat12> lu(H);
  if (lu.isInvertible()) {
    const Mat12 C = lu.inverse();
    if (C.allFinite()) out.covariance = (C + C.transpose()) * 0.5;
  }
  out.X.q = out.X.q.canonical();
  out.Y.q = out.Y.q.canonical();
  return out;
}

/// The same with isotropic weights: rotation over rotation_scale, translation over translation_scale.
JointRefinementResult refine_hand_eye_joint(const Pose& X0, const Pose& Y0, std::span<const Observation> frames,
                                            Setup setup, double rotation_scale, double translation_scale,
                                            int max_iterations = 100) {
  return refine_hand_eye_joint(X0, Y0, frames, setup, JointWeights{rotation_scale, translation_scale, {}},
                               max_iterations);
}

}  // namespace hec
