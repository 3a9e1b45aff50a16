// Implementation of hec.diagnose: readings of the data, their fit to the invariants of A X = X B,
// and the findings.
module;
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>
module hec.diagnose;

import hec.linalg;
import hec.stats;
import hec.check;

namespace hec {

// ---- Corrections ----

namespace {

Quat fixed_rotation(const Quat& q, const std::optional<RotationFix>& fix, const RotationConvention& read) {
  if (!fix) return q;
  if (fix->kind == RotationFix::Kind::inverse) return q.conjugate();
  return reread_rotation(q, read, fix->as);
}

/// A pose with its rotation corrected as the file wrote it: when the session holds the file's
/// pose inverted, inverted back first and again after.
Pose fixed_side(const Pose& p, const std::optional<RotationFix>& fix, const RotationConvention& read,
                bool file_inverted) {
  if (!fix) return p;
  Pose file = file_inverted ? p.inverse() : p;
  file.q = fixed_rotation(file.q, fix, read);
  return file_inverted ? file.inverse() : file;
}

}  // namespace

Pose corrected_robot_pose(const Pose& p, const InputCorrection& c, const ReadConventions& read) {
  Pose out = fixed_side(p, c.robot_rotation, read.robot, read.robot_inverted);
  if (c.invert_robot) out = out.inverse();
  return out.scaled(c.robot_length_scale);
}

Pose corrected_camera_pose(const Pose& p, const InputCorrection& c, const ReadConventions& read) {
  Pose out = fixed_side(p, c.camera_rotation, read.camera, read.camera_inverted);
  if (c.invert_camera) out = out.inverse();
  return out.scaled(c.camera_length_scale);
}

std::vector<Observation> apply_correction(std::span<const Observation> frames, const InputCorrection& c,
                                          const ReadConventions& read) {
  std::vector<Observation> out;
  out.reserve(frames.size());
  const auto n = static_cast<std::ptrdiff_t>(frames.size());
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    Observation o{frames[std::size_t(i)].index, corrected_robot_pose(frames[std::size_t(i)].base_T_hand, c, read),
                  std::nullopt};
    const std::ptrdiff_t j = i + c.camera_shift;
    if (j >= 0 && j < n && frames[std::size_t(j)].camera_T_target)
      o.camera_T_target = corrected_camera_pose(*frames[std::size_t(j)].camera_T_target, c, read);
    out.push_back(o);
  }
  return out;
}

bool InputDiagnosis::alarming() const {
  return std::any_of(findings.begin(), findings.end(), [](const InputFinding& f) { return f.alarming; });
}

const InputFinding* InputDiagnosis::most_likely_cause() const {
  for (const auto& f : findings)
    if (f.alarming) return &f;
  return nullptr;
}

namespace {

// ---- Thresholds ----

/// Motions turning less than this (on both sides) carry no axis; above max_motion_angle the
/// quaternion's sign, and so the axis's, is ill-defined.
constexpr double min_motion_angle = 5 * deg, max_motion_angle = 170 * deg;
/// Frames sampled from a long session (evenly in file order): the invariants need no more.
constexpr std::size_t max_sampled_frames = 100;
/// Motion partners per frame when not all pairs are taken.
constexpr std::size_t all_pairs_below = 28;
/// The screening of many readings uses at most this many motions; the best few are then
/// evaluated on all.
constexpr std::size_t screening_motions = 240;
constexpr std::size_t finalists = 6;
/// The session as given "fits" when its residuals are within what real robots and cameras give
/// (rotation residuals of 0.05-0.5 deg, translation residuals of 0.2-2 % of the motions' size on
/// the shipped real sets); a mistaken convention gives tens of degrees and tens of per cent.
constexpr double fit_rotation_deg = 2.5, fit_translation = 0.08;
/// A reading must fit this many times better than the session as given to be a finding, and
/// another one within this factor of it is a reading the data cannot tell from it.
constexpr double finding_ratio = 4, ambiguity_ratio = 1.6;
/// Floors of the score's normalisers: residuals below these are noise-free data.
constexpr double rotation_floor_deg = 0.05, translation_floor = 0.004;
/// Length factors: a mismatch beyond 5 % is alarming, 1 to 5 % a note, both only when significant.
constexpr double alarming_scale = 0.05, noted_scale = 0.01, scale_significance = 4;
/// A factor within 25 % of a unit ratio is that ratio (unit_ratio_near).
constexpr double unit_snap = 1.25;
/// A length factor needs this many frames (its jackknife sigma is meaningless over fewer).
constexpr std::size_t min_scale_frames = 8;
/// Fewer motions than this (or frames) leave too little to tell readings apart.
constexpr std::size_t min_checked_motions = 6, min_checked_frames = 4;

// ---- Readings ----

/// A motion between two sampled frames (indices into the sample).
struct PairIndex {
  std::uint32_t a, b;
};

/// What one reading's motions give, for the statistics.
struct MotionData {
  std::uint32_t a, b;
  Quat qa, qb;  // canonical
  Vector3<double> ta, tb;
  Matrix3<double> Ra;
  double angle_a, angle_b;
};

struct Evaluated {
  ReadingFit fit;
  Setup setup = Setup::eye_in_hand;  ///< the setup the reading was fitted in
  double in_front_inverted = 0;      ///< share of frames with the target in front after inverting the camera poses
  /// Median angle between the optical axis and the direction to the target's origin, with the
  /// camera poses as this reading has them and inverted (degrees): a camera keeps its target
  /// near the image centre, while the target is seen from many directions.
  double off_axis_deg = 0, off_axis_inverted_deg = 0;
  bool valid = false;  ///< enough motions to say anything
};

/// Median of per-frame medians: robust to pose spikes (a spike frame spoils all its motions, but
/// only its own per-frame median) up to almost half of the frames.
double frame_median(const std::vector<MotionData>& ms, const std::vector<double>& values, std::size_t frame_count,
                    std::vector<std::vector<double>>& scratch) {
  scratch.assign(frame_count, {});
  for (std::size_t j = 0; j < ms.size(); ++j) {
    scratch[ms[j].a].push_back(values[j]);
    scratch[ms[j].b].push_back(values[j]);
  }
  std::vector<double> per_frame;
  for (auto& v : scratch)
    if (!v.empty()) per_frame.push_back(median(std::move(v)));
  return median(std::move(per_frame));
}

/// The best rotation q with a q = q b over the motions (Daniilidis 1999 eq. 28's rotation part, as
/// the smallest eigenvector of sum (L(a) - R(b))^T (L(a) - R(b))), weighted.
Quat fit_rotation(const std::vector<MotionData>& ms, const std::vector<double>& w) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (std::size_t j = 0; j < ms.size(); ++j) {
    if (w[j] == 0) continue;
    const Eigen::Matrix4d D = left_matrix(ms[j].qa) - right_matrix(ms[j].qb);
    M += D.transpose() * D * w[j];
  }
  const auto es = symmetric_eigen(M);
  const Eigen::Vector4d v = es.vectors.col(0);
  const Quat q{v[0], v[1], v[2], v[3]};
  return q.norm() > 0 ? q.normalized() : Quat::identity();
}

