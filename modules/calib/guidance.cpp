// Implementation of hec.guidance: fulcrum fit, candidate poses, their constraints and scores,
// the operator's instruction.
module;
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <limits>
#include <optional>
#include <span>
#include <tuple>
#include <string>
#include <vector>
module hec.guidance;

import hec.random;
import hec.refine;
import hec.linalg;

import hec.check;

namespace hec {
namespace {

using Mat12 = Eigen::Matrix<double, 12, 12>;

/// The pose `H` turned by `R` about the base point `pivot`.
Pose rotate_about(const Pose& H, const Vector3<double>& pivot, const Quat& R) {
  return {(R * H.q).normalized(), R.rotate(H.t - pivot) + pivot};
}

/// A unit vector orthogonal to `v`.
Vector3<double> orthogonal(const Vector3<double>& v) {
  const Vector3<double> helper = std::abs(v.x()) < 0.9 ? Vector3<double>::UnitX() : Vector3<double>::UnitY();
  return v.cross(helper).normalized();
}

// ---- fulcrum ------------------------------------------------------------------------------

/// Least-squares fit of the base point F and the line point o = B w (B spans the plane normal
/// to the hand-fixed direction d) to poses, for a fixed d; with `fixed_point`, F is given.
struct LineFit {
  double cost = 0;
  Vector3<double> point = Vector3<double>::Zero(), line_point = Vector3<double>::Zero();
  Eigen::Matrix<double, 5, 5> normal = Eigen::Matrix<double, 5, 5>::Zero();  ///< of (point, line point)
  bool ok = false;
};

LineFit fit_line(std::span<const Pose> poses, const Vector3<double>& d,
                 const std::optional<Vector3<double>>& fixed_point) {
  const Vector3<double> b1 = orthogonal(d), b2 = d.cross(b1);
  Eigen::Matrix<double, 3, 2> B;
  B << b1, b2;
  Eigen::Matrix<double, 5, 5> N = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> r = Eigen::Matrix<double, 5, 1>::Zero();
  for (const auto& H : poses) {
    const Matrix3<double> R = H.rotation_matrix();
    const Vector3<double> u = R * d;
    const Matrix3<double> P = Matrix3<double>::Identity() - u * u.transpose();
    Eigen::Matrix<double, 3, 5> A;
    A.leftCols<3>() = P;
    A.rightCols<2>() = -P * R * B;
    const Vector3<double> rhs = P * H.t;
    N.noalias() += A.transpose() * A;
    r.noalias() += A.transpose() * rhs;
  }
  LineFit out;
  out.normal = N;
  Eigen::Matrix<double, 5, 1> z = Eigen::Matrix<double, 5, 1>::Zero();
  if (fixed_point) {
    // Only w: N_ww w = r_w - N_wF F.
    const Eigen::Matrix2d Nw = N.bottomRightCorner<2, 2>();
    const Eigen::Vector2d rw = r.tail<2>() - N.bottomLeftCorner<2, 3>() * *fixed_point;
    const Eigen::Vector2d w = Nw.ldlt().solve(rw);
    z << *fixed_point, w;
  } else {
    const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt(N);
    if (ldlt.info() != Eigen::Success) return out;
    z = ldlt.solve(r);
  }
  if (!z.allFinite()) return out;
  out.point = z.head<3>();
  out.line_point = B * z.tail<2>();
  for (const auto& H : poses) {
    const Vector3<double> u = H.q.rotate(d);
    const Vector3<double> v = out.point - (H * out.line_point);
    out.cost += (v - u * u.dot(v)).squaredNorm();
  }
  out.ok = true;
  return out;
}

/// Spread (degrees) of the line's direction over the poses: the largest angle from the mean.
double direction_spread_deg(std::span<const Pose> poses, const Vector3<double>& d) {
  Vector3<double> mean = Vector3<double>::Zero();
  for (const auto& H : poses) mean += H.q.rotate(d);
  if (mean.norm() == 0) return 180;
  mean.normalize();
  double worst = 0;
  for (const auto& H : poses) worst = std::max(worst, std::acos(std::clamp(H.q.rotate(d).dot(mean), -1.0, 1.0)));
  return worst / deg;
}

/// Lines whose direction hardly turns between the poses are left out: along the axis of a
/// motion that turns about one axis every point is fixed, and such a line would fit any
/// sequence of motions about it.
constexpr double min_line_spread_deg = 5;

/// The hand-fixed line direction that fits best: a grid over the half sphere, then a shrinking
/// pattern search, among the directions that turn by at least min_line_spread_deg.
std::pair<Vector3<double>, LineFit> best_line(std::span<const Pose> poses,
                                              const std::optional<Vector3<double>>& fixed) {
  Vector3<double> best_d = Vector3<double>::UnitZ();
  LineFit best;
  best.cost = std::numeric_limits<double>::infinity();
  auto consider = [&](const Vector3<double>& d) {
    if (!fixed && direction_spread_deg(poses, d) < min_line_spread_deg) return false;
    const LineFit f = fit_line(poses, d, fixed);
    if (f.ok && f.cost < best.cost) {
      best = f;
      best_d = d;
      return true;
    }
    return false;
  };
  constexpr int grid = 500;  // Fibonacci points on the half sphere z >= 0
  const double golden = std::numbers::pi * (3 - std::sqrt(5.0));
  for (int i = 0; i < grid; ++i) {
    const double z = 1 - (i + 0.5) / grid;
    const double r = std::sqrt(std::max(0.0, 1 - z * z));
    consider(Vector3<double>(r * std::cos(golden * i), r * std::sin(golden * i), z));
  }
  // Pattern search from the best grid point; bounded, since on wild poses the cost can keep
  // falling by rounding-sized amounts for a long time.
  int moves = 0;
  for (double step = 3 * deg; step > 1e-5 * deg && moves < 300;) {
    ++moves;
    const Vector3<double> a = orthogonal(best_d), b = best_d.cross(a);
    bool moved = false;
    for (const Vector3<double>& axis : {a, b, Vector3<double>(-a), Vector3<double>(-b)})
      moved |= consider(Quat::from_axis_angle(axis, step).rotate(best_d).normalized());
    if (!moved) step /= 2;
  }
  return {best_d, best};
}

/// Up to `cap` poses spread evenly over the list (the fulcrum search needs no more).
std::vector<Pose> thinned(std::span<const Pose> poses, std::size_t cap) {
  std::vector<Pose> out;
  const std::size_t n = poses.size();
  for (std::size_t j = 0; j < std::min(n, cap); ++j) out.push_back(poses[j * n / std::min(n, cap)]);
  return out;
}

/// The fit's parameters as perturbations of the optimum: the point (3), the line point in the
/// plane normal to the line (2), the line's direction (2, radians about the plane's axes).
using Vec7 = Eigen::Matrix<double, 7, 1>;
using Mat7 = Eigen::Matrix<double, 7, 7>;

/// A fulcrum fit with the covariance of its parameters, for bounding where a pose's line passes.
struct FulcrumFit {
  Vector3<double> point = Vector3<double>::Zero(), line_point = Vector3<double>::Zero();
  Vector3<double> direction = Vector3<double>::UnitZ();
  Eigen::Matrix<double, 3, 2> plane = Eigen::Matrix<double, 3, 2>::Zero();  ///< basis normal to the direction
  Mat7 covariance = Mat7::Zero();
  int dof = 0;
  /// Where the line of `H`, with the parameters perturbed by `x`, passes the point: the offset
  /// vector from the line to the point, normal to the line.
  Vector3<double> offset(const Pose& H, const Vec7& x) const {
    const Vector3<double> d = (direction + plane.col(0) * x[5] + plane.col(1) * x[6]).normalized();
    const Vector3<double> o = line_point + plane * x.segment<2>(3);
    const Vector3<double> u = H.q.rotate(d);
    const Vector3<double> v = point + x.head<3>() - H * o;
    return v - u * u.dot(v);
  }
  Eigen::Matrix<double, 3, 7> offset_jacobian(const Pose& H) const {
    Eigen::Matrix<double, 3, 7> J;
    for (int k = 0; k < 7; ++k) {
      Vec7 h = Vec7::Zero();
      h[k] = k < 5 ? 1e-4 * (1 + point.norm()) : 1e-6;
      J.col(k) = (offset(H, h) - offset(H, -h)) / (2 * h[k]);
    }
    return J;
  }
};

/// The covariance of the 7 parameters at the optimum `f` for direction `d_in`: Gauss-Newton with
/// the numeric Jacobian of the offsets, sigma^2 from the offsets (2 per pose). Empty when the
/// poses leave a parameter free.
std::optional<FulcrumFit> fulcrum_fit(std::span<const Pose> poses, const Vector3<double>& d_in, const LineFit& f) {
  FulcrumFit out;
  out.point = f.point;
  out.line_point = f.line_point;
  out.direction = d_in;
  const Vector3<double> b1 = orthogonal(d_in), b2 = d_in.cross(b1);
  out.plane << b1, b2;
  Eigen::MatrixXd J(3 * static_cast<Eigen::Index>(poses.size()), 7);
  for (std::size_t j = 0; j < poses.size(); ++j)
    J.middleRows<3>(3 * static_cast<Eigen::Index>(j)) = out.offset_jacobian(poses[j]);
  out.dof = std::max(1, 2 * static_cast<int>(poses.size()) - 7);
  const Mat7 JtJ = J.transpose() * J;
  const Eigen::FullPivLU<Mat7> lu(JtJ);
  if (!lu.isInvertible()) return std::nullopt;
  out.covariance = lu.inverse() * (f.cost / out.dof);
  if (!out.covariance.allFinite()) return std::nullopt;
  return out;
}

Fulcrum make_fulcrum(std::span<const Pose> poses, const Vector3<double>& d_in, const LineFit& f, bool given) {
  Fulcrum fl;
  fl.point = f.point;
  fl.line_point = f.line_point;
  fl.rms_distance = std::sqrt(f.cost / double(poses.size()));
  fl.given = given;
  if (!given) {
    fl.point_sigma = std::numeric_limits<double>::infinity();
    if (const auto fit = fulcrum_fit(poses, d_in, f)) {
      const auto es = symmetric_eigen(Matrix3<double>(fit->covariance.topLeftCorner<3, 3>()));
      if (es.values.allFinite()) {
        fl.point_sigma = std::sqrt(std::max(0.0, es.values[2]));
        fl.uncertain_direction = es.vectors.col(2);
      }
    }
  }
  // Orient the direction from the hand towards the point.
  double along = 0;
  for (const auto& H : poses) along += H.q.rotate(d_in).dot(f.point - H * f.line_point);
  fl.line_direction = along >= 0 ? d_in : Vector3<double>(-d_in);
  return fl;
}

/// find_fulcrum, with the fit's covariance.
struct FoundFulcrum {
  Fulcrum fulcrum;
  std::optional<FulcrumFit> fit;
};
std::optional<FoundFulcrum> locate_fulcrum(std::span<const Pose> poses_in, double tolerance) {
  // 7 unknowns, 2 equations per pose: from 6 poses on the point's uncertainty is itself known
  // (with 4 or 5 it is often underestimated tenfold: the fit follows the noise).
  if (poses_in.size() < 6) return std::nullopt;
  std::vector<Pose> poses = thinned(poses_in, 200);
  // Robot pose spikes put single poses off the line: fit, drop the poses far from it (beyond
  // three times the median distance and the tolerance), fit again; at most a fifth may go.
  for (int round = 0; round < 3; ++round) {
    const auto [d, fit] = best_line(poses, std::nullopt);
    if (!fit.ok) return std::nullopt;
    std::vector<double> dist;
    for (const auto& H : poses) {
      const Vector3<double> u = H.q.rotate(d), v = fit.point - H * fit.line_point;
      dist.push_back((v - u * u.dot(v)).norm());
    }
    std::vector<double> sorted(dist);
    std::sort(sorted.begin(), sorted.end());
    const double cut = std::max(3 * sorted[sorted.size() / 2], tolerance);
    std::vector<Pose> kept;
    for (std::size_t j = 0; j < poses.size(); ++j)
      if (dist[j] <= cut) kept.push_back(poses[j]);
    if (kept.size() == poses.size() || kept.size() < 6 ||
        5 * kept.size() < 4 * std::min<std::size_t>(poses_in.size(), 200)) {
      const Fulcrum fl = make_fulcrum(poses, d, fit, false);
      if (!(fl.rms_distance <= tolerance)) return std::nullopt;
      if (!std::isfinite(fit.cost)) return std::nullopt;
      return FoundFulcrum{fl, fulcrum_fit(poses, d, fit)};
    }
    poses = std::move(kept);
  }
  const auto [d, fit] = best_line(poses, std::nullopt);
  if (!fit.ok) return std::nullopt;
  const Fulcrum fl = make_fulcrum(poses, d, fit, false);
  if (!(fl.rms_distance <= tolerance) || !std::isfinite(fit.cost)) return std::nullopt;
  return FoundFulcrum{fl, fulcrum_fit(poses, d, fit)};
}

/// The trocar as far as the session can vouch for it. A frame recorded at a suggested pose passes
/// the estimate of the point by construction, so it confirms the estimate whether it is right or
/// not: along a direction the earlier frames leave open (motions about one axis let the point
/// slide along it) the estimate keeps its error while its reported uncertainty shrinks. Frames
/// recorded pivoting about the real point do not do that. When the caller says how many of the
/// first frames are of that kind (`reference_frames` > 0), their fit is the reference; otherwise
/// every prefix from half the frames on (at least 6) is one, and a pose must satisfy them all.
std::vector<std::pair<FulcrumFit, int>> trocar_references(std::span<const Pose> hands, double tolerance,
                                                          int reference_frames) {
  const int n = static_cast<int>(hands.size());
  std::vector<int> lengths;
  if (reference_frames >= 6 && reference_frames <= n) {
    lengths.push_back(reference_frames);
  } else {
    for (int m = std::max(6, (n + 1) / 2); m <= n; m = m == n ? n + 1 : std::min(n, std::max(m + 1, m * 5 / 4)))
      lengths.push_back(m);
  }
  std::vector<std::pair<FulcrumFit, int>> out;
  for (const int m : lengths)
    if (const auto found = locate_fulcrum(hands.first(static_cast<std::size_t>(m)), tolerance); found && found->fit)
      out.emplace_back(*found->fit, m);
  return out;
}

// ---- candidates -----------------------------------------------------------------------------

/// Where the target must be seen: the ranges of the recorded views, widened by the margins.
struct ViewLimits {
  double min_distance = 0, max_distance = 0;  ///< of the target point from the camera
  double max_off_axis = 0;                    ///< angle of the target point from the optical axis, radians
  double max_tilt = 0;                        ///< angle between the target's normal and the line of sight
};

struct Viewing {
  double distance, off_axis, tilt;
};
Viewing viewing(const Pose& camera_T_target, const Vector3<double>& target_point) {
  const Vector3<double> p = camera_T_target * target_point;
  const double d = p.norm();
  const Vector3<double> n = camera_T_target.q.rotate(Vector3<double>::UnitZ());
  const double off = d > 0 ? std::acos(std::clamp(p.z() / d, -1.0, 1.0)) : std::numbers::pi;
  const double tilt = d > 0 ? std::acos(std::clamp(std::abs(n.dot(p / d)), 0.0, 1.0)) : std::numbers::pi / 2;
  return {d, off, tilt};
}

bool in_view(const Viewing& v, const ViewLimits& l) {
  return v.distance >= l.min_distance && v.distance <= l.max_distance && v.off_axis <= l.max_off_axis &&
         v.tilt <= l.max_tilt;
}

struct Candidate {
  Pose H;
  double score = 0;
  int nearest = 0;  ///< position in the used-frame list
};

/// What the sampler and the scorer share.
struct Problem {
  Setup setup = Setup::eye_in_hand;
  Pose X, Y;
  std::vector<Observation> used;  ///< frames the calibration used
  Mat12 info = Mat12::Zero();     ///< their information
  double rotation_scale = 1, translation_scale = 1;
  ResultTolerance tolerance;
  ViewLimits view;
  StepLimit step;
  std::optional<Fulcrum> fulcrum;
  /// Insertion depths (signed distance from the line's point to the fulcrum along the line) seen
  /// in the recorded frames: the suggestions stay within them plus a quarter of their span, as
  /// the line's direction is known only as well as those depths vary.
  double depth_lo = 0, depth_hi = 0;
  double insertion_range = 0;  ///< half-range of the insertion changes sampled along the line
  /// The trocar as the frames that can vouch for it know it (trocar_references), each with its
  /// number of sigmas: a candidate's shaft must pass every point within them within
  /// `trocar_tolerance`.
  std::vector<std::pair<FulcrumFit, double>> trocar_references;
  double trocar_tolerance = 0;
  Vector3<double> target_point = Vector3<double>::Zero();
  double old_rr = 0, old_tt = 0;  ///< traces of the current model covariance blocks (info units)
  /// Working points (camera frame) and the variances of X p at them now (info units).
  std::vector<Vector3<double>> points;
  std::vector<double> old_point_variance;
  /// With a prior the frames agree with: their noise, which makes the information absolute (each
  /// frame whitened by it) so that the prior's inverse covariance can join it.
  std::optional<FrameNoise> noise;
  double typical_distance = 1;  ///< median viewing distance of the recorded frames
  std::optional<CameraImage> camera;
  std::vector<Vector3<double>> outline;
  double image_margin = 0;
  std::vector<Pose> failed;  ///< hand poses of frames where the target was not found
};

/// Pixel of a camera-frame point (OpenCV's distortion model, k1 k2 p1 p2 k3 and the rational
/// model's k4 k5 k6); empty behind the camera.
std::optional<Eigen::Vector2d> project(const CameraImage& c, const Vector3<double>& p) {
  if (!(p.z() > 0)) return std::nullopt;
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const auto k = [&](std::size_t i) { return i < c.distortion.size() ? c.distortion[i] : 0.0; };
  const double radial = (1 + r2 * (k(0) + r2 * (k(1) + r2 * k(4)))) / (1 + r2 * (k(5) + r2 * (k(6) + r2 * k(7))));
  const double xd = x * radial + 2 * k(2) * x * y + k(3) * (r2 + 2 * x * x);
  const double yd = y * radial + k(2) * (r2 + 2 * y * y) + 2 * k(3) * x * y;
  return Eigen::Vector2d(c.fx * xd + c.cx, c.fy * yd + c.cy);
}

bool outline_in_image(const Problem& p, const Pose& camera_T_target) {
  if (!p.camera || p.outline.empty()) return true;
  const double m = p.image_margin;
  for (const auto& q : p.outline) {
    const Vector3<double> pc = camera_T_target * q;
    // Far off the axis the distortion polynomial folds back: require the ray within 70 degrees.
    if (!(pc.z() > 0) || std::hypot(pc.x(), pc.y()) > 2.75 * pc.z()) return false;
    const auto px = project(*p.camera, pc);
    if (!px || px->x() < m || px->y() < m || px->x() > p.camera->width - 1 - m || px->y() > p.camera->height - 1 - m)
      return false;
  }
  return true;
}

Pose predicted_view(const Problem& p, const Pose& H) { return predicted_camera_T_target(H, p.X, p.Y, p.setup); }

/// Index of the nearest used frame within the step limit, or -1.
int within_step(const Problem& p, const Pose& H) {
  int best = -1;
  double best_d = 2;
  for (std::size_t j = 0; j < p.used.size(); ++j) {
    const Pose& F = p.used[j].base_T_hand;
    const double r = angle_between(F.q, H.q) / (p.step.rotation_deg * deg);
    const double t = (F.t - H.t).norm() / p.step.translation;
    const double d = std::max(r, t);
    if (d <= 1 && d < best_d) {
      best_d = d;
      best = static_cast<int>(j);
    }
  }
  return best;
}

/// X's covariance (info units) with `extra` information, and what the score and the prediction
/// take from it: the traces of its rotation and translation blocks, the variances of X p at the
/// working points.
struct Spread {
  Eigen::Matrix<double, 6, 6> X_covariance;
  double rr = 0, tt = 0;
  std::vector<double> point_variance;
};

Spread spread_with(const Problem& p, const Mat12& extra) {
  Mat12 Hn = p.info + extra;
  Hn.diagonal().array() += 1e-12 * Hn.diagonal().maxCoeff();
  const Eigen::LDLT<Mat12> ldlt(Hn);
  const Eigen::Matrix<double, 12, 6> Z = ldlt.solve(Eigen::Matrix<double, 12, 6>::Identity());
  Spread s{Z.topRows<6>(), Z.topRows<3>().diagonal().sum(), Z.block<3, 3>(3, 3).diagonal().sum(), {}};
  for (const auto& q : p.points) {
    const Eigen::Matrix<double, 3, 6> J = point_jacobian(p.X, q);
    s.point_variance.push_back((J * s.X_covariance * J.transpose()).trace());
  }
  return s;
}

/// The information a frame at H would add. For choosing (`weighted`), a camera pose from a
/// target seen farther away counts less: image errors scale with the distance, so its weight is
/// (typical distance / distance)^2. The refinement weighs every frame alike, so the predicted
/// uncertainty uses the plain information. With the frames' noise (Problem::noise) the frame is
/// whitened by it, as refine_hand_eye_with_prior weighs it.
Mat12 frame_information(const Problem& p, const Pose& H, bool weighted) {
  const Observation o{0, H, predicted_view(p, H)};
  Eigen::Matrix<double, 6, 12> J;
  if (p.noise) {
    const auto W = frame_noise_weights(*p.noise, p.X, p.Y, std::span(&o, 1), p.setup);
    J = W.empty() ? Eigen::Matrix<double, 6, 12>::Zero()
                  : joint_residual_with_jacobian(p.X, p.Y, o, p.setup, JointWeights{}, &W.front()).J;
  } else {
    J = joint_residual_jacobian(p.X, p.Y, o, p.setup, p.rotation_scale, p.translation_scale);
  }
  if (!weighted) return J.transpose() * J;
  const double d = viewing(o.camera_T_target.value(), p.target_point).distance;
  const double w = d > 0 ? std::min(4.0, std::pow(p.typical_distance / d, 2)) : 1.0;
  return J.transpose() * J * w;
}

double score_of(const Problem& p, const Pose& H) {
  const Spread s = spread_with(p, frame_information(p, H, true));
  const double tr = p.tolerance.rotation_deg * deg, tt_tol = p.tolerance.translation;
  // The variance factor is common to every candidate: relative scores need no absolute scale.
  return s.rr / (tr * tr) + s.tt / (tt_tol * tt_tol);
}

/// How far the shaft of `H` may pass from the true trocar point at worst: the offset under the
/// reference fit plus `k` sigma of its spread (the covariance of the 7 fit parameters carried to
/// the offset, largest direction).
double trocar_offset_bound(const FulcrumFit& f, const Pose& H, double k) {
  const Eigen::Matrix<double, 3, 7> J = f.offset_jacobian(H);
  const Matrix3<double> S = J * f.covariance * J.transpose();
  const auto es = symmetric_eigen(S);
  return f.offset(H, Vec7::Zero()).norm() + k * std::sqrt(std::max(0.0, es.values[2]));
}

/// A candidate: a recorded (or given) pose turned about the pivot by up to `max_angle`,
/// shifted along the fulcrum line or a little in space. Empty when it breaks a constraint.
std::optional<Candidate> sample(const Problem& p, Random& rng, const Pose& from, double max_angle, double shift) {
  const Vector3<double> pivot =
      p.fulcrum ? p.fulcrum->point
                : (p.setup == Setup::eye_in_hand ? p.Y * p.target_point : from * (p.Y * p.target_point));
  const Quat R = Quat::from_axis_angle(rng.unit_vector(), rng.uniform(0.1, 1.0) * max_angle);
  Pose H = rotate_about(from, pivot, R);
  if (p.fulcrum) {
    const Vector3<double> u = H.q.rotate(p.fulcrum->line_direction);
    H.t += u * (rng.uniform(-1.0, 1.0) * shift);
    const double depth = (p.fulcrum->point - H * p.fulcrum->line_point).dot(u);
    if (!p.trocar_references.empty()) {
      // The bound carries the uncertainty of the line's direction to any insertion depth.
      for (const auto& [fit, k] : p.trocar_references)
        if (!(trocar_offset_bound(fit, H, k) <= p.trocar_tolerance)) return std::nullopt;
    } else {
      const double slack = 0.25 * (p.depth_hi - p.depth_lo);
      if (depth < p.depth_lo - slack || depth > p.depth_hi + slack) return std::nullopt;
    }
  } else {
    H.t += rng.in_ball(shift);
  }
  const Pose view = predicted_view(p, H);
  if (!in_view(viewing(view, p.target_point), p.view) || !outline_in_image(p, view)) return std::nullopt;
  for (const auto& F : p.failed)
    if (angle_between(F.q, H.q) < 6 * deg && (F.t - H.t).norm() < 0.1 * p.step.translation) return std::nullopt;
  // No second frame at (nearly) a recorded pose: it forms no motion with it, and where a pose
  // reads wrong (a spike) two frames there would agree with each other against the rest.
  const double apart = std::min(5.0, 0.5 * p.step.rotation_deg) * deg;
  for (const auto& f : p.used)
    if (angle_between(f.base_T_hand.q, H.q) < apart) return std::nullopt;
  const int near = within_step(p, H);
  if (near < 0) return std::nullopt;
  return Candidate{H, 0, near};
}

// ---- words ---------------------------------------------------------------------------------

/// What the operator does to go from `now` to `next` (both base_T_hand).
std::string instruction_for(const Problem* p, const std::optional<Fulcrum>& fl, const Pose& now, const Pose& next,
                            int now_index, const std::string& unit, Setup setup) {
  const std::string u = unit.empty() ? "" : " " + unit;
  std::string s = "From the current pose (frame " + std::to_string(now_index) + "): ";
  if (fl) {
    const Vector3<double> a = now.q.rotate(fl->line_direction), b = next.q.rotate(fl->line_direction);
    const double tilt = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
    // Roll: what is left of the rotation after turning the shaft direction a onto b (about
    // a x b; when the two are parallel to rounding, about any axis normal to a).
    const Vector3<double> normal = a.cross(b);
    const Quat align =
        tilt < 1e-9 ? Quat::identity() : Quat::from_axis_angle(normal.norm() > 1e-12 ? normal : orthogonal(a), tilt);
    const Quat rest = next.q * (align * now.q).conjugate();
    const auto aa = rest.canonical().to_axis_angle();
    const double roll = aa.angle * (aa.axis.dot(b) >= 0 ? 1 : -1);
    const double depth_now = (fl->point - now * fl->line_point).dot(a);
    const double depth_next = (fl->point - next * fl->line_point).dot(b);
    const double deeper = depth_now - depth_next;  // the hand comes closer to the trocar: deeper in
    std::vector<std::string> parts;
    if (tilt > 0.5 * deg)
      parts.push_back("tilt the endoscope by " + fixed_number(tilt / deg, 0) +
                      " deg about the trocar point, so that its tip moves towards " + describe_direction(b - a) +
                      " of the base");
    if (std::abs(roll) > 0.5 * deg)
      parts.push_back(std::string("roll it by ") + fixed_number(std::abs(roll) / deg, 0) + " deg about the shaft (" +
                      (roll > 0 ? "counter-clockwise" : "clockwise") + " seen from the tip)");
    if (std::abs(deeper) > 0.005 * std::max(1e-12, std::abs(depth_now)))
      parts.push_back((deeper > 0 ? "insert it " : "pull it back ") + fixed_number(std::abs(deeper), 1) + u +
                      (deeper > 0 ? " deeper" : ""));
    if (parts.empty()) parts.push_back("keep the pose");
    for (std::size_t i = 0; i < parts.size(); ++i)
      s += (i == 0 ? "" : (i + 1 == parts.size() ? ", then " : ", ")) + parts[i];
  } else {
    const Quat rel = (now.q.conjugate() * next.q).canonical();
    const auto aa = rel.to_axis_angle();
    const Vector3<double> move = next.t - now.t;
    s += "rotate the hand by " + fixed_number(aa.angle / deg, 0) + " deg about its axis " +
         describe_direction(aa.axis) + " (hand frame)";
    if (move.norm() > 0)
      s += " and move it by " + fixed_number(move.norm(), 1) + u + " towards " + describe_direction(move) +
           " of the base";
    if (p)
      s += setup == Setup::eye_in_hand ? ", pivoting the camera about the target"
                                       : ", turning the target about its centre";
  }
  s += "; the hand then stands at (" + fixed_number(next.t.x(), 1) + ", " + fixed_number(next.t.y(), 1) + ", " +
       fixed_number(next.t.z(), 1) + ")" + u + " in the base frame.";
  return s;
}

/// The largest turn about the trocar point found that keeps the shaft within `tolerance` of the
/// real point when the found one is 3 sigma off: turning by theta about a point that is off by e
/// moves the line by 2 e sin(theta / 2). A half turn when the point is known well enough.
double trocar_turn_cap(const Fulcrum& fl, double tolerance) {
  if (!(3 * fl.point_sigma > tolerance)) return std::numbers::pi;
  return 2 * std::asin(std::min(1.0, tolerance / (2 * 3 * fl.point_sigma)));
}

// ---- the two kinds of advice ----------------------------------------------------------------

/// With too little data for an estimate of X: turn about an axis that the recorded hand
/// motions lack (perpendicular to theirs), by 30 degrees, about the trocar if there is one.
NextPose generic(std::span<const Observation> frames, Setup setup, const GuidanceOptions& o, std::string why,
                 const std::optional<Fulcrum>& fl, const std::string& unit) {
  NextPose out;
  out.basis = "generic";
  out.generic_reason = std::move(why);
  out.fulcrum = fl;
  const Observation& now = frames.back();
  out.current_frame = now.index;
  // Rotation axes of the hand motions: hand frame (eye-in-hand) or base frame (eye-to-hand),
  // the frames in which A X = X B relates them to the camera's.
  Matrix3<double> S = Matrix3<double>::Zero();
  std::vector<const Observation*> seen;
  for (const auto& f : frames)
    if (f.camera_T_target) seen.push_back(&f);
  for (std::size_t i = 0; i < seen.size(); ++i)
    for (std::size_t k = i + 1; k < seen.size(); ++k) {
      const Pose& a = seen[i]->base_T_hand;
      const Pose& b = seen[k]->base_T_hand;
      const Quat A = setup == Setup::eye_in_hand ? a.q.conjugate() * b.q : b.q * a.q.conjugate();
      const auto aa = A.canonical().to_axis_angle();
      if (aa.angle > 2 * deg) S += aa.axis * aa.axis.transpose() * aa.angle;
    }
  // The axis the recorded motions lack most first; when the robot cannot reach that step
  // (GuidanceOptions::reachable), the opposite turn, the other axes, then half the angle.
  Matrix3<double> axes = Matrix3<double>::Identity();
  if (S.trace() > 0) axes = symmetric_eigen(S).vectors;
  // At a trocar, no more than the point found allows (trocar_turn_cap): a recorder that drives
  // the robot takes this step too. (A roll about the shaft is no way out: the shaft's line in the
  // hand is as uncertain as the point.)
  const double uncapped = std::min(30.0, o.max_step ? o.max_step->rotation_deg : 30.0) * deg;
  const double full_angle = fl ? std::min(uncapped, trocar_turn_cap(*fl, o.trocar_tolerance)) : uncapped;
  const auto step = [&](const Vector3<double>& axis, double angle) {
    if (fl) {
      // Through the trocar: tilt about an axis through it, perpendicular to the shaft.
      const Vector3<double> shaft = now.base_T_hand.q.rotate(fl->line_direction);
      Vector3<double> a = setup == Setup::eye_in_hand ? now.base_T_hand.q.rotate(axis) : axis;
      a -= shaft * shaft.dot(a);
      if (a.norm() < 1e-6) a = orthogonal(shaft);
      return rotate_about(now.base_T_hand, fl->point, Quat::from_axis_angle(a.normalized(), angle));
    }
    if (setup == Setup::eye_in_hand)
      return now.base_T_hand * Pose{Quat::from_axis_angle(axis, angle), Vector3<double>::Zero()};
    return rotate_about(now.base_T_hand, now.base_T_hand.t, Quat::from_axis_angle(axis, angle));
  };
  double angle = full_angle;
  Pose next = step(Vector3<double>(axes.col(0)), angle);
  if (o.reachable && !o.reachable(next)) {
    [&] {
      for (const double scale : {1.0, 0.5})
        for (int k = 0; k < 3; ++k)
          for (const double sign : {1.0, -1.0})
            if (const Pose candidate =
                    step(Vector3<double>(sign * axes(0, k), sign * axes(1, k), sign * axes(2, k)), scale * full_angle);
                o.reachable(candidate)) {
              next = candidate;
              angle = scale * full_angle;
              return;
            }
    }();
  }
  std::string trocar_note;
  const std::string in_unit = unit.empty() ? "" : " " + unit;
  if (fl && full_angle < uncapped)
    trocar_note = "; the trocar point is known to " + fixed_number(3 * fl->point_sigma, 1) + in_unit +
                  " (3 sigma) only: the turn is kept to " + fixed_number(full_angle / deg, 1) +
                  " deg so that the shaft stays within " + fixed_number(o.trocar_tolerance, 1) + in_unit +
                  " of the real point; tilts about the real trocar in other directions, by hand, pin it down";
  PoseSuggestion sug;
  sug.base_T_hand = next;
  sug.from_frame = now.index;
  sug.step_rotation_deg = angle / deg;
  sug.step_translation = (next.t - now.base_T_hand.t).norm();
  sug.instruction = instruction_for(nullptr, fl, now.base_T_hand, next, now.index, unit, setup) +
                    " (A generic first step: " + out.generic_reason + "; keep the target in view" + trocar_note + ".)";
  out.suggestions.push_back(sug);
  return out;
}

}  // namespace

std::optional<Fulcrum> find_fulcrum(std::span<const Pose> poses_in, double tolerance) {
  const auto found = locate_fulcrum(poses_in, tolerance);
  if (!found) return std::nullopt;
  return found->fulcrum;
}

Fulcrum fulcrum_through(std::span<const Pose> poses_in, const Vector3<double>& point) {
  const std::vector<Pose> poses = thinned(poses_in, 200);
  const auto [d, fit] = best_line(poses, point);
  Fulcrum fl = make_fulcrum(poses, d, fit, true);
  fl.point = point;
  return fl;
}

NextPose suggest_next_pose(std::span<const Observation> frames, Setup setup, const CalibrationOptions& calibration,
                           const GuidanceOptions& o) {
  if (!(o.candidates > 0) || !(o.distance_margin >= 0) || !(o.angle_margin_deg >= 0) ||
      (o.max_step && !(o.max_step->rotation_deg > 0 && o.max_step->translation > 0)) || !(o.fulcrum_tolerance > 0) ||
      !(o.trocar_tolerance > 0) || !(o.fulcrum_point_sigma >= 0))
    throw CalibrationError(CalibrationError::Kind::invalid_input, "guidance options out of range");
  // The same input checks as calibrate(): finite poses, unit quaternions up to drift, positions
  // that can be squared; then the quaternions normalised.
  std::vector<Observation> checked(frames.begin(), frames.end());
  for (auto& f : checked) {
    for (Pose* p : {&f.base_T_hand, f.camera_T_target ? &*f.camera_T_target : nullptr}) {
      if (!p) continue;
      if (!p->q.wxyz().allFinite() || !p->t.allFinite() || !(std::abs(p->q.norm() - 1) <= 0.1) ||
          !(p->t.lpNorm<Eigen::Infinity>() < 1e150))
        throw CalibrationError(CalibrationError::Kind::invalid_input,
                               "frame " + std::to_string(f.index) + ": " +
                                   (p == &f.base_T_hand ? "base_T_hand" : "camera_T_target") +
                                   " is not a finite rigid transform with a unit quaternion");
      p->q = p->q.normalized();
    }
  }
  frames = checked;
  std::size_t usable = 0;
  for (const auto& f : frames) usable += f.camera_T_target ? 1 : 0;
  if (usable == 0)
    throw CalibrationError(CalibrationError::Kind::too_few_frames,
                           "no usable frame: none of the " + std::to_string(frames.size()) +
                               " frames has a camera pose, so there is nothing to plan from");
  const std::string unit = calibration.tolerance.length_unit;

  std::vector<Pose> hands;
  for (const auto& f : frames) hands.push_back(f.base_T_hand);
  std::optional<Fulcrum> fl;
  if (o.fulcrum_mode == GuidanceOptions::FulcrumMode::given) {
    fl = fulcrum_through(hands, o.fulcrum_point);
    fl->point_sigma = o.fulcrum_point_sigma;
  } else if (o.fulcrum_mode == GuidanceOptions::FulcrumMode::automatic)
    fl = find_fulcrum(hands, o.fulcrum_tolerance);

  // The current estimate; a rough one from smaller rotations when the angle range leaves none.
  CalibrationOptions cal = calibration;
  cal.refine = true;
  std::optional<CalibrationResult> r;
  std::string why;
  if (usable < 3) {
    why = std::to_string(usable) + (usable == 1 ? " usable frame" : " usable frames") +
          ", at least 3 are needed for an estimate";
  } else {
    for (int attempt = 0; attempt < 2 && !r; ++attempt) {
      try {
        r = calibrate(frames, setup, cal);
      } catch (const CalibrationError& e) {
        if (e.kind() == CalibrationError::Kind::invalid_input) throw;
        why = e.what();
        if (e.kind() != CalibrationError::Kind::too_few_motions || cal.min_angle_deg <= 1) break;
        cal.min_angle_deg = 1;
      }
    }
  }
  if (!r || !r->uncertainty) {
    if (r) why = "the frames leave no uncertainty estimate";
    NextPose g = generic(frames, setup, o, why, fl, unit);
    g.current = r;
    return g;
  }

  Problem p;
  p.setup = setup;
  p.X = r->X;
  p.Y = r->Y;
  p.rotation_scale = r->frame_rotation_scale;
  p.translation_scale = r->frame_translation_scale;
  p.tolerance = calibration.tolerance;
  p.target_point = o.target_point;
  p.camera = o.camera;
  p.outline = o.target_outline;
  p.image_margin = o.image_margin_px;
  for (const auto& f : frames)
    if (!f.camera_T_target) p.failed.push_back(f.base_T_hand);
  {
    std::vector<int> used(r->frames_used);
    std::sort(used.begin(), used.end());
    for (const auto& f : frames)
      if (f.camera_T_target && std::binary_search(used.begin(), used.end(), f.index)) p.used.push_back(f);
  }
  p.points = calibration.points;
  if (r->prior && r->prior->used && calibration.prior) {
    // The frames whitened by their noise, and the prior's information on X (its inverse
    // covariance; the Jacobian of its residual is near the identity at the posterior).
    p.noise = calibration.prior->noise ? calibration.prior->noise : r->frame_noise;
    const auto W =
        p.noise ? frame_noise_weights(*p.noise, p.X, p.Y, p.used, setup) : std::vector<Eigen::Matrix<double, 6, 6>>{};
    if (W.size() != p.used.size()) {
      p.noise.reset();
    } else {
      for (std::size_t i = 0; i < p.used.size(); ++i) {
        const auto J = joint_residual_with_jacobian(p.X, p.Y, p.used[i], setup, JointWeights{}, &W[i]).J;
        p.info += J.transpose() * J;
      }
      p.info.topLeftCorner<6, 6>() += calibration.prior->X.covariance.inverse();
    }
  }
  if (!p.noise) p.info = joint_information(p.X, p.Y, p.used, setup, p.rotation_scale, p.translation_scale);
  const Spread now_spread = spread_with(p, Mat12::Zero());
  p.old_rr = now_spread.rr;
  p.old_tt = now_spread.tt;
  p.old_point_variance = now_spread.point_variance;

  // The views seen so far.
  double dmin = std::numeric_limits<double>::infinity(), dmax = 0, off = 0, tilt = 0;
  std::vector<double> distances;
  for (const auto& f : p.used) {
    const Viewing v = viewing(*f.camera_T_target, p.target_point);
    distances.push_back(v.distance);
    dmin = std::min(dmin, v.distance);
    dmax = std::max(dmax, v.distance);
    off = std::max(off, v.off_axis);
    tilt = std::max(tilt, v.tilt);
  }
  std::nth_element(distances.begin(), distances.begin() + std::ptrdiff_t(distances.size() / 2), distances.end());
  p.typical_distance = distances[distances.size() / 2];
  if (p.camera) {
    // The predicted view is only as good as X and Y: widen the image margin by three sigma of
    // where the target may appear.
    const double sigma = r->uncertainty->rotation_deg * deg + r->uncertainty->translation / p.typical_distance;
    p.image_margin += 3 * std::max(p.camera->fx, p.camera->fy) * sigma;
  }
  p.view = {dmin / (1 + o.distance_margin), dmax * (1 + o.distance_margin), off + o.angle_margin_deg * deg,
            std::min(tilt + o.angle_margin_deg * deg, 80 * deg)};

  // Step limit: the span of the session unless given.
  if (o.max_step) {
    p.step = *o.max_step;
  } else {
    double span_r = 0, span_t = 0;
    const std::size_t n = p.used.size();
    const std::size_t stride = n > 400 ? n / 400 : 1;
    for (std::size_t i = 0; i < n; i += stride)
      for (std::size_t k = i + stride; k < n; k += stride) {
        span_r = std::max(span_r, angle_between(p.used[i].base_T_hand.q, p.used[k].base_T_hand.q));
        span_t = std::max(span_t, (p.used[i].base_T_hand.t - p.used[k].base_T_hand.t).norm());
      }
    p.step.rotation_deg = std::max(15.0, span_r / deg);
    // Turning about the pivot by that angle moves the hand by the chord: allow it.
    std::vector<double> lever;
    for (const auto& f : p.used) {
      const Vector3<double> pivot =
          fl ? fl->point
             : (setup == Setup::eye_in_hand ? p.Y * p.target_point : f.base_T_hand * (p.Y * p.target_point));
      lever.push_back((f.base_T_hand.t - pivot).norm());
    }
    std::nth_element(lever.begin(), lever.begin() + std::ptrdiff_t(lever.size() / 2), lever.end());
    p.step.translation =
        std::max({span_t, 2 * lever[lever.size() / 2] * std::sin(p.step.rotation_deg * deg / 2), 1e-9});
  }
  if (fl && o.fulcrum_mode == GuidanceOptions::FulcrumMode::automatic) {
    // Every candidate's shaft within the trocar tolerance of wherever the reference frames allow
    // the point to be: 3 sigma, widened for their few degrees of freedom (the variance of
    // Student's t).
    for (auto& [fit, frames_in] : trocar_references(hands, o.fulcrum_tolerance, o.trocar_reference_frames)) {
      const int dof = fit.dof;
      const auto es = symmetric_eigen(Matrix3<double>(fit.covariance.topLeftCorner<3, 3>()));
      if (fl->reference_frames == 0 || frames_in < fl->reference_frames) fl->reference_frames = frames_in;
      fl->reference_point_sigma = std::max(fl->reference_point_sigma, std::sqrt(std::max(0.0, es.values[2])));
      p.trocar_references.push_back({std::move(fit), 3 * (dof > 2 ? std::sqrt(double(dof) / (dof - 2)) : 2.0)});
    }
    p.trocar_tolerance = o.trocar_tolerance;
  }
  if (fl && p.trocar_references.empty())
    p.step.rotation_deg = std::min(p.step.rotation_deg, trocar_turn_cap(*fl, o.trocar_tolerance) / deg);
  if (fl) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const auto& f : p.used) {
      const double depth = (fl->point - f.base_T_hand * fl->line_point).dot(f.base_T_hand.q.rotate(fl->line_direction));
      lo = std::min(lo, depth);
      hi = std::max(hi, depth);
    }
    p.depth_lo = lo;
    p.depth_hi = hi;
    p.insertion_range = 0.5 * (hi - lo);
    // With the bound on the offset the depth may go as far as the view allows.
    if (!p.trocar_references.empty()) p.insertion_range = std::max(p.insertion_range, 0.15 * p.typical_distance);
  }

  p.fulcrum = fl;
  NextPose out;
  out.current = r;
  out.fulcrum = fl;
  out.step_limit = p.step;
  out.current_frame = frames.back().index;

  // Sample, score, refine the best few.
  Random rng(stream_seed(o.seed, 17));
  std::vector<Candidate> pool;
  const double max_angle = p.step.rotation_deg * deg;
  const double shift = fl ? p.insertion_range : 0.2 * p.step.translation;
  const long attempts = 30L * o.candidates;
  for (long a = 0; a < attempts && static_cast<int>(pool.size()) < o.candidates; ++a) {
    const Pose& from = p.used[static_cast<std::size_t>(rng.uniform() * double(p.used.size()))].base_T_hand;
    if (auto c = sample(p, rng, from, max_angle, shift)) pool.push_back(*c);
    if (o.random && !pool.empty()) break;
  }
  if (pool.empty()) {
    NextPose g =
        generic(frames, setup, o, "no candidate pose keeps the target in view within the step limit", fl, unit);
    g.current = r;
    return g;
  }
  if (!o.random) {
    for (auto& c : pool) c.score = score_of(p, c.H);
    std::sort(pool.begin(), pool.end(), [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
    const std::size_t seeds = std::min<std::size_t>(pool.size(), 8);
    for (std::size_t s = 0; s < seeds; ++s) {
      Candidate best = pool[s];
      double angle = max_angle / 4, sh = shift / 4;
      for (int round = 0; round < 60; ++round) {
        if (auto c = sample(p, rng, best.H, angle, sh)) {
          c->score = score_of(p, c->H);
          if (c->score < best.score) {
            best = *c;
            continue;
          }
        }
        if (round % 15 == 14) {
          angle /= 2;
          sh /= 2;
        }
      }
      pool.push_back(best);
    }
    std::sort(pool.begin(), pool.end(), [](const Candidate& a, const Candidate& b) { return a.score < b.score; });
    // Of the candidates within 2 % of the best score, the one closest to where the robot is now
    // goes first: as good, and less to travel.
    const Pose& here = frames.back().base_T_hand;
    const auto travel = [&](const Candidate& c) {
      return angle_between(here.q, c.H.q) / (p.step.rotation_deg * deg) + (here.t - c.H.t).norm() / p.step.translation;
    };
    const auto end =
        std::find_if(pool.begin(), pool.end(), [&](const Candidate& c) { return c.score > pool.front().score * 1.02; });
    std::stable_sort(pool.begin(), end, [&](const Candidate& a, const Candidate& b) { return travel(a) < travel(b); });
  } else {
    pool[0].score = score_of(p, pool[0].H);
  }

  // The best distinct, reachable candidates.
  const Observation& now = frames.back();
  const Pose now_view = now.camera_T_target ? *now.camera_T_target : predicted_view(p, now.base_T_hand);
  const double sigma_r = r->uncertainty->rotation_deg, sigma_t = r->uncertainty->translation;
  for (const auto& c : pool) {
    if (out.suggestions.size() > o.alternatives) break;
    bool distinct = true;
    for (const auto& s : out.suggestions)
      if (angle_between(s.base_T_hand.q, c.H.q) < 5 * deg &&
          (s.base_T_hand.t - c.H.t).norm() < 0.05 * p.step.translation)
        distinct = false;
    if (!distinct) continue;
    if (o.reachable && !o.reachable(c.H)) continue;
    PoseSuggestion sug;
    sug.base_T_hand = c.H;
    sug.base_T_hand.q = sug.base_T_hand.q.canonical();
    sug.camera_T_target = predicted_view(p, c.H);
    const Spread after = spread_with(p, frame_information(p, c.H, false));
    CalibrationResult::Uncertainty pred;
    pred.rotation_deg = sigma_r * std::sqrt(after.rr / p.old_rr);
    pred.translation = sigma_t * std::sqrt(after.tt / p.old_tt);
    pred.translation_xyz = r->uncertainty->translation_xyz * std::sqrt(after.tt / p.old_tt);
    sug.predicted = pred;
    // At the working points: the calibration's covariance there, shrunk as the model's.
    for (std::size_t k = 0; k < r->point_uncertainty.size() && k < after.point_variance.size(); ++k) {
      const double shrink = p.old_point_variance[k] > 0 ? after.point_variance[k] / p.old_point_variance[k] : 1.0;
      const PointUncertainty& now_at = r->point_uncertainty[k];
      PointUncertainty at = now_at;
      at.covariance = now_at.covariance * shrink;
      at.sigma = now_at.sigma * std::sqrt(shrink);
      at.sigma_xyz = now_at.sigma_xyz * std::sqrt(shrink);
      sug.predicted_points.push_back(at);
    }
    const Pose B = now_view * sug.camera_T_target.inverse();  // camera motion, as hec.motion's B
    const auto aa = B.q.canonical().to_axis_angle();
    sug.camera_rotation_axis = aa.axis;
    sug.from_frame = p.used[static_cast<std::size_t>(c.nearest)].index;
    sug.step_rotation_deg = angle_between(now.base_T_hand.q, c.H.q) / deg;
    sug.step_translation = (now.base_T_hand.t - c.H.t).norm();
    sug.instruction = instruction_for(&p, fl, now.base_T_hand, c.H, now.index, unit, setup);
    sug.score = c.score;
    out.suggestions.push_back(sug);
  }
  if (out.suggestions.empty()) {
    NextPose g = generic(frames, setup, o, "no sampled pose is reachable", fl, unit);
    g.current = r;
    return g;
  }
  return out;
}

}  // namespace hec
