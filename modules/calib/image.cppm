// hec.image: calibration from the image itself. The pose criterion (hec.refine) compares each
// frame's PnP pose with the predicted one; a PnP pose is far less certain along the viewing
// direction than across it, and that criterion cannot know it. Here X and the by-product Y are
// refined on the reprojection error of every detected corner (Koide & Menegatti 2019; Tabb &
// Ahmad Yousef 2017), with a Huber loss whose scale comes from the data, by Levenberg-Marquardt
// with analytic Jacobians: OpenCV's pinhole model with distortion k1 k2 p1 p2 k3 (and the
// rational model's k4 k5 k6), and the pose chain camera_T_target = X^-1 G Y
// (G = base_T_hand^-1 eye-in-hand, base_T_hand eye-to-hand).
// With noise on the robot's poses every frame's hand pose gets a correction tied to zero by the
// robot's accuracy as a prior; taken as exact, noisy hand poses make X worse than the pose
// criterion's. On simulated endoscope corners (tests/hw/test_image_criterion.cpp, 20 seeds) X's
// error is 0.24x / 0.17x (rotation / translation) the pose criterion's without robot noise and
// 0.75x / 0.59x with it, corrections on. Optionally the 9 (or 12) intrinsics are refined with them
// (tests/calib/test_image.cpp: from 3 % / 8 px / 20 % off, errors within their reported sigma).
module;
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <span>
#include <utility>
#include <vector>
export module hec.image;

export import hec.observation;
import hec.linalg;
import hec.model;
import hec.refine; // perturb_left

export namespace hec {

/// Pinhole intrinsics with OpenCV's distortion, pixels: k1 k2 p1 p2 k3, and with `rational`
/// also k4 k5 k6 of OpenCV's rational model (CALIB_RATIONAL_MODEL; ROS "rational_polynomial"),
/// the radial factor (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6).
struct CameraModel {
  double fx = 1, fy = 1, cx = 0, cy = 0;
  std::array<double, 8> distortion{};  ///< k1 k2 p1 p2 k3 k4 k5 k6 (missing ones 0)
  /// Whether k4 k5 k6 are part of the model: refined with the intrinsics, in parameters().
  bool rational = false;

  /// The intrinsics as one vector (parameters() order), 9 or 12 long, on the stack.
  using Parameters = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 12, 1>;
  using ParametersJacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, 12>;

  /// The pixel of a point in the camera frame (z > 0).
  Eigen::Vector2d project(const Eigen::Vector3d& p) const { return project_with_jacobian(p).first; }