/// Weights of the inliers: residuals within 3 medians.
void inlier_weights(const std::vector<double>& r, std::vector<double>& w) {
  const double cut = 3 * median(r);
  w.resize(r.size());
  for (std::size_t j = 0; j < r.size(); ++j) w[j] = r[j] <= cut || cut == 0 ? 1.0 : 0.0;
}

/// One motion's part of the translation equation alpha a + J w = beta b, with a = t_A, J = R_A - I,
/// b = R_X t_B (scaled by `balance`).
struct TranslationRows {
  Matrix3<double> J;
  Vector3<double> a, b;
};

TranslationRows translation_rows(const MotionData& m, const Matrix3<double>& RX, double balance) {
  return {m.Ra - Matrix3<double>::Identity(), m.ta, RX * m.tb * balance};
}

/// The solution of the translation equation: alpha^2 + beta^2 = 1, alpha >= 0.
struct TranslationFit {
  double alpha = 1, beta = 1;
  Vector3<double> w = Vector3<double>::Zero();
  bool ok = false;
  double residual(const TranslationRows& r) const { return (r.a * alpha + r.J * w - r.b * beta).norm(); }
};

/// The sums behind a symmetric (total) least-squares fit of alpha a + J w = beta b over motions:
/// for a given (alpha, beta) the best w is -N^-1 (alpha p_a - beta p_b), and the cost left is
/// v^T S v in v = (alpha, beta), whose smallest eigenvector is the fit (the two sides' lengths
/// carry noise alike, so neither is regressed on the other, which would shrink the factor).
struct TranslationSums {
  Matrix3<double> N = Matrix3<double>::Zero();
  Vector3<double> pa = Vector3<double>::Zero(), pb = Vector3<double>::Zero();
  double saa = 0, sab = 0, sbb = 0;

  void add(const TranslationRows& r) {
    N += r.J.transpose() * r.J;
    pa += r.J.transpose() * r.a;
    pb += r.J.transpose() * r.b;
    saa += r.a.squaredNorm();
    sab += r.a.dot(r.b);
    sbb += r.b.squaredNorm();
  }
  bool empty() const { return saa == 0 && sbb == 0; }
  TranslationSums operator-(const TranslationSums& o) const {
    return {N - o.N, pa - o.pa, pb - o.pb, saa - o.saa, sab - o.sab, sbb - o.sbb};
  }
  TranslationFit solve() const {
    TranslationFit f;
    // (A small ridge: with all rotation axes parallel, t_X along them is not determined.)
    const Matrix3<double> Nr = N + Matrix3<double>::Identity() * (1e-12 * N.trace() + 1e-300);
    const Eigen::LDLT<Matrix3<double>> ldlt(Nr);
    const Vector3<double> na = ldlt.solve(pa), nb = ldlt.solve(pb);
    Eigen::Matrix2d S;
    S(0, 0) = saa - pa.dot(na);
    S(1, 1) = sbb - pb.dot(nb);
    S(0, 1) = S(1, 0) = -(sab - pa.dot(nb));
    if (!S.allFinite()) return f;
    const auto es = symmetric_eigen(Eigen::Matrix<double, 2, 2>(S));
    Eigen::Vector2d v = es.vectors.col(0);
    if (v[0] < 0) v = -v;
    f.alpha = v[0];
    f.beta = v[1];
    f.w = -(na * f.alpha - nb * f.beta);
    f.ok = es.ok && f.w.allFinite() && f.alpha > 0 && f.beta > 0;
    return f;
  }
};

