// hec.calibrate: the whole robust pipeline of Schmidt, Vogt & Niemann 2003, as one call.
module;
#include <array>
#include <cstddef>
#include <Eigen/Core>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>
export module hec.calibrate;

export import hec.observation;
export import hec.metrics;
export import hec.quality;
export import hec.refine;

export namespace hec {

/// How movement pairs are chosen (Schmidt et al. 2003, section 4).
enum class Method {
  robust,      ///< pre-selection + best pairs (eq. 10, 11) + RANSAC (section 4.2) [+ refinement]
  best_pairs,  ///< pre-selection + best pairs, no RANSAC
  all_pairs,   ///< every relative motion that passes pre-selection, no pair selection
  temporal,    ///< consecutive frames only (the paper's failure case)
};
std::string_view to_string(Method m);
std::optional<Method> method_from_string(std::string_view s);

/// A pose's one-sigma accuracy per axis: rotation in degrees, translation in the session's unit.
struct PoseAccuracy {
  double rotation_deg = 0;
  double translation = 0;
};

/// The image criterion (hec.image): after the robust pose-level estimate, X and Y are refined on
/// the reprojection error of every detected corner of the frames kept, instead of on their PnP
/// poses.
struct ImageCriterion {
  std::vector<Vector3<double>> target_points;  ///< the target's points in its frame, session unit
  /// Per frame given to calibrate (same order): the detected image points, point k of
  /// target_points at [k]; empty for a frame without them (it is left out of the image fit).
  std::vector<std::vector<std::array<double, 2>>> corners;
  /// Per frame (empty, or as many as corners): a partial view of a coded target, corners[k] at
  /// target point corner_ids[k]; empty: all the points in order.
  std::vector<std::vector<int>> corner_ids;
  double fx = 0, fy = 0, cx = 0, cy = 0;  ///< pixels
  std::array<double, 8> distortion{};     ///< OpenCV's k1 k2 p1 p2 k3 k4 k5 k6 (rational: k4-k6)
  /// OpenCV's rational model: k4 k5 k6 are part of the camera (refined with the intrinsics).
  bool rational_distortion = false;
  /// The robot's accuracy, the prior of a per-frame correction of the hand pose; {0, 0}: the
  /// hand poses are exact; empty: estimated from the corners (hec.image's
  /// estimate_robot_accuracy).
  std::optional<PoseAccuracy> robot_accuracy;
  bool refine_intrinsics = false;  ///< also refine fx fy cx cy and the distortion
};

struct CalibrationOptions {
  Method method = Method::robust;
  double min_angle_deg = 10;  ///< pre-selection: camera rotation angle range (section 4.1)
  double max_angle_deg = 170;
  double pair_fraction = 0.3;                           ///< size of the selected pair set M, as a fraction of all pairs
  std::optional<std::size_t> pair_count;                ///< ... or as an absolute count (wins over the fraction)
  std::optional<double> ransac_rotation_threshold_deg;  ///< empty: chosen from the data (MAD)
  std::optional<double> ransac_translation_threshold;   ///< in the session's length unit; empty: auto
  std::size_t max_pairs = 2000;                         ///< cap on |M| when it is given as a fraction (large sessions)
  /// Cap on the relative motions built: when n(n-1)/2 exceeds it, each frame is paired with
  /// frames at evenly spread time offsets instead of with all others (see build_motions).
  /// 0: no cap.
  std::size_t max_motions = 20000;
  double ransac_confidence = 0.99;
  unsigned seed = 1;   ///< RANSAC's random seed: same seed, same result
  bool refine = true;  ///< non-linear refinement after the linear robust estimate
  /// What the quality verdict calls good enough; translation in the session's length unit.
  ResultTolerance tolerance;
  /// Covariance of X from outside the frames (rotation vector in radians, then translation in
  /// the session's unit, as CalibrationResult::X_covariance), added to the refinement's before
  /// the uncertainty and the verdict: e.g. what an estimated time offset adds (hec.stream).
  std::optional<Eigen::Matrix<double, 6, 6>> added_X_covariance;
  /// Refine on the image (needs options.refine); empty: on the frames' poses.
  std::optional<ImageCriterion> image;
  /// The input doctor (hec.diagnose), run before the solve.
  DiagnosisOptions diagnosis;
  /// Working points (camera frame, session unit) at which the accuracy of X is reported
  /// (CalibrationResult::point_uncertainty) and judged when tolerance.at_point is given.
  std::vector<Vector3<double>> points;
  /// A prior on X (a stored calibration with a re-mount's spread added, in the session's unit),
  /// fused with the frames by hec.refine's refine_hand_eye_with_prior under the pose criterion,
  /// unless the frames contradict it (their X and the prior's differ beyond p = min_p): then the
  /// result is the frames' own and `prior` in the result says by how much.
  struct Prior {
    XPrior X;
    std::optional<FrameNoise> noise;  ///< the frames' noise the stored result measured (session unit)
    double min_p = 0.01;
  };
  std::optional<Prior> prior;
};

struct CalibrationResult {
  Setup setup = Setup::eye_in_hand;
  Pose X;  ///< hand_T_camera (eye-in-hand) or base_T_camera (eye-to-hand)
  Pose Y;  ///< base_T_target (eye-in-hand) or hand_T_target (eye-to-hand)
  std::vector<int> frames_used;
  std::vector<int> frames_rejected;     ///< pose spikes found by RANSAC
  std::vector<int> frames_skipped;      ///< no camera pose (or, with a robot stream, no hand pose)
  std::vector<int> frames_uncovered;    ///< robot stream: frames outside it or in a gap (also skipped)
  std::size_t motions_total = 0;        ///< relative motions built from the usable frames
  std::size_t motions_preselected = 0;  ///< passing the rotation-angle range
  std::size_t pairs_selected = 0;       ///< movement pairs in M
  std::size_t motions_selected = 0;     ///< distinct motions in the selected pairs
  std::size_t motions_inlier = 0;       ///< consistent with the final estimate
  std::vector<double> singular_values;  ///< of the final Daniilidis system, descending
  double condition_number = 0;          ///< sigma_1 / sigma_6
  double rotation_rms_deg = 0;          ///< relative-motion residuals over the inliers
  double translation_rms = 0;
  double rotation_threshold_deg = 0;  ///< RANSAC inlier thresholds used (given or from the data)
  double translation_threshold = 0;
  std::size_t ransac_samples = 0;
  int refinement_iterations = 0;  ///< 0 when refinement is off
  /// One-sigma uncertainty of X from the refinement (first order, from the spread of the frame
  /// residuals); empty when refinement is off or the frames leave no degree of freedom.
  struct Uncertainty {
    double rotation_deg = 0;  ///< RMS length of the rotation error vector
    double translation = 0;   ///< RMS length of the translation error vector (length unit)
    Vector3<double> translation_xyz = Vector3<double>::Zero();  ///< per axis, X's parent frame
  };
  std::optional<Uncertainty> uncertainty;
  /// The covariance behind `uncertainty` (rotation vector in radians in X's parent frame, then
  /// translation in the session's unit, for X perturbed as exp(delta) X): for each of the two
  /// blocks the larger of the model-based and the frame-robust estimate; off-diagonal blocks from
  /// the same estimate, zero when the two blocks come from different ones.
  std::optional<Eigen::Matrix<double, 6, 6>> X_covariance;
  /// Robust scales (median) of the per-frame residuals at the linear estimate: rotation in
  /// radians, translation in the session's unit. The refinement weighs by them; the next-pose
  /// guidance predicts with them.
  double frame_rotation_scale = 0, frame_translation_scale = 0;
  /// The frames' noise behind X_covariance (hec.refine's FrameNoise, lengths in the session's
  /// unit): with at least 30 frames the moment fit of their residuals (estimate_frame_noise),
  /// otherwise isotropic camera noise (rotation and translation per axis) from the refinement's
  /// residual variance; in both cases scaled so that the refinement's residuals fit it. What
  /// `hec check` tests new frames against. Empty without refinement.
  std::optional<FrameNoise> frame_noise;
  /// With options.prior: whether it was used, how well the frames' own X agrees with it (the
  /// chi-square p-value of their difference against both covariances) and how far apart they are.
  using PriorUse = QualityInputs::Prior;
  std::optional<PriorUse> prior;
  /// The accuracy of X at each of options.points (from X_covariance; empty without it).
  std::vector<PointUncertainty> point_uncertainty;
  /// The verdict on this result against options.tolerance.
  QualityReport quality;
  std::vector<FrameError> frame_errors;
  /// Camera rotation axes of the pre-selected motions with their status, for views.
  struct MotionInfo {
    int frame_i = 0, frame_k = 0;
    Vector3<double> camera_axis = Vector3<double>::Zero();
    double camera_angle_deg = 0;
    bool preselected = false, selected = false, inlier = false;
  };
  std::vector<MotionInfo> motions;
  /// Robot stream: the time offset used (the image stamped t was taken at robot time t + it).
  struct TimeOffset {
    double seconds = 0;
    bool estimated = false;             ///< false: given
    std::optional<double> uncertainty;  ///< one sigma, seconds (estimated only)
    double coarse_seconds = 0;          ///< from the angular-speed correlation
    double correlation_peak = 0;
    std::vector<double> curve_offsets, curve_correlation;  ///< the correlation curve, for views
  };
  std::optional<TimeOffset> time_offset;
  /// The image criterion's fit, when it was used (CalibrationOptions::image).
  struct ImageFit {
    double rms_px = 0;           ///< RMS reprojection error over all corners
    double robust_scale_px = 0;  ///< the Huber loss's scale (1.4826 MAD of the corner errors)
    std::size_t corners = 0;
    int iterations = 0;
    struct Frame {
      int index = 0;
      double rms_px = 0;
      bool inconsistent = false;  ///< its RMS is above 3 robust scales: corners or pose off
    };
    std::vector<Frame> frames;                ///< the frames fitted, in session order
    std::vector<int> frames_without_corners;  ///< kept frames left out of the image fit
    PoseAccuracy robot_accuracy;              ///< the hand corrections' prior ({0, 0}: none)
    bool robot_accuracy_estimated = false;
    double pixel_sigma = 0;  ///< the corners' noise per coordinate, as the estimate found it (0: not estimated)
    /// With refine_intrinsics: fx fy cx cy k1 k2 p1 p2 k3 (and k4 k5 k6 with the rational
    /// model), and their one-sigma uncertainty.
    std::optional<std::vector<double>> intrinsics, intrinsics_sigma;
    /// How the hand corrections were chosen on the session's held-out frames, when the robot's
    /// accuracy was to be estimated (choose_criterion_by_held_out_frames).
    struct HandChoice {
      double corrections_px = 0;  ///< median held-out error with corrections at the accuracy estimated from the corners
      double exact_px = 0;        ///< ... with the hand poses taken as exact
      /// Held-out frames that exact hand poses predict better, and the sign test's one-sided
      /// p-value of that many.
      int exact_better = 0;
      double p_value = 1;
      bool exact = false;         ///< the hand poses were taken as exact: the lower median and p_value < 0.05
      int frames = 0, folds = 0;  ///< as CriterionChoice's
    };
    std::optional<HandChoice> hand_choice;
  };
  std::optional<ImageFit> image;
  /// How `--criterion auto` chose (choose_criterion_by_held_out_frames).
  struct CriterionChoice {
    double pose_px = 0, image_px = 0;  ///< median over the held-out frames of their corners' RMS error
    int frames = 0;                    ///< frames predicted while left out
    int folds = 0;                     ///< calibrations per criterion (frames left out one at a time, or in groups)
    bool image = false;                ///< the image criterion was chosen
    /// Held-out frames that the pose criterion predicts better than the image criterion (as
    /// chosen), and the sign test's one-sided p-value of that many.
    int pose_better = 0;
    double p_value = 1;
    /// With the hand corrections among the candidates: both image variants (image_px is the
    /// lower of the two).
    std::optional<ImageFit::HandChoice> hand;
    bool pose_compared = true;  ///< false: only the image criterion's variants were compared (pose_px is NaN)
  };
  std::optional<CriterionChoice> criterion_choice;
  /// Why the image criterion that was asked for was not used (the pose criterion's result
  /// stands): e.g. too few kept frames with corners.
  std::string image_fallback;
  /// What the input doctor found before the solve (its findings also lead quality.findings).
  InputDiagnosis input;
};

/// Why the data cannot determine the answer.
class CalibrationError : public std::runtime_error {
 public:
  enum class Kind { too_few_frames, too_few_motions, degenerate, invalid_input };
  CalibrationError(Kind kind, const std::string& what, std::vector<InputFinding> findings = {})
      : std::runtime_error(what), kind_(kind), findings_(std::move(findings)) {}
  Kind kind() const { return kind_; }
  /// What the input doctor found before the solve failed (alarming ones first): the likely cause.
  const std::vector<InputFinding>& findings() const { return findings_; }
  /// The first alarming finding, if any.
  const InputFinding* most_likely_cause() const {
    for (const auto& f : findings_)
      if (f.alarming) return &f;
    return nullptr;
  }

