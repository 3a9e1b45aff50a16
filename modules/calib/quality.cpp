// Implementation of hec.quality: the verdict, its findings and the noise split.
module;
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <vector>
module hec.quality;

import hec.linalg;
import hec.model;

import hec.check;

namespace hec {
namespace {

/// Fewer frames than this leave the uncertainty itself poorly known (6n - 12 residual degrees
/// of freedom).
constexpr std::size_t min_frames = 6;
/// More than this share of the frames rejected as pose spikes points at the robot's readings.
constexpr double max_spike_share = 0.2;
/// A sensor "dominates" the rotation noise beyond this share.
constexpr double dominant_share = 0.75;
/// Below this median rotation angle of the motions the translation is poorly conditioned
/// (it is determined through (R_A - I), whose size is 2 sin(angle / 2)).
constexpr double small_rotation_deg = 25;

/// Two significant digits for uncertainties and tolerances.
std::string sig(double v) { return significant(v, 2); }
/// Up to three for positions: "200", "12.5".
std::string sig3(double v) { return significant(v, 3); }

/// Eigenvector of the largest eigenvalue and that eigenvalue.
std::pair<Vector3<double>, double> largest(const Matrix3<double>& m) {
  const auto es = symmetric_eigen(Matrix3<double>((m + m.transpose()) * 0.5));
  return {es.vectors.col(2), std::max(0.0, es.values[2])};
}

std::string parent_frame(Setup s) { return s == Setup::eye_in_hand ? "hand" : "base"; }
std::string x_label(Setup s) { return s == Setup::eye_in_hand ? "hand_T_camera" : "base_T_camera"; }

/// Frames needed for `sigma` to shrink to tolerance / 3 with frames like these (sigma ~ 1/sqrt(n)),
/// as a double: far beyond any count when the tolerance is far below the uncertainty.
double frames_needed(std::size_t n, double three_sigma, double tolerance) {
  const double r = three_sigma / tolerance;
  return std::ceil(double(n) * r * r);
}

}  // namespace

std::string significant(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  std::string s = buf;
  if (s.find('e') != std::string::npos) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
    s = buf;
  }
  return s;
}

std::string p_value_text(double p) {
  if (p >= 0.001) return significant(p, 2);
  if (p < 1e-16) return "0";  // (beyond what double precision resolves near 1)
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1e", p);
  return buf;
}

std::string describe_point(const Vector3<double>& p, const std::string& unit) {
  if (p.x() == 0 && p.y() == 0 && p.z() > 0) return sig3(p.z()) + unit + " in front of the camera";
  return "(" + sig3(p.x()) + ", " + sig3(p.y()) + ", " + sig3(p.z()) + ")" + unit + " in the camera frame";
}

std::string describe_direction(const Vector3<double>& v_in) {
  Vector3<double> v = v_in.normalized();
  const double m = v.cwiseAbs().maxCoeff();
  std::string axes;
  for (int k = 0; k < 3; ++k)
    if (std::abs(v[k]) >= 0.5 * m) axes += std::string(v[k] >= 0 ? "+" : "-") + "xyz"[k];
  return "(" + fixed_number(v.x(), 2) + ", " + fixed_number(v.y(), 2) + ", " + fixed_number(v.z(), 2) + "), about " +
         axes;
}

std::vector<std::string> QualityReport::reasons() const {
  std::vector<std::string> out;
  for (const auto& f : findings)
    if (f.alarming) out.push_back(f.text);
  return out;
}

std::vector<std::string> QualityReport::notes() const {
  std::vector<std::string> out;
  for (const auto& f : findings)
    if (!f.alarming) out.push_back(f.text);
  return out;
}

AxesSpread spread_of_axes(std::span<const Vector3<double>> axes) {
  AxesSpread out;
  if (axes.empty()) return out;
  Matrix3<double> scatter = Matrix3<double>::Zero();
  for (const auto& a : axes) scatter += a * a.transpose();
  const auto es = symmetric_eigen(scatter);
  out.principal = es.vectors.col(2);
  out.least = es.vectors.col(0);
  std::vector<double> off;
  off.reserve(axes.size());
  for (const auto& a : axes) off.push_back(std::acos(std::clamp(std::abs(a.dot(out.principal)), 0.0, 1.0)) / deg);
  std::sort(off.begin(), off.end());
  out.spread_deg = off[std::min(off.size() - 1, static_cast<std::size_t>(0.95 * double(off.size())))];
  return out;
}

QualityFinding quality_finding(const InputFinding& f) {
  QualityFinding q{f.code, f.text, f.alarming, std::nullopt, f.other_fixes, f.factor, f.shift, f.summary};
  if (!f.fix.empty()) q.fix = f.fix;
  return q;
}