  /// The pixel and its derivative by the point, d(u, v) / d(x, y, z).
  std::pair<Eigen::Vector2d, Eigen::Matrix<double, 2, 3>> project_with_jacobian(const Eigen::Vector3d& p) const {
    const auto [k1, k2, p1, p2, k3, k4, k5, k6] = distortion;
    const double iz = 1 / p.z(), x = p.x() * iz, y = p.y() * iz;
    const double r2 = x * x + y * y;
    const double num = 1 + r2 * (k1 + r2 * (k2 + r2 * k3)), den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6));
    const double radial = num / den;
    // d radial / d r2, the quotient rule
    const double dradial = (k1 + r2 * (2 * k2 + 3 * k3 * r2) - radial * (k4 + r2 * (2 * k5 + 3 * k6 * r2))) / den;
    const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    Eigen::Matrix2d Jd;  // d(xd, yd) / d(x, y)
    Jd << radial + 2 * x * x * dradial + 2 * p1 * y + 6 * p2 * x, 2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y,
        2 * x * y * dradial + 2 * p1 * x + 2 * p2 * y, radial + 2 * y * y * dradial + 6 * p1 * y + 2 * p2 * x;
    Eigen::Matrix<double, 2, 3> Jn;  // d(x, y) / d(point)
    Jn << iz, 0, -x * iz, 0, iz, -y * iz;
    Eigen::Matrix<double, 2, 3> J = Jd * Jn;
    J.row(0) *= fx;
    J.row(1) *= fy;
    return {Eigen::Vector2d(fx * xd + cx, fy * yd + cy), J};
  }

  /// 9 (fx fy cx cy k1 k2 p1 p2 k3), or 12 with the rational model's k4 k5 k6.
  Eigen::Index parameter_count() const { return rational ? 12 : 9; }

  /// The intrinsics as one vector: fx fy cx cy k1 k2 p1 p2 k3 [k4 k5 k6].
  Parameters parameters() const {
    Parameters v(parameter_count());
    v.head<4>() << fx, fy, cx, cy;
    for (Eigen::Index k = 4; k < v.size(); ++k) v[k] = distortion[std::size_t(k - 4)];
    return v;
  }
  /// The camera of a parameters() vector: 12 long, the rational model.
  template <class Vector>
  static CameraModel from_parameters(const Vector& v) {
    CameraModel c{v[0], v[1], v[2], v[3], {}, v.size() == 12};
    for (Eigen::Index k = 4; k < v.size(); ++k) c.distortion[std::size_t(k - 4)] = v[k];
    return c;
  }

  /// The pixel's derivative by the intrinsics (parameters() order) at a camera-frame point.
  ParametersJacobian intrinsics_jacobian(const Eigen::Vector3d& p) const {
    const auto [k1, k2, p1, p2, k3, k4, k5, k6] = distortion;
    const double iz = 1 / p.z(), x = p.x() * iz, y = p.y() * iz;
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double den = 1 + k4 * r2 + k5 * r4 + k6 * r6, radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / den;
    const double xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
    const double yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
    ParametersJacobian J(2, parameter_count());
    // d radial / d k1..k3 is r^2n / den; / d k4..k6 it is -radial r^2n / den.
    const double fxx = fx * x / den, fyy = fy * y / den;
    J.leftCols<9>() << xd, 0, 1, 0, fxx * r2, fxx * r4, fx * 2 * x * y, fx * (r2 + 2 * x * x), fxx * r6,  //
        0, yd, 0, 1, fyy * r2, fyy * r4, fy * (r2 + 2 * y * y), fy * 2 * x * y, fyy * r6;
    if (rational)
      J.rightCols<3>() << -fxx * radial * r2, -fxx * radial * r4, -fxx * radial * r6,  //
          -fyy * radial * r2, -fyy * radial * r4, -fyy * radial * r6;
    return J;
  }
};

/// One frame as the image criterion sees it: the robot's pose and the detected image points,
/// point k of `target_points` at corners[k]; for a partial view of a coded target, corners[k]
/// at points[k] instead.
struct ImageObservation {
  int index = 0;
  Pose base_T_hand;
  std::vector<Eigen::Vector2d> corners;
  std::vector<Eigen::Vector3d> points;  ///< empty: all of target_points, in order
};

/// The target points of a frame's corners.
std::span<const Eigen::Vector3d> points_of(const ImageObservation& f, std::span<const Eigen::Vector3d> target_points) {
  return f.points.empty() ? target_points : std::span<const Eigen::Vector3d>(f.points);
}

struct ImageRefinementResult {
  Pose X, Y;
  /// Covariance of X as hec.refine gives it (rotation vector in radians in X's parent frame,
  /// then translation, perturbations on the left), from the Huber-weighted Gauss-Newton
  /// information scaled by the weighted residual variance; empty when not determined.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance;
  /// The same frame by frame (FrameRobustCovariance, from each frame's share of the
  /// information and gradient with its hand correction eliminated): honest when the model's
  /// weights are not (e.g. a robot accuracy off), and on few frames.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance_frames;
  double rms_px = 0;                 ///< RMS reprojection error over all corners at the result
  double robust_scale_px = 0;        ///< the Huber loss's scale (1.4826 MAD of the corner errors)
  std::vector<double> frame_rms_px;  ///< per frame, in the order given
  std::size_t corners = 0;
  int iterations = 0;
  /// With hand corrections: each frame's (rotation vector, translation) in the base frame,
  /// applied on the left of its base_T_hand.
  std::vector<Eigen::Matrix<double, 6, 1>> hand_corrections;
  /// The intrinsics: refined with ImageRefinementOptions::refine_intrinsics, else as given; and
  /// their covariance (CameraModel::parameters() order) when refined and determined.
  CameraModel camera;
  std::optional<Eigen::MatrixXd> camera_covariance;
};

