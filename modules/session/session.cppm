// hec.session: session files (docs/session-format.md, version 1) and the result JSON of
// `hec calibrate --json`, from and to text. Pure: no file I/O, so the browser viewer uses the
// same parser as the command-line tool.
module;
#include <array>
#include <functional>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>
export module hec.session;

export import hec.observation;
export import hec.calibrate;
export import hec.guidance;
export import hec.stream;
export import hec.remount;
export import :error;

export namespace hec {

/// Pinhole intrinsics of the camera (pixels).
struct CameraInfo {
  int width = 0, height = 0;
  std::array<double, 9> K{};       ///< row-major [fx 0 cx; 0 fy cy; 0 0 1]
  std::vector<double> distortion;  ///< OpenCV order k1 k2 p1 p2 [k3 ...]; may be empty
};

/// The calibration pattern.
struct TargetInfo {
  std::string type = "chessboard";  ///< "chessboard", "apriltag", "charuco", "aprilgrid" or "circles"
  int cols = 0, rows = 0;           ///< inner corners (chessboard)
  double square = 0;                ///< square (or tag) size, in the session's length unit
  /// ChArUco (OpenCV's board): squares per row and column, marker side (session unit) and the
  /// ArUco dictionary's OpenCV name ("DICT_6X6_250"). Inner corner k lies at
  /// ((k % (squares_x - 1)) + 1, (k / (squares_x - 1)) + 1) * square, z = 0.
  int squares_x = 0, squares_y = 0;
  double marker = 0;
  std::string dictionary;
  /// Circle grid ("circles"): cols x rows dots `spacing` apart; symmetric: dot k at
  /// ((k % cols) * spacing, (k / cols) * spacing, 0); asymmetric (OpenCV's layout): dot k =
  /// (i = k / cols, j = k % cols) at ((2 j + i % 2) * spacing, i * spacing, 0). marked_origin:
  /// dot 0 is larger than the others (ROS-Industrial's modified circle grid).
  double spacing = 0;
  bool asymmetric = false, marked_origin = false;
  /// AprilGrid (Kalibr's): tags_x by tags_y AprilTags of `family` ("tag36h11"), of side `square`
  /// (the JSON's "tag"), `tag_spacing` apart (the JSON's "spacing": the gap over the tag's side).
  /// Tag t at column t % tags_x, row t / tags_x from the bottom; corner k at row r = k / (2 tags_x),
  /// column c = k % (2 tags_x) of the tags' corners: (((c / 2) (1 + spacing) + c % 2) tag,
  /// ((r / 2) (1 + spacing) + r % 2) tag, 0), x right and y up the printed grid.
  int tags_x = 0, tags_y = 0;
  double tag_spacing = 0;
  std::string family;
  /// Every length of the target multiplied by k (a change of unit, a corrected scale).
  void scale_lengths(double k) {
    square *= k;
    marker *= k;
    spacing *= k;
  }
};

/// A chessboard of cols x rows inner corners with squares of side `square`.
TargetInfo chessboard_target(int cols, int rows, double square) {
  TargetInfo t;
  t.cols = cols;
  t.rows = rows;
  t.square = square;
  return t;
}

/// The ArUco dictionaries a ChArUco target may name (OpenCV's predefined ones).
std::span<const std::string_view> aruco_dictionary_names();

/// The AprilTag families an AprilGrid may name ("tag36h11", ...: those OpenCV's aruco module has).
std::span<const std::string_view> apriltag_family_names();

/// One recorded frame of a session.
struct SessionFrame {
  int index = 0;               ///< as recorded; unique within a session
  std::optional<double> time;  ///< seconds (required with a robot stream)
  /// From the robot; may be missing when the session has a robot stream, which then gives the
  /// hand pose (and wins over this one).
  std::optional<Pose> base_T_hand;
  std::optional<Pose> camera_T_target;        ///< empty (null in the file): pattern not found
  std::optional<std::vector<double>> joints;  ///< robot joint values
  std::optional<std::string> image;           ///< path relative to the session file
  /// Detected image points [u, v] in pixels, in the target's point order (target_point_count,
  /// docs/session-format.md); empty when the file holds none.
  std::vector<std::array<double, 2>> corners;
  /// A partial view of a coded target (ChArUco): corners[i] is target point corner_ids[i]. Empty:
  /// the corners are all the target's points in order.
  std::vector<int> corner_ids;
  std::string extra;  ///< unknown fields as a JSON object text ("" if none)
};

/// Known truth of a simulated session.
struct GroundTruth {
  Pose X;                             ///< hand_T_camera (eye-in-hand) or base_T_camera (eye-to-hand)
  std::optional<Pose> Y;              ///< by-product: base_T_target (eye-in-hand) or hand_T_target (eye-to-hand)
  std::optional<double> time_offset;  ///< seconds, of a simulated robot stream
};

/// What an import assumed about the files it read (`hec import` records it under "import"), so
/// that the input doctor tests the conventions next to these.
struct ImportRecord {
  std::string format;  ///< visp, moveit, csv, tum
  struct Side {
    std::string file;             ///< as given on the command line
    RotationConvention rotation;  ///< how the file writes its rotations
    std::string unit;             ///< the file's length unit ("m", "mm"; "" when it has none)
    std::string poses;            ///< the transform the file holds: base_T_hand, target_T_camera, ...
  };
  Side robot, camera;
};

/// One correction that `hec fix` made to a session (kept in the session, in order).
struct SessionCorrection {
  std::vector<std::string> options;  ///< the options of hec fix, e.g. {"--invert-robot"}
  std::string description;           ///< what changed, in words
};

/// A whole session file in memory.
struct Session {
  std::string length_unit = "mm";  ///< "m" or "mm"
  Setup setup = Setup::eye_in_hand;
  std::optional<std::string> robot_model;  ///< robot.model
  std::optional<CameraInfo> camera;
  std::optional<TargetInfo> target;
  std::vector<SessionFrame> frames;
  /// Robot poses on the robot's clock (robot_stream in the file), times increasing; empty when
  /// every frame holds its own hand pose.
  std::vector<StreamSample> robot_stream;
  std::optional<GroundTruth> ground_truth;
  std::optional<ImportRecord> import;          ///< "import": what the import assumed
  std::vector<SessionCorrection> corrections;  ///< "corrections": what hec fix changed
  std::string extra;                           ///< unknown top-level fields as a JSON object text
};

/// How many points a target of this description has (chessboard: cols x rows inner corners,
/// apriltag: 4 tag corners); 0 when the type is not one of those.
std::size_t target_point_count(const TargetInfo& target);

/// The target's points in its frame (session unit), in the order of a frame's `corners`
/// (docs/session-format.md); empty when the type is not one target_point_count knows.
std::vector<Vector3<double>> target_points(const TargetInfo& target);

/// The mean of the target's points (a chessboard's centre, in the frame of its first inner
/// corner): where a camera aimed at the target looks. Zero when it has no points.
Vector3<double> target_centre(const TargetInfo& target);

/// The image criterion's inputs from a session: every frame's corners, the target's points and
/// the camera's intrinsics (the robot accuracy left to be estimated). Empty, with `why_not`
/// saying what is missing, when the session has no frame with corners, no target or no
/// intrinsics, or has a robot stream (whose frames are calibrated on their poses).
std::optional<ImageCriterion> image_criterion(const Session& session, std::string& why_not);

/// What the refinement is asked to fit (`hec calibrate --criterion`, the page's options).
struct CriterionRequest {
  enum class Kind { pose, image, automatic } kind = Kind::pose;
  std::optional<PoseAccuracy> robot_accuracy;  ///< the hand corrections' prior; empty: estimate it
  bool refine_intrinsics = false;
  /// With robot_accuracy empty: keep the corrections at the estimated accuracy only when they
  /// predict the session's held-out frames better than the hand poses taken as exact ("auto");
  /// false: keep them ("estimated").
  bool hand_corrections_by_held_out_frames = true;
};

/// The criterion a request gets on this session: the image criterion when it is asked for
/// (image or automatic) and the session has its inputs, otherwise none (the pose criterion;
/// with kind pose, refine_intrinsics is ignored). `note` says why when the image criterion was asked for explicitly
/// (kind image, or refine_intrinsics) and cannot be used; `asked_by` names who asked in it.
std::optional<ImageCriterion> choose_criterion(const Session& session, const CriterionRequest& request,
                                               std::string& note, std::string_view asked_by);

/// How the session's rotations were read: its import's record, or hec's own quaternions.
ReadConventions read_conventions(const Session& session);

/// The input doctor's options for a session: its read conventions and unit; no pairing shift for
/// a robot stream (the time offset stands in for it).
DiagnosisOptions diagnosis_options(const Session& session);

/// The session with a correction applied (hec.diagnose's order: rotations re-read, poses
/// inverted, translations scaled, camera side shifted, setup changed), to every pose of the
/// frames and the robot stream. A camera shift moves each frame's camera pose with its image,
/// corners and detection; a camera length scale also scales target.square (the camera poses'
/// lengths come from it). The import record follows the rotations and poses it now holds, and
/// the correction is appended to `corrections`. Throws SessionError when it is empty or
/// invalid (a scale not positive and finite, a shift beyond the frames).
Session apply_correction(const Session& session, const InputCorrection& correction);

/// The options of `hec fix` that make a correction: "--invert-robot", "--robot-rotation", "xyzw", ...
std::vector<std::string> fix_options(const InputCorrection& correction);

/// The correction that fix_options wrote (the options of a finding's `fix_options`). Throws
/// SessionError naming the option it cannot read.
InputCorrection correction_from_options(const std::vector<std::string>& options);

/// Where `hec fix` writes the corrected session: "dir/name.json" -> "dir/name-fixed.json".
std::string fixed_session_path(std::string_view session_path);

/// The whole command line that writes the corrected session next to the input:
/// "hec fix 'in.json' -o 'in-fixed.json' --invert-robot" (paths quoted for a POSIX shell when needed).
std::string fix_command(const InputCorrection& correction, std::string_view session_path);

// ---- One calibration request for every front end (request.cpp) ----

/// A rotation and a length given together (a tolerance, an accuracy): the length in
/// `length_unit`, or in the session's when that is empty.
struct RotationAndLength {
  double rotation_deg = 0, length = 0;
  std::string length_unit;
};

/// Everything a calibration of a session is asked for, as the command line, the page and Python
/// give it (calibration_request_fields).
struct CalibrationRequest {
  CalibrationOptions options;                  ///< its tolerance follows from `tolerance` on the session
  std::optional<RotationAndLength> tolerance;  ///< empty: 0.1 deg and 1 mm
  /// The tolerance at the working points (options.points): the length and its unit ("" for the
  /// session's).
  std::optional<std::pair<double, std::string>> point_tolerance;
  /// A stored result (`hec calibrate --json`) as a prior on X, with a re-mount's spread added to
  /// its covariance (1 sigma per axis; empty: none). Under the pose criterion.
  std::optional<StoredCalibration> prior;
  std::optional<RotationAndLength> prior_spread;
  StreamOptions stream;
  CriterionRequest criterion;
  std::string session_name = "SESSION.json";  ///< the session's file in the input doctor's fix command lines
};

/// One field of a request: its key (the page's options object, Python's keyword), its
/// command-line flag ("" when it has none), what it takes and what it does; how a command-line
/// word becomes JSON; a valid value other than the default, as JSON text.
struct RequestField {
  enum class Kind {
    number,      ///< a number
    integer,     ///< a whole number
    text,        ///< a string (or, in JSON, what the field also takes)
    switch_on,   ///< a flag that sets the field true
    switch_off,  ///< a flag that sets the field false
    points,      ///< a repeatable option: each word a point "x,y,z" (in JSON one or a list)
  };
  std::string_view key, flag, value, help;
  Kind kind;
  std::string_view sample;
};

/// Every field, in the order `hec calibrate --help` lists them.
std::span<const RequestField> calibration_request_fields();
/// The field of a key, or nullptr.
const RequestField* request_field(std::string_view key);

/// A request field that cannot be read or is not valid (as Ceres' Options::IsValid): the field's
/// key and what is wrong; what() is "key: message". Each front end names fields its own way: the
/// message names other fields as {key}, which message(name) spells with the front end's name.
class RequestError : public std::invalid_argument {
 public:
  RequestError(std::string field, const std::string& what);
  const std::string& field() const { return field_; }
  /// The message with every {key} spelt by `name` (the key itself when empty).
  std::string message(const std::function<std::string(std::string_view key)>& name = {}) const;
  /// "FIELD: message", the field and the keys in the message spelt by `name`.
  std::string describe(const std::function<std::string(std::string_view key)>& name) const;