/// Evaluates one reading: the frames with the correction applied, fitted in `setup`.
Evaluated evaluate(std::span<const Observation> frames, std::span<const std::size_t> positions,
                   std::span<const PairIndex> pairs, Setup setup, const InputCorrection& correction,
                   const ReadConventions& read) {
  Evaluated e;
  e.fit.correction = correction;
  e.setup = setup;
  const std::size_t m = positions.size();
  // The sampled frames as this reading sees them.
  std::vector<std::optional<Pose>> H(m), C(m), H_inv(m), C_inv(m);
  std::size_t in_front = 0, in_front_inverted = 0, with_camera = 0;
  const auto n = static_cast<std::ptrdiff_t>(frames.size());
  for (std::size_t s = 0; s < m; ++s) {
    const std::ptrdiff_t p = static_cast<std::ptrdiff_t>(positions[s]), q = p + correction.camera_shift;
    if (q < 0 || q >= n || !frames[std::size_t(q)].camera_T_target) continue;
    H[s] = corrected_robot_pose(frames[std::size_t(p)].base_T_hand, correction, read);
    C[s] = corrected_camera_pose(*frames[std::size_t(q)].camera_T_target, correction, read);
    H_inv[s] = H[s]->inverse();
    C_inv[s] = C[s]->inverse();
    ++with_camera;
    in_front += C[s]->t.z() > 0 ? 1 : 0;
    in_front_inverted += C_inv[s]->t.z() > 0 ? 1 : 0;
  }
  e.fit.target_in_front = with_camera ? double(in_front) / double(with_camera) : 0;
  e.in_front_inverted = with_camera ? double(in_front_inverted) / double(with_camera) : 0;
  {
    std::vector<double> given_axis, inverted_axis;
    for (std::size_t s = 0; s < m; ++s) {
      if (!C[s]) continue;
      const auto off_axis = [](const Vector3<double>& t) {
        const double n = t.norm();
        return n > 0 ? std::acos(std::clamp(t.z() / n, -1.0, 1.0)) / deg : 90.0;
      };
      given_axis.push_back(off_axis(C[s]->t));
      inverted_axis.push_back(off_axis(C_inv[s]->t));
    }
    e.off_axis_deg = median(std::move(given_axis));
    e.off_axis_inverted_deg = median(std::move(inverted_axis));
  }

  std::vector<MotionData> ms;
  ms.reserve(pairs.size());
  for (const auto& pr : pairs) {
    if (!H[pr.a] || !H[pr.b]) continue;
    const Pose A = setup == Setup::eye_in_hand ? *H_inv[pr.a] * *H[pr.b] : *H[pr.a] * *H_inv[pr.b];
    const Pose B = *C[pr.a] * *C_inv[pr.b];
    MotionData d{pr.a, pr.b, A.q.canonical(), B.q.canonical(), A.t, B.t, A.q.to_matrix(), A.q.angle(), B.q.angle()};
    const double largest = std::max(d.angle_a, d.angle_b);
    if (largest < min_motion_angle || d.angle_a > max_motion_angle || d.angle_b > max_motion_angle) continue;
    ms.push_back(d);
  }
  e.fit.motions = ms.size();
  if (ms.size() < 2) return e;
  e.valid = true;
  std::vector<std::vector<double>> scratch;

  // Rotation angles: conjugate rotations turn by the same angle (no X needed).
  std::vector<double> dtheta(ms.size());
  for (std::size_t j = 0; j < ms.size(); ++j) dtheta[j] = std::abs(ms[j].angle_a - ms[j].angle_b);
  e.fit.angle_residual_deg = frame_median(ms, dtheta, m, scratch) / deg;

  // One rotation for all axes, refitted twice on the motions within 3 median residuals.
  std::vector<double> w(ms.size(), 1.0), eps(ms.size());
  Quat qx = Quat::identity();
  for (int pass = 0; pass < 3; ++pass) {
    qx = fit_rotation(ms, w);
    for (std::size_t j = 0; j < ms.size(); ++j) eps[j] = angle_between(ms[j].qa * qx, qx * ms[j].qb);
    inlier_weights(eps, w);
  }
  e.fit.rotation_residual_deg = frame_median(ms, eps, m, scratch) / deg;
  const Matrix3<double> RX = qx.to_matrix();

  // Translations: alpha t_A + (R_A - I) w = beta R_X t_B (t_X = w / alpha, the camera's lengths
  // alpha / beta times the robot's), fitted symmetrically in the two sides (TranslationSums), the
  // camera side first brought to the robot side's size so that the fit does not depend on units.
  std::vector<double> a_size(ms.size()), b_size(ms.size());
  for (std::size_t j = 0; j < ms.size(); ++j) {
    a_size[j] = ms[j].ta.norm();
    b_size[j] = ms[j].tb.norm();
  }
  const double balance = median(a_size) > 0 && median(b_size) > 0 ? median(a_size) / median(b_size) : 1.0;
  std::vector<double> tau(ms.size()), wt(ms.size(), 1.0);
  TranslationFit tf;
  TranslationSums total;
  std::vector<TranslationSums> per_frame;
  for (int pass = 0; pass < 3; ++pass) {
    const bool last = pass == 2;
    total = {};
    if (last) per_frame.assign(m, {});
    for (std::size_t j = 0; j < ms.size(); ++j) {
      if (wt[j] == 0) continue;
      const TranslationRows rows = translation_rows(ms[j], RX, balance);
      total.add(rows);
      if (last) {
        per_frame[ms[j].a].add(rows);
        per_frame[ms[j].b].add(rows);
      }
    }
    tf = total.solve();
    for (std::size_t j = 0; j < ms.size(); ++j) tau[j] = tf.residual(translation_rows(ms[j], RX, balance));
    if (!last) inlier_weights(tau, wt);
  }
  std::vector<double> size(ms.size());
  for (std::size_t j = 0; j < ms.size(); ++j) {
    const TranslationRows rows = translation_rows(ms[j], RX, balance);
    size[j] = 0.5 * ((rows.a * tf.alpha).norm() + (rows.b * tf.beta).norm());
  }
  const double typical = std::max(median(size), 1e-300);
  e.fit.translation_residual = tf.ok ? frame_median(ms, tau, m, scratch) / typical : HUGE_VAL;
  // Camera lengths over robot lengths; negative when the two sides disagree in sign (no reading of
  // a real session does).
  e.fit.length_factor = tf.ok ? tf.alpha / (tf.beta * balance) : 0;
  // Jackknife over frames: each frame's motions taken out of the sums in turn.
  std::vector<double> leave_out;
  for (std::size_t k = 0; k < m && tf.ok; ++k) {
    if (per_frame[k].empty()) continue;
    const TranslationFit v = (total - per_frame[k]).solve();
    if (v.ok && v.beta != 0) leave_out.push_back(v.alpha / (v.beta * balance));
  }
  if (leave_out.size() >= 3) {
    double mean = 0;
    for (double v : leave_out) mean += v;
    mean /= double(leave_out.size());
    double ss = 0;
    for (double v : leave_out) ss += (v - mean) * (v - mean);
    const double k = double(leave_out.size());
    e.fit.length_factor_sigma = std::sqrt((k - 1) / k * ss);
  } else {
    e.fit.length_factor_sigma = std::abs(e.fit.length_factor);
  }
  const Vector3<double> tX = tf.ok && tf.alpha != 0 ? Vector3<double>(tf.w / tf.alpha) : Vector3<double>::Zero();
  const double u3 = tf.ok && tf.alpha != 0 ? tf.beta * balance / tf.alpha : 1.0;  // camera lengths to robot lengths
  // X and Y of this reading, in the robot's unit (the camera's translations scaled to it).
  e.fit.X = {qx, tX};
  const double f = std::abs(u3) > 1e-300 ? u3 : 1.0;
  std::vector<double> yx, yy, yz;
  Quat qy = Quat::identity();
  for (std::size_t s = 0; s < m; ++s) {
    if (!C[s]) continue;
    const Pose Cs{C[s]->q, C[s]->t * (1 / f)};
    const Pose Y = (setup == Setup::eye_in_hand ? *H[s] : *H_inv[s]) * e.fit.X * Cs;
    yx.push_back(Y.t.x());
    yy.push_back(Y.t.y());
    yz.push_back(Y.t.z());
    qy = Y.q;
  }
  e.fit.Y = {qy, Vector3<double>(median(yx), median(yy), median(yz))};
  return e;
}

// ---- The readings to test ----