/// The residuals (predicted minus measured pixel) of one frame's corners and, when `J` is
/// given, their derivatives by the perturbations of X and Y (12 columns: rotation and
/// translation of X, then of Y; applied on the left like hec.refine's); `J_hand` (with J) by
/// a perturbation of base_T_hand on the left (rotation vector and translation in the base frame).
void image_residuals(const Pose& X, const Pose& Y, const Pose& base_T_hand, std::span<const Eigen::Vector2d> corners,
                     std::span<const Eigen::Vector3d> target_points, const CameraModel& cam, Setup setup,
                     std::vector<Eigen::Vector2d>& r, std::vector<Eigen::Matrix<double, 2, 12>>* J,
                     std::vector<Eigen::Matrix<double, 2, 6>>* J_hand = nullptr,
                     std::vector<CameraModel::ParametersJacobian>* J_camera = nullptr) {
  const Pose G = setup == Setup::eye_in_hand ? base_T_hand.inverse() : base_T_hand;
  const Pose C = X.inverse() * G * Y;  // camera_T_target
  const Eigen::Matrix3d RxT = X.rotation_matrix().transpose(), Ry = Y.rotation_matrix();
  const Eigen::Matrix3d M = RxT * G.rotation_matrix();  // d p_camera / d (Y P)
  r.resize(corners.size());
  if (J) J->resize(corners.size());
  if (J && J_hand) J_hand->resize(corners.size());
  if (J && J_camera) J_camera->resize(corners.size());
  const Eigen::Matrix3d Rh = base_T_hand.rotation_matrix();
  for (std::size_t k = 0; k < corners.size(); ++k) {
    const Eigen::Vector3d& P = target_points[k];
    const Eigen::Vector3d pc = C.q.rotate(P) + C.t;
    if (!J) {
      r[k] = cam.project(pc) - corners[k];
      continue;
    }
    const auto [uv, Jp] = cam.project_with_jacobian(pc);
    r[k] = uv - corners[k];
    const Eigen::Vector3d RyP = Ry * P, YP = RyP + Y.t;
    // X <- (Exp(w) Rx, tx + d): p_camera = Rx^T (a - w x a - d), a = G Y P - tx.
    const Eigen::Vector3d a = G.q.rotate(YP) + G.t - X.t;
    // Y <- (Exp(w) Ry, ty + d): Y P moves by w x (Ry P) + d, p_camera by M times that.
    Eigen::Matrix<double, 3, 12> dp;
    dp.block<3, 3>(0, 0) = RxT * cross_matrix(a);
    dp.block<3, 3>(0, 3) = -RxT;
    dp.block<3, 3>(0, 6) = -M * cross_matrix(RyP);
    dp.block<3, 3>(0, 9) = M;
    (*J)[k] = Jp * dp;
    if (J_camera) (*J_camera)[k] = cam.intrinsics_jacobian(pc);
    if (J_hand) {
      // base_T_hand <- (Exp(w) Rh, th + d). Eye-in-hand p_camera = Rx^T (Rh^T (b - w x b - d) - tx),
      // b = Y P - th; eye-to-hand p_camera = Rx^T (Rh Q + th + w x (Rh Q) + d - tx), Q = Y P.
      Eigen::Matrix<double, 3, 6> dh;
      if (setup == Setup::eye_in_hand) {
        const Eigen::Vector3d b = YP - base_T_hand.t;
        dh.leftCols<3>() = RxT * Rh.transpose() * cross_matrix(b);
        dh.rightCols<3>() = -RxT * Rh.transpose();
      } else {
        dh.leftCols<3>() = -RxT * cross_matrix(Rh * YP);
        dh.rightCols<3>() = RxT;
      }
      (*J_hand)[k] = Jp * dh;
    }
  }
}

/// The same for a frame as recorded.
void image_residuals(const Pose& X, const Pose& Y, const ImageObservation& f,
                     std::span<const Eigen::Vector3d> target_points, const CameraModel& cam, Setup setup,
                     std::vector<Eigen::Vector2d>& r, std::vector<Eigen::Matrix<double, 2, 12>>* J,
                     std::vector<Eigen::Matrix<double, 2, 6>>* J_hand = nullptr,
                     std::vector<CameraModel::ParametersJacobian>* J_camera = nullptr) {
  image_residuals(X, Y, f.base_T_hand, f.corners, points_of(f, target_points), cam, setup, r, J, J_hand, J_camera);
}

/// The accuracy of the robot's poses as the corners show it, for the hand corrections' prior.
struct RobotAccuracy {
  double rotation_sigma = 0;     ///< radians, per axis
  double translation_sigma = 0;  ///< session unit, per axis
  double pixel_sigma = 0;        ///< the corners' noise, per coordinate
  std::size_t frames = 0;        ///< frames it is estimated from
};