 private:
  std::string field_, message_;
};

/// Reads a request from a JSON object of fields (all optional; null is the default) and validates
/// it. Throws RequestError naming the field, also for a key that is no field.
CalibrationRequest calibration_request_from_json(std::string_view json_text);

/// The first field of the request that is not valid, or nothing.
std::optional<RequestError> validate(const CalibrationRequest& request);

/// The request's calibration options on a session: the tolerance in its unit.
CalibrationOptions resolved_options(const Session& session, const CalibrationRequest& request);

/// Calibrates a session as asked: the criterion the session allows (and why not, in
/// image_fallback), a robot stream's time offset, the input doctor. Throws RequestError for a
/// request the session cannot take (a time offset without a robot stream), CalibrationError.
CalibrationResult calibrate_session(const Session& session, const CalibrationRequest& request,
                                    const Progress& progress = {});

/// The result JSON of a request's calibration (its options, its session name in the fixes).
std::string result_to_json(const CalibrationResult& result, const Session& session, const CalibrationRequest& request);

// ---- A stored calibration against new frames (check.cpp) ----

/// A stored calibration from a `hec calibrate --json` result: X, its covariance (X_covariance;
/// from an older result without it, `uncertainty` per axis without correlations) and the frames'
/// noise (frame_noise; without it, from the motions' residual RMS), lengths in its length_unit.
/// Throws SessionError naming the field.
StoredCalibration parse_stored_calibration(std::string_view json_text);

/// The stored calibration with its lengths in `length_unit`.
StoredCalibration in_unit(const StoredCalibration& stored, std::string_view length_unit);

/// check_calibration of the stored result (in any unit) against the session's frames. Throws
/// CalibrationError (invalid_input) when the setups differ or the session has a robot stream.
CheckResult check_session(const StoredCalibration& stored, const Session& session, const CheckOptions& options);

/// A check's options from a JSON object {"alpha": 0.05, "point": "x,y,z" | [x, y, z] | [...]}
/// (the page's and Python's), both optional. Throws RequestError naming the field.
CheckOptions check_options_from_json(std::string_view json_text);

/// The check's one plain sentence: "consistent: the stored hand_T_camera predicts the 5 new
/// frames within their noise (p = 0.41)" or "the camera has moved by about 1.6 mm and 0.3 deg
/// since the stored calibration (p = 0.0001): recalibrate".
std::string check_sentence(const CheckResult& result, Setup setup, std::string_view length_unit);

/// The check as JSON (docs/session-format.md, "The check"), lengths in `length_unit`.
std::string check_to_json(const CheckResult& result, const StoredCalibration& stored_in_unit,
                          const CheckOptions& options);

/// Parses and validates a session document. Throws SessionError.
Session parse_session(std::string_view json_text);

/// The session as pretty JSON with a stable field order; parse_session(to_json(s)) == s.
std::string to_json(const Session& session);

/// The frames as the calibration consumes them, in file order. With a robot stream, each
/// frame's hand pose is the stream at its time plus `time_offset` (seconds), frames the stream
/// does not cover (default gap: 5 periods) without a camera pose.
std::vector<Observation> observations(const Session& session, double time_offset = 0);

/// The frames of a session with a robot stream, as hec.stream takes them.
std::vector<TimedFrame> timed_frames(const Session& session);

/// Calibrates a session: calibrate() on its frames, or, with a robot stream, calibrate_stream()
/// (the time offset estimated unless `stream` gives it). Throws CalibrationError.
CalibrationResult calibrate_session(const Session& session, const CalibrationOptions& options = {},
                                    const StreamOptions& stream = {}, const Progress& progress = {});

/// The frames as a result saw them: with a robot stream, at the result's time offset.
std::vector<Observation> observations(const Session& session, const CalibrationResult& result);

/// The frames for the next-pose guidance: with a robot stream at the time offset that
/// calibrate_session estimates (at zero when that fails), otherwise as they are.
std::vector<Observation> observations_at_estimated_offset(const Session& session, const CalibrationOptions& options);

/// Builds session frames (index, poses) from observations, e.g. from the simulator.
std::vector<SessionFrame> frames_from_observations(const std::vector<Observation>& obs);

/// Metres per unit: 1 for "m", 0.001 for "mm". Throws SessionError for anything else.
double metres_per_unit(std::string_view length_unit);

/// The same session with every length (translations, target square, truth) in `length_unit`.
Session with_length_unit(const Session& session, std::string_view length_unit);

/// The default tolerance of a result, 0.1 deg and 1 mm, with the length in `length_unit`.
ResultTolerance default_tolerance(std::string_view length_unit);

/// Guidance options that follow from a session: lengths (fulcrum tolerance 2 mm, trocar
/// tolerance 0.5 mm) in its unit; the target point kept in view at a chessboard's centre; and,
/// with intrinsics and a chessboard, the whole board (with a square of white border) kept inside
/// the image.
GuidanceOptions guidance_defaults(const Session& session);

/// Name of the unknown X in files: "hand_T_camera" or "base_T_camera".
std::string_view x_name(Setup setup);
/// Name of the by-product Y in files: "base_T_target" or "hand_T_target".
std::string_view y_name(Setup setup);
/// Setup from its file spelling ("eye-in-hand" / "eye-to-hand").
std::optional<Setup> setup_from_string(std::string_view s);

/// The object printed by `hec calibrate --json` (docs/session-format.md plus by-product, residuals,
/// per-frame errors). Numbers round-trip exactly (shortest representation, up to 17 digits).
std::string result_to_json(const CalibrationResult& result, std::string_view length_unit);
/// The same, with the options that produced it under "options", and the input doctor's fixes as
/// `hec fix` command lines on `session_path`.
std::string result_to_json(const CalibrationResult& result, std::string_view length_unit,
                           const CalibrationOptions& options, std::string_view session_path = "SESSION.json");

/// The object `hec calibrate --json` prints when the data cannot be calibrated:
/// {"error": {"kind", "message"}, "findings": [...]} (the input doctor's, with their fixes).
std::string calibration_error_to_json(const CalibrationError& error, std::string_view session_path = "SESSION.json");

/// One line for people: the error's message and, when the input doctor found one, the likely
/// cause with its fix ("...; the likely cause: the robot poses look inverted ...: hec fix ...").
std::string describe_calibration_error(const CalibrationError& error, std::string_view session_path);

/// The object printed by `hec next-pose --json`: the best suggestion at the top level
/// (base_T_hand, predicted_uncertainty, current_uncertainty, camera_rotation_axis, instruction,
/// ...), the others under "alternatives".
std::string next_pose_to_json(const NextPose& next, Setup setup, std::string_view length_unit);

/// The transforms read back from a result object (result_to_json's output).
struct ResultTransforms {
  Setup setup = Setup::eye_in_hand;
  std::string length_unit = "mm";
  Pose X;                             ///< hand_T_camera or base_T_camera
  std::optional<Pose> Y;              ///< base_T_target or hand_T_target, when present
  std::optional<double> time_offset;  ///< seconds, when the result came from a robot stream
};

/// Parses a result object. Throws SessionError naming the field.
ResultTransforms parse_result(std::string_view json_text);

/// A pose as compact JSON `{"q":[w,x,y,z],"t":[x,y,z]}`.
std::string pose_to_json(const Pose& pose);

}  // namespace hec
