// hec.quality: a verdict on a calibration result, with the cause and the remedy in plain words.
//
// The paper's central insight (Schmidt et al. 2003, section 4: movement pairs with parallel
// rotation axes make the problem ill-conditioned) turned into advice: the verdict is "good" when
// three times the one-sigma uncertainty of X lies within the user's tolerance and none of the
// findings below is alarming; otherwise "weak", with each alarming finding naming what is
// missing (a rotation axis, larger rotations, more frames, fewer spikes) and what to record.
module;
#include <Eigen/Core>
#include <cmath>
#include <algorithm>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>
export module hec.quality;

export import hec.observation;
export import hec.diagnose;
import hec.linalg;

export namespace hec {

/// The accuracy of X at a point p of the camera frame: the covariance of its position X p in X's
/// parent frame, first order in X's covariance (CalibrationResult::X_covariance: X perturbed as
/// (exp(phi) R, t + d), so X p moves by -[R p]x phi + d).
struct PointUncertainty {
  Vector3<double> point = Vector3<double>::Zero();       ///< camera frame, session unit
  double sigma = 0;                                      ///< RMS length of the position error (1 sigma)
  Vector3<double> sigma_xyz = Vector3<double>::Zero();   ///< per axis of the camera frame
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  ///< of X p, in X's parent frame
};

/// The 3 x 6 Jacobian of X p with respect to X perturbed as in perturb_left: [-[R p]x, I].
Eigen::Matrix<double, 3, 6> point_jacobian(const Pose& X, const Vector3<double>& point) {
  Eigen::Matrix<double, 3, 6> J;
  J.leftCols<3>() = -cross_matrix(X.q.rotate(point));
  J.rightCols<3>().setIdentity();
  return J;
}

PointUncertainty point_uncertainty(const Pose& X, const Eigen::Matrix<double, 6, 6>& X_covariance,
                                   const Vector3<double>& point) {
  const Eigen::Matrix<double, 3, 6> J = point_jacobian(X, point);
  PointUncertainty u;
  u.point = point;
  u.covariance = J * X_covariance * J.transpose();
  u.sigma = std::sqrt(std::max(0.0, u.covariance.trace()));
  const Matrix3<double> R = X.q.to_matrix();
  u.sigma_xyz = (R.transpose() * u.covariance * R).diagonal().cwiseMax(0.0).cwiseSqrt();
  return u;
}

/// `digits` significant digits without an exponent, as the texts write numbers: "0.031", "1.2",
/// "240".
std::string significant(double v, int digits);
/// A p-value as the texts write it: two significant digits, "3.2e-07" below 0.001, "0" below 1e-16.
std::string p_value_text(double p);

/// A working point for the texts: "200 mm in front of the camera" on the optical axis, else
/// "(10, -5, 200) mm in the camera frame"; `unit` with its leading space (" mm") or empty.
std::string describe_point(const Vector3<double>& point, const std::string& unit);

/// What "good enough" means: three times the one-sigma uncertainty of X within these.
/// `translation` is in the session's length unit (the tool and the viewer default to 1 mm).
struct ResultTolerance {
  double rotation_deg = 0.1;
  double translation = 1.0;
  std::string length_unit;  ///< the name of that unit, for the texts ("" when unknown)
  /// Stated at the working points instead (QualityInputs::points): three times the one-sigma
  /// position error at each within this length, in place of the translation's condition.
  std::optional<double> at_point;
};

enum class Verdict { good, weak };
constexpr std::string_view to_string(Verdict v) { return v == Verdict::good ? "good" : "weak"; }

/// One observation about the result. Alarming findings make the verdict weak.
struct QualityFinding {
  std::string code;  ///< stable name: parallel_axes, rotation_uncertain, translation_uncertain,
                     ///< pose_spikes, too_few_frames, no_uncertainty, camera_noise, robot_noise,
                     ///< ill_conditioned, motions_not_judged, point_accuracy, point_uncertain,
                     ///< prior_used, prior_inconsistent,
                     ///< and the input doctor's (hec.diagnose)
  std::string text;  ///< plain words: the cause and the remedy
  bool alarming = false;
  /// The input doctor's findings: the correction the data support (`hec fix`), the ones the data
  /// cannot tell from it, the length factor or the pairing shift, and a one-clause summary.
  std::optional<InputCorrection> fix;
  std::vector<InputCorrection> other_fixes;
  std::optional<double> factor;
  std::optional<int> shift;
  std::string summary;
};

/// An input doctor's finding as a quality finding.
QualityFinding quality_finding(const InputFinding& f);

/// The directions in which X is determined worst, in X's parent frame (hand frame for
/// eye-in-hand, base frame for eye-to-hand), with the one-sigma values along them.
struct LeastDetermined {
  Vector3<double> rotation_axis = Vector3<double>::UnitX();
  double rotation_deg = 0;
  Vector3<double> translation_direction = Vector3<double>::UnitX();
  double translation = 0;
};

/// Which sensor the frame residuals point at (a split of the residual variance; see
/// noise_split in quality.cpp): shares of the rotation residual variance explained by noise on
/// the camera poses and on the robot poses.
struct NoiseSplit {
  double camera_share = 0, robot_share = 0;
};

struct QualityReport {
  Verdict verdict = Verdict::weak;
  std::vector<QualityFinding> findings;
  ResultTolerance tolerance;
  std::optional<double> rotation_3sigma_deg;  ///< three times the reported one-sigma values
  std::optional<double> translation_3sigma;
  std::optional<LeastDetermined> least_determined;
  /// The camera rotation axes of the motions used lie within this angle of their principal
  /// axis (95th percentile, axes as lines).
  double axis_spread_deg = 0;
  Vector3<double> principal_camera_axis = Vector3<double>::UnitZ();  ///< camera frame
  Vector3<double> missing_rotation_axis = Vector3<double>::UnitX();  ///< X's parent frame
  double median_rotation_deg = 0;                                    ///< rotation angle of the camera motions used
  std::optional<NoiseSplit> noise;
  std::size_t frames_used = 0, frames_rejected = 0;