/// Estimates the robot's accuracy by variance components. Each frame's corners alone determine a
/// hand pose given X and Y (one Gauss-Newton step from the robot's: the correction d_i, with
/// covariance C_i from the corners' information and the pixel noise). The corrections are the
/// robot's error plus what the corners leave uncertain: d_i ~ N(0, C_i + R), R the robot's
/// covariance, taken as sr^2 per rotation axis and st^2 per translation axis, estimated by its
/// likelihood over a grid. The pixel noise comes from the residuals after each frame's own step.
RobotAccuracy estimate_robot_accuracy(const Pose& X, const Pose& Y, std::span<const ImageObservation> frames,
                                      std::span<const Eigen::Vector3d> target_points, const CameraModel& cam,
                                      Setup setup) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  std::vector<Eigen::Vector2d> r;
  std::vector<Eigen::Matrix<double, 2, 12>> J;
  std::vector<Eigen::Matrix<double, 2, 6>> Jh;
  std::vector<Vec6> steps;
  std::vector<Mat6> info;
  double pixel_sq = 0;
  std::ptrdiff_t pixel_dof = 0;
  for (const auto& f : frames) {
    image_residuals(X, Y, f.base_T_hand, f.corners, points_of(f, target_points), cam, setup, r, &J, &Jh);
    if (r.size() < 4) continue;
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    for (std::size_t k = 0; k < r.size(); ++k) {
      H.noalias() += Jh[k].transpose() * Jh[k];
      g.noalias() += Jh[k].transpose() * r[k];
    }
    const Eigen::LDLT<Mat6> ldlt(H);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) continue;
    const Vec6 d = -ldlt.solve(g);
    for (std::size_t k = 0; k < r.size(); ++k) pixel_sq += (r[k] + Jh[k] * d).squaredNorm();
    pixel_dof += 2 * std::ptrdiff_t(r.size()) - 6;
    steps.push_back(d);
    info.push_back(H);
  }
  RobotAccuracy a;
  a.frames = steps.size();
  if (steps.empty() || pixel_dof <= 0) return a;
  const double s2 = pixel_sq / double(pixel_dof);
  a.pixel_sigma = std::sqrt(s2);
  std::vector<Mat6> C(steps.size());
  double dr = 0, dt = 0;
  for (std::size_t i = 0; i < steps.size(); ++i) {
    C[i] = info[i].ldlt().solve(Mat6::Identity()) * s2;
    dr += steps[i].head<3>().squaredNorm();
    dt += steps[i].tail<3>().squaredNorm();
  }
  // The likelihood of d_i ~ N(0, C_i + diag(sr^2 I, st^2 I)) over a grid of (sr, st), 1e-3 to
  // 3 times the corrections' own RMS per axis in steps of about 20 %; the estimate is the mean
  // under it (a log-uniform prior): a likelihood that is flat towards zero, as it is when the
  // corners hide the robot's error in one block, gives a small value rather than none.
  const double n = double(steps.size());
  const auto grid = [](double rms) {
    std::vector<double> g;
    for (int k = 0; k < 45 && rms > 0; ++k) g.push_back(rms * 1e-3 * std::pow(3e3, k / 44.0));
    return g;
  };
  const std::vector<double> gr = grid(std::sqrt(dr / n / 3)), gt = grid(std::sqrt(dt / n / 3));
  std::vector<double> ll(gr.size() * gt.size(), -std::numeric_limits<double>::infinity());
  for (std::size_t u = 0; u < gr.size(); ++u)
    for (std::size_t v = 0; v < gt.size(); ++v) {
      double sum = 0;
      for (std::size_t i = 0; i < steps.size(); ++i) {
        Mat6 V = C[i];
        V.diagonal().head<3>().array() += gr[u] * gr[u];
        V.diagonal().tail<3>().array() += gt[v] * gt[v];
        const Eigen::LDLT<Mat6> l(V);
        if (l.info() != Eigen::Success || !(l.vectorD().minCoeff() > 0)) {
          sum = -std::numeric_limits<double>::infinity();
          break;
        }
        sum -= 0.5 * (steps[i].dot(l.solve(steps[i])) + l.vectorD().array().log().sum());
      }
      ll[u * gt.size() + v] = sum;
    }
  const double top = ll.empty() ? 0.0 : *std::max_element(ll.begin(), ll.end());
  if (!std::isfinite(top)) return a;
  double mass = 0, mr = 0, mt = 0;
  for (std::size_t u = 0; u < gr.size(); ++u)
    for (std::size_t v = 0; v < gt.size(); ++v) {
      const double w = std::exp(ll[u * gt.size() + v] - top);
      mass += w;
      mr += w * gr[u];
      mt += w * gt[v];
    }
  if (std::isfinite(mr / mass) && std::isfinite(mt / mass)) {
    a.rotation_sigma = mr / mass;
    a.translation_sigma = mt / mass;
  }
  return a;
}

