// hec.guidance: which robot pose to record next. The paper's insight, that the conditioning
// of the calibration depends on how far apart the rotation axes of the motions are (Schmidt
// et al. 2003, section 4, eq. 10-11), turned into advice at acquisition time: candidate poses
// are sampled around the recorded ones under the constraints of a real setup, and the one that
// shrinks the predicted uncertainty of X the most wins. The prediction adds the hypothetical
// frame's Gauss-Newton information J^T J to that of the recorded frames in the joint
// refinement (hec.refine), at the current estimate of X and Y. With a prior on X that the frames
// agree with (CalibrationOptions::prior), the prediction is absolute: the frames' information
// whitened by their noise plus the prior's, as refine_hand_eye_with_prior weighs them. With
// working points (CalibrationOptions::points) each suggestion also predicts the accuracy there;
// candidates are still scored by X's variance, of whose parts a point's error is made.
//
// Constraints: the target stays in view (in front of the camera, within the viewing distances,
// off-axis and tilt angles already seen, plus a margin); the step from the nearest recorded pose
// stays within the span of the session (or a given limit); and when a line fixed in the hand
// (an endoscope's shaft) passes through one point in every recorded frame (a trocar), the
// suggested pose passes through it too. Poses where the target was not found (frames without a
// camera pose) are avoided.
module;
#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>
export module hec.guidance;

export import hec.calibrate;