/// The corrections of one side's rotations that the data are tested against.
std::vector<RotationFix> rotation_alternatives(const RotationConvention& read) {
  using Kind = RotationConvention::Kind;
  std::vector<RotationFix> out{{RotationFix::Kind::inverse, {}}};
  if (read.kind == Kind::quat_wxyz) out.push_back({RotationFix::Kind::reread, {Kind::quat_xyzw}});
  if (read.kind == Kind::quat_xyzw) out.push_back({RotationFix::Kind::reread, {Kind::quat_wxyz}});
  if (read.kind == Kind::euler)
    for (const auto& c : euler_conventions(read.degrees))
      if (!(c == read)) out.push_back({RotationFix::Kind::reread, c});
  return out;
}

bool is_quaternion(const RotationConvention& c) {
  return c.kind == RotationConvention::Kind::quat_wxyz || c.kind == RotationConvention::Kind::quat_xyzw;
}

/// Every reading tested after the session as given: one side's rotations corrected (or both
/// sides' quaternion order), each in the setup given and in the other one (which is also what
/// inverted robot or camera poses give), and the camera poses shifted.
std::vector<std::pair<InputCorrection, Setup>> alternatives(Setup setup, const DiagnosisOptions& o) {
  std::vector<InputCorrection> rotation_readings{InputCorrection{}};
  for (const auto& r : rotation_alternatives(o.read.robot)) {
    InputCorrection c;
    c.robot_rotation = r;
    rotation_readings.push_back(c);
  }
  for (const auto& r : rotation_alternatives(o.read.camera)) {
    InputCorrection c;
    c.camera_rotation = r;
    rotation_readings.push_back(c);
  }
  if (is_quaternion(o.read.robot) && is_quaternion(o.read.camera)) {
    InputCorrection c;
    c.robot_rotation = rotation_alternatives(o.read.robot)[1];
    c.camera_rotation = rotation_alternatives(o.read.camera)[1];
    rotation_readings.push_back(c);
  }
  std::vector<std::pair<InputCorrection, Setup>> out;
  for (const auto& c : rotation_readings) {
    if (!c.empty()) out.push_back({c, setup});
    InputCorrection swapped = c;
    swapped.setup = other_setup(setup);
    out.push_back({swapped, other_setup(setup)});
  }
  if (o.test_pairing_shift)
    for (int k = -o.max_shift; k <= o.max_shift; ++k) {
      if (k == 0) continue;
      InputCorrection c;
      c.camera_shift = k;
      out.push_back({c, setup});
    }
  return out;
}

/// The pairs of sampled frames compared: all of them for short sessions, otherwise each frame
/// with partners at spread offsets (near ones for smooth paths, far ones for large rotations).
std::vector<PairIndex> sample_pairs(std::size_t m) {
  std::vector<PairIndex> out;
  if (m < 2) return out;
  if (m <= all_pairs_below) {
    for (std::uint32_t a = 0; a < m; ++a)
      for (std::uint32_t b = a + 1; b < m; ++b) out.push_back({a, b});
    return out;
  }
  std::vector<std::size_t> offsets{1, 2, m / 9, m / 5, m / 3, m / 2, (2 * m) / 3};
  std::sort(offsets.begin(), offsets.end());
  offsets.erase(std::unique(offsets.begin(), offsets.end()), offsets.end());
  for (std::uint32_t a = 0; a < m; ++a)
    for (std::size_t d : offsets)
      if (d > 0 && a + d < m) out.push_back({a, static_cast<std::uint32_t>(a + d)});
  return out;
}

/// Every k-th pair, k chosen so that at most `count` remain.
std::vector<PairIndex> thinned(const std::vector<PairIndex>& pairs, std::size_t count) {
  if (pairs.size() <= count) return pairs;
  std::vector<PairIndex> out;
  const double step = double(pairs.size()) / double(count);
  for (std::size_t k = 0; k < count; ++k) out.push_back(pairs[static_cast<std::size_t>(double(k) * step)]);
  return out;
}

/// Ranks readings by their misfit: rotation and translation residuals, each in units of the
/// smallest one any reading reached (floored: noise-free data), summed.
void score(std::vector<Evaluated>& readings) {
  double r_min = HUGE_VAL, t_min = HUGE_VAL;
  for (const auto& e : readings)
    if (e.valid) {
      r_min = std::min(r_min, e.fit.rotation_residual_deg);
      t_min = std::min(t_min, e.fit.translation_residual);
    }
  r_min = std::max(r_min, rotation_floor_deg);
  t_min = std::max(t_min, translation_floor);
  for (auto& e : readings)
    e.fit.score = e.valid ? e.fit.rotation_residual_deg / r_min + e.fit.translation_residual / t_min : HUGE_VAL;
}

// ---- Words ----

std::string deg_text(double d) { return fixed_number(d, d < 0.095 ? 3 : d < 9.95 ? 1 : 0); }
std::string percent_text(double r) {
  const double p = 100 * r;
  return fixed_number(p, p < 0.95 ? 2 : p < 9.95 ? 1 : 0) + " %";
}
std::string length_text(double v) { return short_number(v); }
/// A length factor or its sigma for people: "1040", "25.4", "0.884", "0.00102".
std::string factor_text(double v) {
  const double a = std::abs(v);
  if (a >= 100) return fixed_number(v, 0);
  if (a >= 10) return fixed_number(v, 1);
  return short_number(v);
}

std::string setup_name(Setup s) { return std::string(to_string(s)); }
std::string x_of(Setup s) { return s == Setup::eye_in_hand ? "hand_T_camera" : "base_T_camera"; }
std::string y_of(Setup s) { return s == Setup::eye_in_hand ? "base_T_target" : "hand_T_target"; }

std::string rotation_fix_text(const RotationFix& f, const RotationConvention& read, const char* side) {
  if (f.kind == RotationFix::Kind::inverse)
    return std::string("each ") + side + " rotation inverted (transposed) with its translation kept";
  if (f.as.kind == RotationConvention::Kind::quat_xyzw && read.kind == RotationConvention::Kind::quat_wxyz)
    return std::string("the ") + side + "'s quaternions read as x y z w";
  if (f.as.kind == RotationConvention::Kind::quat_wxyz && read.kind == RotationConvention::Kind::quat_xyzw)
    return std::string("the ") + side + "'s quaternions read as w x y z";
  return std::string("the ") + side + "'s angles read as " + to_string(f.as) + " instead of " + to_string(read);
}