QualityReport assess_quality(const QualityInputs& in) {
  QualityReport q;
  q.tolerance = in.tolerance;
  q.frames_used = in.frames_used;
  q.frames_rejected = in.frames_rejected.size();
  q.noise = in.noise;
  const std::string frame = parent_frame(in.setup);
  const std::string unit = in.tolerance.length_unit.empty() ? "" : " " + in.tolerance.length_unit;
  const std::string X = x_label(in.setup);
  auto add = [&](std::string code, std::string text, bool alarming) {
    QualityFinding f;
    f.code = std::move(code);
    f.text = std::move(text);
    f.alarming = alarming;
    q.findings.push_back(std::move(f));
  };

  // Spread of the camera rotation axes (as lines) around their principal axis.
  if (!in.camera_axes.empty()) {
    const AxesSpread spread = spread_of_axes(in.camera_axes);
    q.principal_camera_axis = spread.principal;
    q.missing_rotation_axis = in.X_rotation.rotate(spread.least).normalized();
    q.axis_spread_deg = spread.spread_deg;
    std::vector<double> angles(in.camera_angles);
    std::sort(angles.begin(), angles.end());
    if (!angles.empty()) q.median_rotation_deg = angles[angles.size() / 2] / deg;
  }
  const Vector3<double> principal_parent = in.X_rotation.rotate(q.principal_camera_axis).normalized();

  if (in.X_covariance) {
    const auto& C = *in.X_covariance;
    const auto [rv, rl] = largest(C.topLeftCorner<3, 3>());
    const auto [tv, tl] = largest(C.bottomRightCorner<3, 3>());
    q.least_determined = LeastDetermined{rv, std::sqrt(rl) / deg, tv, std::sqrt(tl)};
    q.rotation_3sigma_deg = 3 * std::sqrt(std::max(0.0, C.topLeftCorner<3, 3>().trace())) / deg;
    q.translation_3sigma = 3 * std::sqrt(std::max(0.0, C.bottomRightCorner<3, 3>().trace()));
  }

  if (in.frames_used < min_frames)
    add("too_few_frames",
        "only " + std::to_string(in.frames_used) +
            " frames were used: with so few, even the uncertainty is poorly known; "
            "record at least " +
            std::to_string(min_frames) + " (10 to 20 is typical)",
        true);

  if (!in.camera_axes.empty() && q.axis_spread_deg < min_axis_spread_deg)
    add("parallel_axes",
        "the camera rotation axes span only " + fixed_number(q.axis_spread_deg, 1) +
            " degrees: they all lie near the " + frame + "'s axis " + describe_direction(principal_parent) +
            ", so the rotation about it and the translation along it "
            "are poorly determined; record motions that rotate about a perpendicular axis, e.g. the " +
            frame + "'s " + describe_direction(q.missing_rotation_axis) + ", by 30 degrees or more",
        true);

  if (in.condition_number > high_condition_number)
    add("ill_conditioned",
        "the linear solve is ill-conditioned: condition number " + fixed_number(in.condition_number, 0) + " (above " +
            fixed_number(high_condition_number, 0) +
            "; motions with well-spread rotation axes give 1 to 6), so its estimate is sensitive to noise "
            "and the refined result's uncertainty is what counts; rotations about more directions lower it",
        false);

  // More frames of the same kind help only when the motions are well spread and the gap is small.
  const bool parallel = std::any_of(q.findings.begin(), q.findings.end(),
                                    [](const QualityFinding& f) { return f.code == "parallel_axes"; });
  auto more_frames = [&](double three_sigma, double tolerance) -> std::string {
    const double n = frames_needed(in.frames_used, three_sigma, tolerance);
    if (parallel || !(n <= 4.0 * double(std::max<std::size_t>(in.frames_used, 1)))) return "";
    return ", or record more frames (about " + std::to_string(static_cast<std::size_t>(n)) +
           " like these in all would do)";
  };
  const bool rotation_fails = q.rotation_3sigma_deg && *q.rotation_3sigma_deg > in.tolerance.rotation_deg;
  const bool at_points = in.tolerance.at_point && !in.points.empty();
  const bool translation_fails = !at_points && q.translation_3sigma && *q.translation_3sigma > in.tolerance.translation;
  if (!in.X_covariance) {
    add("no_uncertainty",
        "no uncertainty could be computed (refinement off, or too few frames for the joint refinement): "
        "the verdict needs it",
        true);
  } else {
    const auto& ld = *q.least_determined;
    if (rotation_fails)
      add("rotation_uncertain",
          "the rotation of " + X + " is uncertain by " + sig(*q.rotation_3sigma_deg) +
              " deg (3 sigma), above the tolerance of " + sig(in.tolerance.rotation_deg) +
              " deg; it is least determined about the " + frame + "'s axis " + describe_direction(ld.rotation_axis) +
              " (1 sigma " + sig(ld.rotation_deg) + " deg): add motions that rotate about axes perpendicular to it" +
              more_frames(*q.rotation_3sigma_deg, in.tolerance.rotation_deg),
          true);
    if (translation_fails) {
      std::string text = "the translation of " + X + " is uncertain by " + sig(*q.translation_3sigma) + unit +
                         " (3 sigma), above the tolerance of " + sig(in.tolerance.translation) + unit +
                         "; it is least determined along the " + frame + "'s direction " +
                         describe_direction(ld.translation_direction) + " (1 sigma " + sig(ld.translation) + unit +
                         "): add rotations about axes perpendicular to it";
      if (q.median_rotation_deg > 0 && q.median_rotation_deg < small_rotation_deg)
        text += " and larger rotations (the motions used rotate by " + fixed_number(q.median_rotation_deg, 0) +
                " degrees in the median; 30 to 90 is better)";
      text += more_frames(*q.translation_3sigma, in.tolerance.translation);
      add("translation_uncertain", std::move(text), true);
    }
  }

  // The accuracy where the instrument works: a note, or with a tolerance stated there the
  // condition in place of the translation's.
  for (const auto& p : in.points) {
    const bool fails = at_points && 3 * p.sigma > *in.tolerance.at_point;
    std::string text = "at the working point " + describe_point(p.point, unit) + ": " + sig(p.sigma) + unit +
                       " (1 sigma; per camera axis " + sig(p.sigma_xyz.x()) + ", " + sig(p.sigma_xyz.y()) + ", " +
                       sig(p.sigma_xyz.z()) + ")";
    if (fails)
      text += ", 3 sigma " + sig(3 * p.sigma) + unit + " above the tolerance of " + sig(*in.tolerance.at_point) + unit +
              " there: add motions that rotate the camera about other axes, and larger rotations" +
              more_frames(3 * p.sigma, *in.tolerance.at_point);
    add(fails ? "point_uncertain" : "point_accuracy", std::move(text), fails);
  }

  if (in.prior) {
    const auto& p = *in.prior;
    const std::string apart = sig(p.translation) + unit + " and " + sig(p.rotation_deg) + " deg";
    if (p.used)
      add("prior_used",
          "the stored " + X + " entered as a prior: the frames' own estimate lies " + apart +
              " from it, within its spread (p = " + p_value_text(p.p_value) + ")",
          false);
    else
      add("prior_inconsistent",
          "the frames contradict the prior: their own " + X + " lies " + apart +
              " from it (p = " + p_value_text(p.p_value) +
              "), more than its covariance and the re-mount's spread allow; the result is the frames' own, "
              "without the prior",
          false);
  }

  if (!in.frames_rejected.empty()) {
    const std::size_t n = in.frames_used + in.frames_rejected.size();
    std::string list;
    for (std::size_t i = 0; i < in.frames_rejected.size() && i < 12; ++i)
      list += (i ? ", " : "") + std::to_string(in.frames_rejected[i]);
    if (in.frames_rejected.size() > 12) list += ", ...";
    const bool many = double(in.frames_rejected.size()) > max_spike_share * double(n);
    add("pose_spikes",
        std::to_string(in.frames_rejected.size()) + " of " + std::to_string(n) +
            " frames were rejected as pose spikes (" + list + ")" +
            (many ? ": that many points at the robot's pose readings; record at rest, not while the robot changes "
                    "direction, "
                    "and check the time stamps of robot and camera"
                  : "; the result rests on the others"),
        many);
  }

  if (in.noise) {
    const auto& ns = *in.noise;
    const bool fails =
        rotation_fails || translation_fails ||
        std::any_of(q.findings.begin(), q.findings.end(), [](const auto& f) { return f.code == "point_uncertain"; });
    if (ns.camera_share >= dominant_share)
      add("camera_noise",
          "the frame residuals point at the camera: " + fixed_number(100 * ns.camera_share, 0) +
              " % of the rotation noise fits errors of the camera poses rather than of the robot poses" +
              (fails ? "; a larger or closer target, sharper images or recalibrated intrinsics reduce it" : ""),
          fails);
    else if (ns.robot_share >= dominant_share)
      add("robot_noise",
          "the frame residuals point at the robot: " + fixed_number(100 * ns.robot_share, 0) +
              " % of the rotation noise fits errors of the robot poses rather than of the camera poses" +
              (fails ? "; record at rest and check the robot's kinematic calibration" : ""),
          fails);
  }

  // The input doctor first. A misread session's motions are not what the robot did: advice on
  // them (axes, uncertainty, spikes, noise) would send the user back to the robot for nothing.
  std::vector<QualityFinding> input;
  for (const auto& f : in.input_findings) input.push_back(quality_finding(f));
  const bool misread = std::any_of(input.begin(), input.end(), [](const auto& f) { return f.alarming; });
  if (misread) {
    q.findings = std::move(input);
    add("motions_not_judged",
        "the motions, the uncertainty and the spikes are not judged until the input is fixed: they describe the "
        "session as misread",
        false);
  } else {
    input.insert(input.end(), q.findings.begin(), q.findings.end());
    q.findings = std::move(input);
  }
  const bool alarming = std::any_of(q.findings.begin(), q.findings.end(), [](const auto& f) { return f.alarming; });
  q.verdict = alarming ? Verdict::weak : Verdict::good;
  return q;
}