export namespace hec {

/// Largest step from the nearest recorded pose: rotation in degrees, translation in the
/// session's unit.
struct StepLimit {
  double rotation_deg = 0;
  double translation = 0;
};

/// A point fixed in the base through which a line fixed in the hand passes in every frame: the
/// trocar of an endoscope, its shaft being the line.
struct Fulcrum {
  Vector3<double> point = Vector3<double>::Zero();            ///< base frame
  Vector3<double> line_point = Vector3<double>::Zero();       ///< a point of the line, hand frame
  Vector3<double> line_direction = Vector3<double>::UnitZ();  ///< unit, hand frame, towards the point
  double rms_distance = 0;                                    ///< of the recorded lines from the point (session unit)
  /// One-sigma uncertainty of the point along its worst direction (0 when given). Motions that
  /// all turn about one axis leave the point free to slide along that axis.
  double point_sigma = 0;
  Vector3<double> uncertain_direction = Vector3<double>::UnitX();  ///< base frame
  bool given = false;                                              ///< the point was given, not found in the session
  /// Frames recorded at suggested poses pass the estimate of the point by construction and
  /// cannot show where the real point is: the suggestions rely on the fits of the first frames
  /// (GuidanceOptions::trocar_reference_frames), the shortest of them `reference_frames` long,
  /// which know it to `reference_point_sigma` at worst (one sigma, worst direction). Set by
  /// suggest_next_pose for a point found in the session.
  int reference_frames = 0;
  double reference_point_sigma = 0;
};

/// Finds a fulcrum in a sequence of hand poses: the base point and the hand-fixed line that
/// minimise the squared distances between the point and the line in every pose. Returns it when
/// at least 6 poses are given, the line's direction varies by at least 5 degrees between them
/// and the RMS distance is within `tolerance` (session unit); empty otherwise.
std::optional<Fulcrum> find_fulcrum(std::span<const Pose> base_T_hand, double tolerance);

/// The hand-fixed line through a given base point that passes closest to it in the recorded
/// poses (for a fulcrum that the user gives).
Fulcrum fulcrum_through(std::span<const Pose> base_T_hand, const Vector3<double>& point);

/// The camera's image, for the view test: pinhole intrinsics (pixels) with OpenCV's distortion
/// order k1 k2 p1 p2 [k3].
struct CameraImage {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  std::vector<double> distortion;
};

struct GuidanceOptions {
  /// Largest step from the nearest recorded pose; empty: the span of the recorded poses (the
  /// largest rotation and distance between two of them), at least 15 degrees.
  std::optional<StepLimit> max_step;
  enum class FulcrumMode { automatic, off, given };
  FulcrumMode fulcrum_mode = FulcrumMode::automatic;
  Vector3<double> fulcrum_point = Vector3<double>::Zero();  ///< base frame, for FulcrumMode::given
  double fulcrum_point_sigma = 0;  ///< its one-sigma uncertainty (0: exact, e.g. measured at the trocar)
  /// RMS distance (session unit) within which the recorded hand lines count as passing
  /// through one point.
  double fulcrum_tolerance = 2;
  /// How far (session unit) the suggested line may pass from the true fulcrum at worst. For a
  /// point found in the session: from every point within 3 sigma (widened for few frames) of the
  /// estimates of the reference frames (trocar_reference_frames), whose covariance carries the
  /// direction: turning about
  /// the axis the point is free along costs nothing, turning the shaft about other axes is
  /// limited. For a given point with a sigma: the rotation of a step is limited so that turning
  /// about it cannot move the line further than this off a point 3 sigma away.
  double trocar_tolerance = 1;
  /// How many of the first frames were recorded pivoting about the real trocar (moved by the
  /// operator, or by a robot the trocar guides) rather than at suggestions. 0: not known; then
  /// at least half of them are taken to be, and the bound holds for every prefix from half the
  /// frames on.
  int trocar_reference_frames = 0;
  /// The point of the target that must stay in view, in the target frame (e.g. a board's centre).
  Vector3<double> target_point = Vector3<double>::Zero();
  /// When both are given, every outline point (target frame) must also project into the image,
  /// `image_margin_px` from its border: the whole target stays detectable, not only its centre.
  std::optional<CameraImage> camera;
  std::vector<Vector3<double>> target_outline;
  double image_margin_px = 10;
  double distance_margin = 0.15;  ///< beyond the viewing distances seen, as a fraction
  double angle_margin_deg = 5;    ///< beyond the off-axis and tilt angles seen
  int candidates = 3000;          ///< feasible candidates scored
  unsigned seed = 1;              ///< same seed, same suggestion
  std::size_t alternatives = 4;   ///< suggestions after the best one
  /// Pick a feasible candidate at random instead of the best (the baseline of the benchmark).
  bool random = false;
  /// Optional extra test of a candidate pose (e.g. the robot's inverse kinematics).
  std::function<bool(const Pose& base_T_hand)> reachable;
};

/// One suggested pose.
struct PoseSuggestion {
  Pose base_T_hand;
  Pose camera_T_target;                                     ///< predicted view of the target (when X is known)
  std::optional<CalibrationResult::Uncertainty> predicted;  ///< one sigma after recording it
  std::vector<PointUncertainty> predicted_points;           ///< at CalibrationOptions::points, after recording it
  std::optional<Vector3<double>> camera_rotation_axis;  ///< of the camera motion from the current pose, camera frame
  int from_frame = 0;                                   ///< the nearest recorded frame (the step limit is kept to it)
  double step_rotation_deg = 0, step_translation = 0;   ///< from the current pose (last frame)
  std::string instruction;                              ///< what to do at the robot, from the current pose
  double score = 0;  ///< predicted sum of (variance / tolerance^2) of X; lower is better
};

/// The advice for the next frame.
struct NextPose {
  /// "information": predicted from the joint refinement; "generic": too little data for an
  /// estimate of X, a rotation about a new axis is suggested.
  std::string basis = "information";
  std::string generic_reason;                ///< why the suggestion is generic
  std::optional<CalibrationResult> current;  ///< the calibration of the recorded frames
  std::optional<Fulcrum> fulcrum;
  StepLimit step_limit;
  int current_frame = 0;                    ///< index of the last recorded frame: the robot's pose now
  std::vector<PoseSuggestion> suggestions;  ///< best first
};

/// The next pose to record. Throws CalibrationError (too_few_frames) when no frame has a camera
/// pose, and (invalid_input) for bad options.
NextPose suggest_next_pose(std::span<const Observation> frames, Setup setup, const CalibrationOptions& calibration,
                           const GuidanceOptions& options = {});

}  // namespace hec