/// "with the robot poses inverted", "with the robot's quaternions read as x y z w", ...
std::string reading_text(const InputCorrection& c, const ReadConventions& read) {
  std::vector<std::string> parts;
  if (c.robot_rotation) parts.push_back(rotation_fix_text(*c.robot_rotation, read.robot, "robot"));
  if (c.camera_rotation) parts.push_back(rotation_fix_text(*c.camera_rotation, read.camera, "camera"));
  if (c.invert_robot) parts.push_back("the robot poses inverted");
  if (c.invert_camera) parts.push_back("the camera poses inverted");
  if (c.camera_shift)
    parts.push_back("each robot pose paired with the camera pose " + std::to_string(std::abs(c.camera_shift)) +
                    (std::abs(c.camera_shift) == 1 ? " frame " : " frames ") +
                    (c.camera_shift > 0 ? "later" : "earlier"));
  if (c.setup) parts.push_back("the session taken as " + setup_name(*c.setup));
  if (parts.empty()) return "as given";
  std::string s = "with " + parts[0];
  for (std::size_t k = 1; k < parts.size(); ++k) s += (k + 1 == parts.size() ? " and " : ", ") + parts[k];
  return s;
}

/// The fit of a reading in words: "rotation residual 0.31 deg, translations agree to 0.8 %".
std::string fit_text(const ReadingFit& f) {
  return "rotation residual " + deg_text(f.rotation_residual_deg) + " deg, translations agree to " +
         percent_text(f.translation_residual);
}

// ---- Which of the equivalent readings: plausibility ----

/// One concrete correction of the readings that fit the other setup's equation, with what it
/// says about the world.
struct SetupReading {
  InputCorrection fix;
  std::string code;
  double hand_side = 0, base_side = 0;  ///< lengths of the transform at the hand and the one at the base
  double in_front = 0;                  ///< share of frames with the target in front of the camera
  double off_axis_deg = 0;              ///< median angle of the target off the optical axis
  int plausibility = 0;
};

/// Off-axis angles further apart than this break a tie of plausibility.
constexpr double off_axis_margin_deg = 5;

/// +1 when the transform at the hand (hand_T_camera or hand_T_target) is clearly the shorter one,
/// -1 when clearly the longer; +1 when the target is in front of the camera in 90 % of the frames,
/// -1 when in 10 % or fewer.
int plausibility(double hand_side, double base_side, double in_front) {
  int p = 0;
  const double ratio = hand_side / std::max(base_side, 1e-300);
  if (ratio < 0.7) ++p;
  if (ratio > 1.4) --p;
  if (in_front >= 0.9) ++p;
  if (in_front <= 0.1) --p;
  return p;
}

/// The three corrections that make a session fit that fits the other setup's equation: the
/// robot poses inverted, the camera poses inverted (then X and Y trade places), or the other
/// setup; best first by plausibility (ties in that order).
std::vector<SetupReading> setup_readings(const Evaluated& e, Setup given, const InputCorrection& base) {
  const double X = e.fit.X.t.norm(), Y = e.fit.Y.t.norm();
  // The reading was fitted with the other setup: X is at the hand when that setup is eye-in-hand.
  const bool x_at_hand_fitted = e.setup == Setup::eye_in_hand;
  std::vector<SetupReading> out;
  SetupReading robot{base, "robot_poses_inverted"};
  robot.fix.setup.reset();
  robot.fix.invert_robot = true;
  // Inverted robot poses in the given setup: X keeps its meaning, so at the hand iff given is eye-in-hand.
  robot.hand_side = given == Setup::eye_in_hand ? X : Y;
  robot.base_side = given == Setup::eye_in_hand ? Y : X;
  robot.in_front = e.fit.target_in_front;
  robot.off_axis_deg = e.off_axis_deg;
  SetupReading camera{base, "camera_poses_inverted"};
  camera.fix.setup.reset();
  camera.fix.invert_camera = true;
  // Inverted camera poses: X and Y trade places.
  camera.hand_side = given == Setup::eye_in_hand ? Y : X;
  camera.base_side = given == Setup::eye_in_hand ? X : Y;
  camera.in_front = e.in_front_inverted;
  camera.off_axis_deg = e.off_axis_inverted_deg;
  SetupReading other{base, "setup_mismatch"};
  other.fix.setup = e.setup;
  other.hand_side = x_at_hand_fitted ? X : Y;
  other.base_side = x_at_hand_fitted ? Y : X;
  other.in_front = e.fit.target_in_front;
  other.off_axis_deg = e.off_axis_deg;
  for (SetupReading* r : {&robot, &camera, &other}) {
    r->plausibility = plausibility(r->hand_side, r->base_side, r->in_front);
    out.push_back(*r);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const SetupReading& a, const SetupReading& b) { return a.plausibility > b.plausibility; });
  // A tie between readings that take the camera poses as given and inverted: the one that keeps the
  // target nearer the image centre.
  if (out[0].plausibility == out[1].plausibility && out[1].off_axis_deg + off_axis_margin_deg < out[0].off_axis_deg)
    std::swap(out[0], out[1]);
  return out;
}

/// "the robot poses inverted: hand_T_camera 0.061 m, base_T_target 0.39 m, the target in front of
/// the camera in 100 % of the frames".
std::string setup_reading_text(const SetupReading& r, Setup given, const std::string& unit) {
  const Setup s = r.fix.setup.value_or(given);
  const std::string hand = s == Setup::eye_in_hand ? "hand_T_camera" : "hand_T_target";
  const std::string base = s == Setup::eye_in_hand ? "base_T_target" : "base_T_camera";
  const std::string u = unit.empty() ? "" : " " + unit;
  const std::string what = r.code == "robot_poses_inverted"    ? "the robot poses inverted"
                           : r.code == "camera_poses_inverted" ? "the camera poses inverted"
                                                               : "the session " + setup_name(s);
  return what + ": " + hand + " " + length_text(r.hand_side) + u + ", " + base + " " + length_text(r.base_side) + u +
         ", target in front of the camera in " + fixed_number(100 * r.in_front, 0) + " % of the frames and " +
         fixed_number(r.off_axis_deg, 0) + " deg off its optical axis (median)";
}

// ---- Length units ----

struct UnitRatio {
  double factor;
  const char* camera_unit;
  const char* robot_unit;
};
constexpr std::array<UnitRatio, 8> unit_ratios{{{1000, "millimetres", "metres"},
                                                {0.001, "metres", "millimetres"},
                                                {25.4, "millimetres", "inches"},
                                                {1 / 25.4, "inches", "millimetres"},
                                                {10, "millimetres", "centimetres"},
                                                {0.1, "centimetres", "millimetres"},
                                                {100, "centimetres", "metres"},
                                                {0.01, "metres", "centimetres"}}};