  std::vector<std::string> reasons() const;  ///< texts of the alarming findings
  std::vector<std::string> notes() const;    ///< texts of the others
};

/// How unit rotation axes, taken as lines, spread: the principal axis of their scatter, the
/// direction they leave out (its least eigenvector), and the angle around the principal axis
/// within which 95 % of them lie.
struct AxesSpread {
  Vector3<double> principal = Vector3<double>::UnitZ();
  Vector3<double> least = Vector3<double>::UnitX();
  double spread_deg = 0;
};

/// The spread of `axes` (unit vectors); the defaults when there are none.
AxesSpread spread_of_axes(std::span<const Vector3<double>> axes);

/// Axes of the motions used within this angle of one direction (95th percentile, AxesSpread)
/// are too close to parallel: the rotation about that direction and the translation along it
/// rest on the few motions that leave it, and any systematic error is amplified (Schmidt et al.
/// 2003, section 4; Tsai & Lenz 1989 recommend axes far apart).
inline constexpr double min_axis_spread_deg = 15;

/// Condition numbers of the linear solve above this are reported (a note; the verdict rests on
/// the uncertainty of the refined result). Motions with well-spread axes give 1 to 6.
inline constexpr double high_condition_number = 20;

/// What the assessment looks at (all lengths in the session's unit).
struct QualityInputs {
  Setup setup = Setup::eye_in_hand;
  ResultTolerance tolerance;
  Quat X_rotation = Quat::identity();  ///< maps camera-frame axes into X's parent frame
  /// Covariance of X (rotation vector in radians in X's parent frame, then translation), the
  /// one behind the reported uncertainty; empty when there is none.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance;
  std::vector<Vector3<double>> camera_axes;  ///< unit rotation axes of the motions used (camera frame)
  std::vector<double> camera_angles;         ///< their rotation angles, radians
  std::vector<int> frames_rejected;          ///< indices of the frames rejected as pose spikes
  std::size_t frames_used = 0;
  double condition_number = 0;  ///< of the linear solve (Daniilidis' T, sigma1 / sigma6); 0 when unknown
  std::optional<NoiseSplit> noise;
  /// What the input doctor found (hec.diagnose). Its findings come first; when one is alarming,
  /// the motions are not judged (their figures describe a misread session).
  std::vector<InputFinding> input_findings;
  /// The accuracy at the working points asked for (point_uncertainty); the verdict speaks of it.
  std::vector<PointUncertainty> points;
  /// With a prior on X: whether it was used, the p-value of the frames' agreement with it and
  /// how far the frames' own X lies from it (rotation in degrees, translation in the unit).
  struct Prior {
    bool used = false;
    double p_value = 1, rotation_deg = 0, translation = 0;
  };
  std::optional<Prior> prior;
};

/// The verdict and its findings.
QualityReport assess_quality(const QualityInputs& in);

/// Splits the noise seen in the frame residuals between the camera poses and the robot poses.
/// Model (first order, as the simulator draws its noise): camera noise perturbs camera_T_target
/// about the target frame, robot noise perturbs base_T_hand about the hand frame; seen in the
/// target frame, robot rotation noise also moves the target by its lever arm (the hand's
/// position in the target frame), camera rotation noise does not. A non-negative moment fit of
/// the residuals' second moments to camera rotation, robot rotation and translation noise
/// (the two translation noises look alike and are fitted as one) gives the shares of the
/// rotation noise. Empty when fewer than 10 frames or when the lever arms are too short, next
/// to the translation noise, to tell the two apart. `frames` all have camera poses;
/// rotation_scale and translation_scale are the residual scales (they only set the balance).
std::optional<NoiseSplit> noise_split(std::span<const Observation> frames, const Pose& X, const Pose& Y, Setup setup,
                                      double rotation_scale, double translation_scale);

/// A direction for people: "(0.12, 0.98, -0.15), about +y".
std::string describe_direction(const Vector3<double>& v);

}  // namespace hec