std::optional<NoiseSplit> noise_split(std::span<const Observation> frames, const Pose& X, const Pose& Y, Setup setup,
                                      double rotation_scale, double translation_scale) {
  if (frames.size() < 10) return std::nullopt;
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  const double lever = rotation_scale / translation_scale;  // weighted units: rotation / s_r, translation / s_t
  Mat6 D_rot = Mat6::Zero(), D_trans = Mat6::Zero();
  D_rot.topLeftCorner<3, 3>().setIdentity();
  D_trans.bottomRightCorner<3, 3>().setIdentity();
  auto dot = [](const Mat6& a, const Mat6& b) { return (a.array() * b.array()).sum(); };
  Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double ss = 0;
  for (const auto& f : frames) {
    const Pose C = *f.camera_T_target;
    const Pose e = C.inverse() * predicted_camera_T_target(f.base_T_hand, X, Y, setup);
    Eigen::Matrix<double, 6, 1> r;
    r << e.q.to_rotation_vector() / rotation_scale, e.t / translation_scale;
    const Mat6 S = r * r.transpose();
    // Robot noise at the hand, seen in the target frame: Ad(target_T_hand).
    const Pose target_T_hand = setup == Setup::eye_in_hand ? C.inverse() * X.inverse() : Y.inverse();
    const Matrix3<double> R = target_T_hand.rotation_matrix();
    const Matrix3<double> px = cross_matrix(target_T_hand.t);
    Eigen::Matrix<double, 6, 3> A;  // rotation noise column block of the weighted adjoint
    A.topRows<3>() = R;
    A.bottomRows<3>() = px * R * lever;
    const Mat6 M_robot_rot = A * A.transpose();
    const std::array<const Mat6*, 3> B{&D_rot, &M_robot_rot, &D_trans};
    for (int i = 0; i < 3; ++i) {
      b[i] += dot(*B[i], S);
      for (int j = 0; j < 3; ++j) G(i, j) += dot(*B[i], *B[j]);
    }
    ss += dot(S, S);
  }
  // Can the camera and robot rotation columns be told apart? (normalised Gram matrix)
  const Eigen::Vector3d d = G.diagonal().cwiseSqrt();
  if (!(d.minCoeff() > 0)) return std::nullopt;
  const Eigen::Matrix3d corr = d.cwiseInverse().asDiagonal() * G * d.cwiseInverse().asDiagonal();
  if (corr(0, 1) > 0.95) return std::nullopt;
  // Non-negative least squares over the 7 active sets (3 unknowns).
  double best = ss + 1;
  Eigen::Vector3d theta = Eigen::Vector3d::Zero();
  for (int mask = 1; mask < 8; ++mask) {
    std::vector<int> idx;
    for (int i = 0; i < 3; ++i)
      if (mask & (1 << i)) idx.push_back(i);
    const auto k = static_cast<Eigen::Index>(idx.size());
    Eigen::MatrixXd g(k, k);
    Eigen::VectorXd bb(k);
    for (Eigen::Index i = 0; i < k; ++i) {
      bb[i] = b[idx[std::size_t(i)]];
      for (Eigen::Index j = 0; j < k; ++j) g(i, j) = G(idx[std::size_t(i)], idx[std::size_t(j)]);
    }
    const Eigen::VectorXd x = g.ldlt().solve(bb);
    if (!x.allFinite() || x.minCoeff() < 0) continue;
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < k; ++i) t[idx[std::size_t(i)]] = x[i];
    const double obj = ss - 2 * t.dot(b) + t.dot(G * t);
    if (obj < best) {
      best = obj;
      theta = t;
    }
  }
  const double rot = theta[0] + theta[1];
  if (!(rot > 0)) return std::nullopt;
  return NoiseSplit{theta[0] / rot, theta[1] / rot};
}

}  // namespace hec