/// The unit ratio a factor is: within 25 % of it. Unit ratios lie 2.5 times or more apart, and a
/// mistaken unit far outweighs a coincidence of a scale that large with one.
const UnitRatio* unit_ratio_near(double f) {
  for (const auto& u : unit_ratios)
    if (std::abs(std::log(f / u.factor)) <= std::log(unit_snap)) return &u;
  return nullptr;
}

/// Median distance of the robot's (or camera's) positions from the origin, for the unit test.
double median_position(std::span<const Observation> frames, bool camera) {
  std::vector<double> v;
  for (const auto& f : frames) {
    if (camera && f.camera_T_target) v.push_back(f.camera_T_target->t.norm());
    if (!camera) v.push_back(f.base_T_hand.t.norm());
  }
  return median(std::move(v));
}

/// Positions that a robot or a camera target have, in metres: 2 cm to 5 m.
bool plausible_metres(double d) { return d >= 0.02 && d <= 5; }

/// The length finding on a reading that fits, if its factor is significantly off 1.
std::optional<InputFinding> length_finding(const ReadingFit& f, const InputCorrection& base,
                                           std::span<const Observation> frames, std::size_t frame_count,
                                           const DiagnosisOptions& o) {
  const double k = f.length_factor, sigma = f.length_factor_sigma;
  if (!(k > 0) || !std::isfinite(k) || !(sigma > 0) || !std::isfinite(sigma) || frame_count < min_scale_frames)
    return std::nullopt;
  const double off = std::abs(std::log(k)), z = std::abs(k - 1) / sigma;
  // The jackknife's sigma is itself uncertain over few frames: the bar for an alarm is raised for
  // them; below it, a factor significant at the usual bar is a note.
  const bool strong = z >= scale_significance + 12.0 / double(frame_count);
  const bool weak = z >= scale_significance;
  const bool large = off >= std::log1p(alarming_scale);
  if (!((large && weak) || (off >= std::log1p(noted_scale) && strong))) return std::nullopt;
  InputFinding out;
  out.code = "length_scale_mismatch";
  out.factor = k;
  out.alarming = large && strong;
  const UnitRatio* unit = out.alarming ? unit_ratio_near(k) : nullptr;
  const double applied = unit ? unit->factor : k;
  out.fix = base;
  // Which side to scale: the one whose positions do not fit the session's unit, else the camera
  // (its lengths come from the target's size, the usual culprit).
  bool scale_robot = false;
  if (o.metres_per_unit > 0) {
    const double robot_m = median_position(frames, false) * o.metres_per_unit;
    const double camera_m = median_position(frames, true) * o.metres_per_unit;
    scale_robot = !plausible_metres(robot_m) && plausible_metres(camera_m);
  }
  InputCorrection other = base;
  if (scale_robot) {
    out.fix.robot_length_scale = base.robot_length_scale * applied;
    other.camera_length_scale = base.camera_length_scale / applied;
  } else {
    out.fix.camera_length_scale = base.camera_length_scale / applied;
    other.robot_length_scale = base.robot_length_scale * applied;
  }
  const std::string factor = factor_text(k) + " +- " + factor_text(sigma);
  if (!out.alarming) {
    out.summary = "the camera's lengths look " + percent_text(std::abs(k - 1)) + (k > 1 ? " larger" : " smaller") +
                  " than the robot's";
    out.text = "the camera's translations are " + fixed_number(k, 4) + " times the robot's (" + factor +
               ", 1 sigma, from " + std::to_string(frame_count) + " frames)" +
               (large ? ", which " + std::to_string(frame_count) + " frames cannot establish"
                      : ": a small scale, as a target's square size printed or measured that much off gives") +
               "; check target.square (the fix scales the camera's translations and target.square by " +
               factor_text(1 / k) + ")";
    return out;
  }
  out.other_fixes.push_back(other);
  if (unit) {
    out.summary = "the camera's lengths look like " + std::string(unit->camera_unit) + " and the robot's like " +
                  unit->robot_unit;
    const double rest = k / unit->factor;
    out.text = "the camera's translations are " + factor_text(k) + " times the robot's (" + factor + ", from " +
               std::to_string(f.motions) + " motions): the camera poses are in " + unit->camera_unit +
               " and the robot poses in " + unit->robot_unit + "; the fix scales the " +
               (scale_robot ? "robot's translations by " + factor_text(applied)
                            : "camera's translations by " + factor_text(1 / applied));
    if (std::abs(rest - 1) > noted_scale && std::abs(rest - 1) > scale_significance * sigma / unit->factor)
      out.text += " (the " + percent_text(std::abs(rest - 1)) +
                  " left beyond the unit is a scale of its own: check "
                  "target.square after the fix)";
  } else {
    out.summary = "the camera's lengths are " + factor_text(k) + " times the robot's";
    out.text = "the camera's translations are " + factor_text(k) + " times the robot's (" + factor + ", from " +
               std::to_string(f.motions) + " motions), no unit ratio: a wrong target size (target.square " +
               (k > 1 ? "too large" : "too small") + " by that factor) or the camera poses of another tool's scale; " +
               "the fix scales the camera's translations and target.square by " + factor_text(1 / k);
  }
  return out;
}

// ---- Findings ----

/// "transposed (inverse rotations, translations kept)", "x y z w read as w x y z", ...
std::string rotation_misread(const RotationFix& f, const RotationConvention& read) {
  if (f.kind == RotationFix::Kind::inverse) return "transposed (inverse rotations, translations kept)";
  const auto words = [](const RotationConvention& c) {
    if (c.kind == RotationConvention::Kind::quat_wxyz) return std::string("quaternions w x y z");
    if (c.kind == RotationConvention::Kind::quat_xyzw) return std::string("quaternions x y z w");
    return to_string(c);
  };
  return words(f.as) + " read as " + words(read);
}

std::string code_of(const InputCorrection& c) {
  if (c.robot_rotation) return "robot_rotation_convention";
  if (c.camera_rotation) return "camera_rotation_convention";
  if (c.camera_shift) return "pairing_shift";
  if (c.invert_robot) return "robot_poses_inverted";
  if (c.invert_camera) return "camera_poses_inverted";
  return "setup_mismatch";
}