 private:
  Kind kind_;
  std::vector<InputFinding> findings_;
};

/// The kind's name, as the Python module and the browser viewer report it ("too_few_frames", ...).
constexpr std::string_view to_string(CalibrationError::Kind kind) {
  switch (kind) {
    case CalibrationError::Kind::too_few_frames:
      return "too_few_frames";
    case CalibrationError::Kind::too_few_motions:
      return "too_few_motions";
    case CalibrationError::Kind::degenerate:
      return "degenerate";
    case CalibrationError::Kind::invalid_input:
      return "invalid_input";
  }
  return "unknown";
}

/// Progress: a stage name and a fraction in [0, 1].
using Progress = std::function<void(std::string_view stage, double fraction)>;

/// Runs the pipeline. Throws CalibrationError when the data cannot determine the transform, and
/// (kind invalid_input) for non-finite poses, quaternions whose norm is off 1 by more than 0.1,
/// and positions too large to compute with. Translations may be in any unit; the result is in
/// the same unit and does not depend on it.
CalibrationResult calibrate(std::span<const Observation> frames, Setup setup, const CalibrationOptions& options = {},
                            const Progress& progress = {});

/// What choose_criterion_by_held_out_frames compares.
struct HeldOutCandidates {
  bool pose = true;  ///< the pose criterion against the image criterion
  /// With options.image's robot accuracy to be estimated: the image criterion also with the hand
  /// poses taken as exact. Hand corrections fitted per frame can absorb what is systematic (a
  /// robot's error that is smooth over its workspace, intrinsics slightly off) and leave X and Y
  /// to explain the rest; whether they pay is a question of the data.
  bool exact_hand = false;
};

/// Which criterion predicts the session's own frames better, for `--criterion auto`: every frame
/// with corners is left out in turn (one at a time up to 10 such frames, else in 10 interleaved
/// groups), X and Y are calibrated from the others by each candidate (the pose criterion,
/// options.image with its refined intrinsics with refine_intrinsics, and options.image with exact
/// hand poses), and the left-out frame's corners are predicted from its hand pose. The candidate
/// with the lower median error over the left-out frames replaces the model's default only when
/// it also predicts more of the frames better than a sign test at 5 % allows by chance (the
/// median: a frame whose own hand pose is a spike is mispredicted by all). The defaults are the
/// image criterion over the pose criterion, and hand corrections over exact hand poses: held-out
/// frames are predicted from their own hand poses, whose random error dominates the comparison,
/// so on a robot with random errors the candidates predict about equally well while X is more
/// accurate with the image criterion and its corrections. Hand corrections lose clearly where the
/// robot's error is systematic or the intrinsics are off, and the corrections absorb it.
/// Empty without options.image or with fewer than 4 frames with corners; a group that a candidate
/// cannot calibrate is left out of every sum.
std::optional<CalibrationResult::CriterionChoice> choose_criterion_by_held_out_frames(
    std::span<const Observation> frames, Setup setup, const CalibrationOptions& options,
    HeldOutCandidates candidates = {});

/// The same from two equally long lists of 4x4 homogeneous transforms, frame i being
/// base_T_hand[i] (the robot) and camera_T_target[i] (the pattern), as a program holding poses
/// calls it. Frames are numbered frame_index[i] in the result (0..n-1 when it is empty). A matrix
/// that is not rigid (rotation block not orthonormal within 1e-6, last row not 0 0 0 1) or not
/// finite is refused with CalibrationError::Kind::invalid_input naming the frame.
CalibrationResult calibrate(std::span<const Eigen::Matrix4d> base_T_hand,
                            std::span<const Eigen::Matrix4d> camera_T_target, Setup setup = Setup::eye_in_hand,
                            const CalibrationOptions& options = {}, std::span<const int> frame_index = {});

}  // namespace hec