/// How the image criterion treats the robot's poses.
struct ImageRefinementOptions {
  /// One-sigma accuracy of the robot's poses (radians, session length unit). With both positive
  /// every frame's hand pose gets a correction of its own (a rotation vector and a translation
  /// in the base frame), tied to zero by a Gaussian prior of this size; otherwise the hand
  /// poses are taken as exact.
  double robot_rotation_sigma = 0, robot_translation_sigma = 0;
  int max_iterations = 50;
  /// Also refine the intrinsics (focal lengths, principal point, distortion: 9, or 12 with the
  /// rational model) of the camera model given, which is then the starting point.
  bool refine_intrinsics = false;
};

/// Refines X and Y (and optionally the intrinsics) on the reprojection error of all corners:
/// iteratively reweighted Levenberg-Marquardt with a Huber loss (threshold 1.345 times the
/// robust scale, the scale re-estimated from the errors every outer round). With hand
/// corrections the normal equations have a block for X, Y (and the intrinsics) and one per
/// frame; the frames' blocks are eliminated (Schur complement), so a step costs O(frames).
/// Frames need as many corners as target points.
ImageRefinementResult refine_image(const Pose& X0, const Pose& Y0, std::span<const ImageObservation> frames,
                                   std::span<const Eigen::Vector3d> target_points, const CameraModel& cam0, Setup setup,
                                   const ImageRefinementOptions& opt = {}) {
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  const bool correct = opt.robot_rotation_sigma > 0 && opt.robot_translation_sigma > 0;
  const Eigen::Index nc = opt.refine_intrinsics ? cam0.parameter_count() : 0;
  const Eigen::Index P = 12 + nc;  // X, Y [, intrinsics]
  ImageRefinementResult res{X0, Y0, std::nullopt, std::nullopt, 0, 0, {}, 0, 0, {}, cam0, std::nullopt};
  std::vector<Vec6> d(frames.size(), Vec6::Zero());  // hand corrections
  std::vector<Eigen::Vector2d> r;
  std::vector<Eigen::Matrix<double, 2, 12>> J;
  std::vector<Eigen::Matrix<double, 2, 6>> Jh;
  std::vector<CameraModel::ParametersJacobian> Jc;
  // Frame i's hand pose with its correction.
  auto hand = [&](std::size_t i, const std::vector<Vec6>& di) {
    return correct ? perturb_left(frames[i].base_T_hand, di[i]) : frames[i].base_T_hand;
  };
  double huber = 0;           // threshold of the current round
  Vec6 prior = Vec6::Zero();  // prior weights (in squared pixels per squared unit), per component
  auto rho = [&](double e) { return e <= huber ? e * e : 2 * huber * e - huber * huber; };
  auto errors = [&](const Pose& X, const Pose& Y, const CameraModel& cam, const std::vector<Vec6>& di) {
    std::vector<double> e;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      image_residuals(X, Y, hand(i, di), frames[i].corners, points_of(frames[i], target_points), cam, setup, r,
                      nullptr);
      for (const auto& v : r) e.push_back(v.norm());
    }
    return e;
  };
  auto cost = [&](const Pose& X, const Pose& Y, const CameraModel& cam, const std::vector<Vec6>& di) {
    double c = 0;
    for (double e : errors(X, Y, cam, di)) {
      if (!std::isfinite(e)) return std::numeric_limits<double>::infinity();
      c += rho(e);
    }
    if (correct)
      for (const auto& v : di) c += v.dot(prior.cwiseProduct(v));
    return c;
  };
  // Gauss-Newton blocks at the current estimate: A, g for X, Y (and the intrinsics); per frame
  // B (those by the hand), D (hand by hand, with the prior) and its gradient.
  Mat A(P, P);
  Vec gA(P);
  std::vector<Mat> B(frames.size());
  std::vector<Mat6> D(frames.size());
  std::vector<Vec6> gD(frames.size());
  double weighted_sq = 0;
  Eigen::Matrix<double, 2, Eigen::Dynamic> Jk(2, P);
  auto linearise = [&]() {
    A.setZero();
    gA.setZero();
    weighted_sq = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      image_residuals(res.X, res.Y, hand(i, d), frames[i].corners, points_of(frames[i], target_points), res.camera,
                      setup, r, &J, correct ? &Jh : nullptr, opt.refine_intrinsics ? &Jc : nullptr);
      if (correct) {
        B[i].setZero(P, 6);
        D[i] = prior.asDiagonal();
        gD[i] = prior.cwiseProduct(d[i]);
      }
      for (std::size_t k = 0; k < r.size(); ++k) {
        const double e = r[k].norm(), w = e <= huber ? 1.0 : huber / e;  // IRLS weight of rho
        Jk.leftCols<12>() = J[k];
        if (opt.refine_intrinsics) Jk.rightCols(nc) = Jc[k];
        A.noalias() += w * Jk.transpose() * Jk;
        gA.noalias() += w * Jk.transpose() * r[k];
        weighted_sq += w * e * e;
        if (correct) {
          B[i].noalias() += w * Jk.transpose() * Jh[k];
          D[i].noalias() += w * Jh[k].transpose() * Jh[k];
          gD[i].noalias() += w * Jh[k].transpose() * r[k];
        }
      }
    }
  };
  // The reduced system for X, Y (and the intrinsics) with damping lambda, the frames
  // eliminated: S, gS.
  auto reduced = [&](double lambda, Mat& S, Vec& gS, std::vector<Mat6>* D_inverse) {
    S = A;
    S.diagonal() *= 1 + lambda;
    gS = gA;
    if (!correct) return;
    if (D_inverse) D_inverse->resize(frames.size());
    for (std::size_t i = 0; i < frames.size(); ++i) {
      Mat6 Dd = D[i];
      Dd.diagonal() *= 1 + lambda;
      const Mat6 Di = Dd.ldlt().solve(Mat6::Identity());
      S.noalias() -= B[i] * Di * B[i].transpose();
      gS.noalias() -= B[i] * (Di * gD[i]);
      if (D_inverse) (*D_inverse)[i] = Di;
    }
  };
  for (int round = 0; round < 5; ++round) {
    std::vector<double> e = errors(res.X, res.Y, res.camera, d);
    if (e.empty()) return res;
    std::nth_element(e.begin(), e.begin() + std::ptrdiff_t(e.size() / 2), e.end());
    const double scale = std::max(1e-12, 1.4826 * e[e.size() / 2]);
    huber = 1.345 * scale;
    res.robust_scale_px = scale;
    if (correct) {
      const double pr = scale * scale / (opt.robot_rotation_sigma * opt.robot_rotation_sigma),
                   pt = scale * scale / (opt.robot_translation_sigma * opt.robot_translation_sigma);
      prior << pr, pr, pr, pt, pt, pt;
    }
    double current = cost(res.X, res.Y, res.camera, d), lambda = 1e-3;
    bool moved = false;
    for (int it = 0; it < opt.max_iterations; ++it) {
      linearise();
      bool improved = false;
      for (int tries = 0; tries < 10 && !improved; ++tries) {
        Mat S;
        Vec gS;
        std::vector<Mat6> Di;
        reduced(lambda, S, gS, &Di);
        const Vec step = -S.ldlt().solve(gS);
        if (!step.allFinite()) {
          lambda *= 10;
          continue;
        }
        std::vector<Vec6> dc = d;
        double local = 0;
        if (correct)
          for (std::size_t i = 0; i < frames.size(); ++i) {
            const Vec6 di = -Di[i] * (gD[i] + B[i].transpose() * step);
            dc[i] += di;
            local += di.squaredNorm();
          }
        const auto [Xc, Yc] = perturb_joint(res.X, res.Y, Eigen::Matrix<double, 12, 1>(step.head<12>()));
        const CameraModel camc =
            opt.refine_intrinsics
                ? CameraModel::from_parameters(Eigen::VectorXd(res.camera.parameters() + step.tail(nc)))
                : res.camera;
        const double c = cost(Xc, Yc, camc, dc);
        if (c < current) {
          const double gain = current - c;
          res.X = Xc;
          res.Y = Yc;
          res.camera = camc;
          d = std::move(dc);
          current = c;
          lambda = std::max(1e-9, lambda / 10);
          improved = moved = true;
          ++res.iterations;
          if (gain < 1e-14 * (1 + c) || step.squaredNorm() + local < 1e-26) it = opt.max_iterations;  // converged
        } else {
          lambda *= 10;
        }
      }
      if (!improved) break;
    }
    if (!moved) break;  // the scale of the next round would be the same
  }
  // Covariance: the weighted information of the parameters with the frames' corrections
  // eliminated, inverted, times the weighted residual variance per degree of freedom (2 per
  // corner, P parameters).
  linearise();
  Mat S;
  Vec gS;
  reduced(0, S, gS, nullptr);
  std::size_t n = 0;
  double total = 0;
  res.frame_rms_px.clear();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    image_residuals(res.X, res.Y, hand(i, d), frames[i].corners, points_of(frames[i], target_points), res.camera, setup,
                    r, nullptr);
    double sq = 0;
    for (const auto& v : r) sq += v.squaredNorm();
    res.frame_rms_px.push_back(r.empty() ? 0.0 : std::sqrt(sq / double(r.size())));
    total += sq;
    n += r.size();
  }
  res.corners = n;
  res.rms_px = n ? std::sqrt(total / double(n)) : 0.0;
  if (correct) res.hand_corrections = d;
  // Each frame's share of the reduced information and gradient (its corners' share, with its
  // own correction eliminated), for the frame-robust estimate.
  FrameRobustCovariance robust{S};
  for (std::size_t i = 0; i < frames.size(); ++i) {
    image_residuals(res.X, res.Y, hand(i, d), frames[i].corners, points_of(frames[i], target_points), res.camera, setup,
                    r, &J, correct ? &Jh : nullptr, opt.refine_intrinsics ? &Jc : nullptr);
    Vec gi = Vec::Zero(P);
    Mat Ai = Mat::Zero(P, P);
    Mat Bi = Mat::Zero(P, 6);
    Mat6 Di = prior.asDiagonal();
    Vec6 gDi = prior.cwiseProduct(d[i]);
    for (std::size_t k = 0; k < r.size(); ++k) {
      const double e = r[k].norm(), w = e <= huber ? 1.0 : huber / e;
      Jk.leftCols<12>() = J[k];
      if (opt.refine_intrinsics) Jk.rightCols(nc) = Jc[k];
      gi.noalias() += w * Jk.transpose() * r[k];
      Ai.noalias() += w * Jk.transpose() * Jk;
      if (correct) {
        Bi.noalias() += w * Jk.transpose() * Jh[k];
        Di.noalias() += w * Jh[k].transpose() * Jh[k];
        gDi.noalias() += w * Jh[k].transpose() * r[k];
      }
    }
    if (correct) {
      const Eigen::LDLT<Mat6> ldi(Di);
      gi.noalias() -= Bi * ldi.solve(gDi);
      Ai.noalias() -= Bi * ldi.solve(Mat(Bi.transpose()));
    }
    robust.add(Ai, gi);
  }
  const std::ptrdiff_t dof = 2 * std::ptrdiff_t(n) - P;
  // S is inverted scaled to a unit diagonal: the parameters' units (pixels, distortion
  // coefficients of r^2 to r^6) span many orders, which alone would make S look singular.
  const Vec unit = S.diagonal().cwiseMax(std::numeric_limits<double>::min()).cwiseSqrt().cwiseInverse();
  if (dof > 0 && unit.allFinite()) {
    const Eigen::FullPivLU<Mat> lu(unit.asDiagonal() * S * unit.asDiagonal());
    if (lu.isInvertible()) {
      const Mat Si = unit.asDiagonal() * lu.inverse() * unit.asDiagonal();
      const Mat C = Si * (weighted_sq / double(dof));
      if (C.allFinite()) {
        res.X_covariance = C.topLeftCorner<6, 6>();
        if (opt.refine_intrinsics) res.camera_covariance = C.bottomRightCorner(nc, nc);
      }
      if (const auto C_frames = robust.covariance()) res.X_covariance_frames = C_frames->topLeftCorner<6, 6>();
    }
  }
  res.X.q = res.X.q.canonical();
  res.Y.q = res.Y.q.canonical();
  return res;
}

}  // namespace hec