std::string summary_of(const InputFinding& f, Setup given, const ReadConventions& read) {
  if (f.code == "robot_poses_inverted") return "the robot poses look inverted (hand_T_base given as base_T_hand)";
  if (f.code == "camera_poses_inverted")
    return f.fix.invert_robot ? "both the robot and the camera poses look inverted"
                              : "the camera poses look inverted (target_T_camera given as camera_T_target)";
  if (f.code == "setup_mismatch")
    return "the session looks " + setup_name(other_setup(given)) + ", not " + setup_name(given);
  if (f.code == "pairing_shift")
    return "the camera poses look paired with the robot poses " + std::to_string(std::abs(*f.shift)) +
           (std::abs(*f.shift) == 1 ? " frame" : " frames") + " off";
  if (f.code == "robot_rotation_convention")
    return "the robot's rotations look misread: " + rotation_misread(*f.fix.robot_rotation, read.robot);
  if (f.code == "camera_rotation_convention")
    return "the camera's rotations look misread: " + rotation_misread(*f.fix.camera_rotation, read.camera);
  return f.code;
}

/// The finding for a reading that fits far better than the session as given.
InputFinding reading_finding(const Evaluated& best, const Evaluated& given_fit, const std::vector<Evaluated>& rivals,
                             Setup given, const ReadConventions& read, const std::string& unit) {
  InputFinding out;
  InputCorrection fix = best.fit.correction;
  std::vector<InputCorrection> others;
  std::string equivalence;
  if (fix.setup) {
    // The other setup's equation: three corrections give these same data; physics decides.
    InputCorrection base = fix;
    base.setup.reset();
    const auto choices = setup_readings(best, given, base);
    fix = choices[0].fix;
    for (std::size_t k = 1; k < choices.size(); ++k) others.push_back(choices[k].fix);
    equivalence = ". Inverted robot poses, inverted camera poses (" + x_of(given) + " and " + y_of(given) +
                  " trading places) and the " + setup_name(other_setup(given)) +
                  " setup fit these data alike; the sizes and the target's side tell them apart: ";
    for (std::size_t k = 0; k < choices.size(); ++k)
      equivalence += (k ? "; " : "") + setup_reading_text(choices[k], given, unit);
    equivalence += choices[0].plausibility > choices[1].plausibility ? " (the first is the plausible one)"
                   : choices[0].off_axis_deg + off_axis_margin_deg < choices[1].off_axis_deg
                       ? " (the first two are about as plausible; the first keeps the target nearer the image centre, "
                         "so it is offered first and the second as another fix)"
                       : " (the first two are about as plausible: the data cannot decide, so both fixes are offered)";
  }
  for (const auto& r : rivals) {
    InputCorrection c = r.fit.correction;
    if (c.setup) {
      InputCorrection base = c;
      base.setup.reset();
      c = setup_readings(r, given, base)[0].fix;
    }
    if (!(c == fix) && std::find(others.begin(), others.end(), c) == others.end()) others.push_back(c);
  }
  out.fix = fix;
  out.other_fixes = others;
  out.code = code_of(fix);
  if (fix.camera_shift) out.shift = fix.camera_shift;
  out.summary = summary_of(out, given, read);
  const ReadingFit& g = given_fit.fit;
  const ReadingFit& b = best.fit;
  std::string seen;
  if (g.angle_residual_deg > 3 * std::max(b.angle_residual_deg, rotation_floor_deg) &&
      g.angle_residual_deg > fit_rotation_deg)
    seen = "the robot's and the camera's rotation angles disagree by " + deg_text(g.angle_residual_deg) +
           " deg (median over " + std::to_string(g.motions) + " motions)";
  else if (g.rotation_residual_deg > fit_rotation_deg)
    seen = "the robot's and the camera's rotation angles agree to " + deg_text(g.angle_residual_deg) + " deg over " +
           std::to_string(g.motions) + " motions, but no rotation maps the camera axes onto the robot's (" +
           deg_text(g.rotation_residual_deg) + " deg residual)";
  else
    seen = "the rotations fit (" + deg_text(g.rotation_residual_deg) + " deg residual over " +
           std::to_string(g.motions) + " motions), but the translations do not (they disagree by " +
           percent_text(g.translation_residual) + ")";
  out.text = seen + "; " + reading_text(fix, read) + ": " + fit_text(b) + equivalence;
  if (!rivals.empty())
    out.text += "; about as good: " + reading_text(rivals.front().fit.correction, read) + " (" +
                fit_text(rivals.front().fit) + ")";
  return out;
}

/// The finding when the session fits A X = X B as given but only with X and Y trading places: both
/// the robot and the camera poses inverted. Alarming only when everything physical says so.
std::optional<InputFinding> both_inverted_finding(const Evaluated& g, Setup given) {
  const double X = g.fit.X.t.norm(), Y = g.fit.Y.t.norm();
  const bool x_at_hand = given == Setup::eye_in_hand;
  const int as_given = plausibility(x_at_hand ? X : Y, x_at_hand ? Y : X, g.fit.target_in_front);
  const int swapped = plausibility(x_at_hand ? Y : X, x_at_hand ? X : Y, g.in_front_inverted);
  if (!(as_given == -2 && swapped == 2)) return std::nullopt;
  InputFinding out;
  out.code = "camera_poses_inverted";
  out.fix.invert_robot = true;
  out.fix.invert_camera = true;
  out.summary = "both the robot and the camera poses look inverted";
  out.text = "the poses fit A X = X B as given, but " + x_of(given) + " would be " + length_text(X) + " long against " +
             length_text(Y) + " for " + y_of(given) + ", and the target would lie behind the camera in " +
             fixed_number(100 * (1 - g.fit.target_in_front), 0) +
             " % of the frames; with both the robot and the camera poses inverted, the two trade places and the target "
             "lies in front of the camera in " +
             fixed_number(100 * g.in_front_inverted, 0) + " % of them";
  return out;
}

std::vector<std::size_t> sample_positions(std::span<const Observation> frames) {
  std::vector<std::size_t> with_camera;
  for (std::size_t p = 0; p < frames.size(); ++p)
    if (frames[p].camera_T_target) with_camera.push_back(p);
  if (with_camera.size() <= max_sampled_frames) return with_camera;
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < max_sampled_frames; ++k)
    out.push_back(with_camera[(k * (with_camera.size() - 1)) / (max_sampled_frames - 1)]);
  return out;
}

/// Frames as the doctor reads them: unit quaternions (the solve's own validation refuses worse).
/// A length of the session: the RMS spread of the robot's positions (the camera's when the robot
/// stands still); 1 when neither moves.
double session_length(std::span<const Observation> frames) {
  for (const bool camera : {false, true}) {
    Vector3<double> mean = Vector3<double>::Zero();
    std::size_t n = 0;
    for (const auto& f : frames)
      if (f.camera_T_target) {
        mean += camera ? f.camera_T_target->t : f.base_T_hand.t;
        ++n;
      }
    if (n == 0) return 1;
    mean = mean / double(n);
    double ss = 0;
    for (const auto& f : frames)
      if (f.camera_T_target) ss += ((camera ? f.camera_T_target->t : f.base_T_hand.t) - mean).squaredNorm();
    const double L = std::sqrt(ss / double(n));
    if (L > 0 && std::isfinite(L)) return L;
  }
  return 1;
}

/// Frames as the doctor reads them: unit quaternions (the solve's own validation refuses worse),
/// translations in units of `L` (so that squares of large positions stay finite; the length
/// factor, a ratio, does not change).
std::vector<Observation> normalised(std::span<const Observation> frames, double L) {
  std::vector<Observation> out(frames.begin(), frames.end());
  for (auto& f : out) {
    if (f.base_T_hand.q.norm() > 0) f.base_T_hand.q = f.base_T_hand.q.normalized();
    f.base_T_hand.t = f.base_T_hand.t / L;
    if (f.camera_T_target) {
      if (f.camera_T_target->q.norm() > 0) f.camera_T_target->q = f.camera_T_target->q.normalized();
      f.camera_T_target->t = f.camera_T_target->t / L;
    }
  }
  return out;
}

}  // namespace

InputDiagnosis diagnose_input(std::span<const Observation> frames_in, Setup setup, const DiagnosisOptions& o) {
  InputDiagnosis out;
  if (!o.enabled) return out;
  const double L = session_length(frames_in);
  const std::vector<Observation> frames = normalised(frames_in, L);
  const std::vector<std::size_t> positions = sample_positions(frames);
  const std::vector<PairIndex> pairs = sample_pairs(positions.size());
  Evaluated given = evaluate(frames, positions, pairs, setup, {}, o.read);
  out.checked = given.valid && given.fit.motions >= min_checked_motions && positions.size() >= min_checked_frames;
  const bool fits = given.valid && given.fit.rotation_residual_deg <= fit_rotation_deg &&
                    given.fit.translation_residual <= fit_translation;
  out.fits_as_given = fits;
  std::vector<Evaluated> readings{given};
  if (out.checked && !fits) {
    // Screen every reading on a share of the motions, then compare the best few on all of them.
    const std::vector<PairIndex> few = thinned(pairs, screening_motions);
    std::vector<Evaluated> screened;
    for (const auto& [c, s] : alternatives(setup, o))
      screened.push_back(evaluate(frames, positions, few, s, c, o.read));
    score(screened);
    std::sort(screened.begin(), screened.end(),
              [](const Evaluated& a, const Evaluated& b) { return a.fit.score < b.fit.score; });
    for (std::size_t k = 0; k < screened.size() && k < finalists; ++k)
      if (screened[k].valid)
        readings.push_back(evaluate(frames, positions, pairs, screened[k].setup, screened[k].fit.correction, o.read));
  }
  score(readings);
  std::sort(readings.begin() + 1, readings.end(),
            [](const Evaluated& a, const Evaluated& b) { return a.fit.score < b.fit.score; });
  for (auto& r : readings) {  // back in the session's unit
    r.fit.X.t = r.fit.X.t * L;
    r.fit.Y.t = r.fit.Y.t * L;
  }
  given.fit.X.t = given.fit.X.t * L;
  given.fit.Y.t = given.fit.Y.t * L;
  for (const auto& r : readings) {
    ReadingFit f = r.fit;
    f.description = reading_text(f.correction, o.read);
    out.readings.push_back(f);
  }
  const Evaluated* best = readings.size() > 1 ? &readings[1] : nullptr;
  // A finding needs a reading that fits as a correct session does, and far better than as given.
  const bool best_fits = best && best->valid && best->fit.rotation_residual_deg <= fit_rotation_deg &&
                         best->fit.translation_residual <= fit_translation;
  const bool clearly_better =
      best_fits && readings[0].valid && readings[0].fit.score >= finding_ratio * best->fit.score;
  const bool clearly_wrong = !given.valid || given.fit.rotation_residual_deg > fit_rotation_deg ||
                             given.fit.translation_residual > fit_translation;
  const Evaluated* fitting = &given;
  if (out.checked && clearly_better && clearly_wrong) {
    std::vector<Evaluated> rivals;
    for (std::size_t k = 2; k < readings.size(); ++k)
      if (readings[k].fit.score <= ambiguity_ratio * best->fit.score) rivals.push_back(readings[k]);
    out.findings.push_back(reading_finding(*best, readings[0], rivals, setup, o.read, o.length_unit));
    fitting = best;
  } else if (out.checked && fits) {
    if (auto f = both_inverted_finding(given, setup)) out.findings.push_back(*f);
  }
  // The length factor of the reading that fits (the fix of a finding above includes it).
  if (fitting->valid && (fitting != &given || fits)) {
    const InputCorrection base = out.findings.empty() ? InputCorrection{} : out.findings.front().fix;
    if (auto lf = length_finding(fitting->fit, base, frames_in, positions.size(), o)) {
      if (lf->alarming)
        for (auto& f : out.findings) {
          f.fix.robot_length_scale = lf->fix.robot_length_scale;
          f.fix.camera_length_scale = lf->fix.camera_length_scale;
        }
      out.findings.push_back(*lf);
    }
  }
  if (!out.checked) {
    InputFinding note;
    note.code = "input_unchecked";
    note.alarming = false;
    note.summary = "too few motions to check the input's conventions";
    note.text = "with " + std::to_string(positions.size()) + " frames with a camera pose (" +
                std::to_string(given.fit.motions) +
                " motions turning by 5 degrees or more) there is too little to tell a convention mistake from "
                "noise: the poses were not checked for inverted poses, rotation conventions or units";
    out.findings.push_back(note);
  }
  std::stable_sort(out.findings.begin(), out.findings.end(),
                   [](const InputFinding& a, const InputFinding& b) { return a.alarming > b.alarming; });
  return out;
}

}  // namespace hec
