// hec.diagnose: the input doctor. Before the solve, it tests the session as given against the
// mistakes users make when they export poses (inverted poses, the other setup, rotations
// transposed or written in another convention, lengths in other units, camera poses paired with
// the wrong robot poses) and names the one the data support.
//
// It needs no solve: a session that fits A X = X B has invariants of its own (Daniilidis 1999,
// section 3; Chen 1991). For every motion pair the robot's and the camera's rotation angles agree
// (R_A = R_X R_B R_X^T is a conjugation); one rotation R_X maps every camera rotation axis onto
// the robot's; the translations agree up to one length factor, (R_A - I) t_X + t_A = f R_X t_B; and
// the target lies in front of the camera. Each reading of the data (the session as given, and as
// it would be after each correction) is fitted by those three equations alone, in closed form;
// the reading that fits best by far, when it is not the session as given, is the finding.
module;
#include <optional>
#include <span>
#include <string>
#include <vector>
export module hec.diagnose;

export import hec.observation;
export import hec.convention;

export namespace hec {

/// How one side's rotations are to be read again.
struct RotationFix {
  enum class Kind {
    inverse,  ///< each rotation is the inverse of the one given (a transposed matrix), translation kept
    reread,   ///< the numbers were written in convention `as`, not in the one they were read with
  };
  Kind kind = Kind::inverse;
  RotationConvention as;
  friend bool operator==(const RotationFix&, const RotationFix&) = default;
};

/// A correction of a session's poses, as `hec fix` applies it, in this order: rotations re-read,
/// poses inverted, translations scaled, camera poses shifted, the setup changed.
struct InputCorrection {
  std::optional<RotationFix> robot_rotation, camera_rotation;
  bool invert_robot = false;                               ///< the robot poses given are hand_T_base
  bool invert_camera = false;                              ///< the camera poses given are target_T_camera
  double robot_length_scale = 1, camera_length_scale = 1;  ///< translations multiplied by these
  /// Frame i (in file order) takes the camera pose of frame i + camera_shift; frames left without
  /// one have none.
  int camera_shift = 0;
  std::optional<Setup> setup;  ///< the setup the session really has

  bool empty() const { return *this == InputCorrection{}; }
  friend bool operator==(const InputCorrection&, const InputCorrection&) = default;
};

/// How a session's rotations were read when it was made (what an import recorded); hec's own
/// files hold quaternions scalar first.
struct ReadConventions {
  RotationConvention robot = session_rotation_convention;
  RotationConvention camera = session_rotation_convention;
  /// The session holds the inverse of what the file wrote (an import of hand_T_base or of
  /// target_T_camera): rotations are re-read in the file's frame.
  bool robot_inverted = false, camera_inverted = false;
};

/// A robot pose (base_T_hand as given) with the robot's part of a correction applied.
Pose corrected_robot_pose(const Pose& base_T_hand, const InputCorrection& c, const ReadConventions& read);
/// A camera pose (camera_T_target as given) with the camera's part of a correction applied (not
/// the shift, which moves poses between frames).
Pose corrected_camera_pose(const Pose& camera_T_target, const InputCorrection& c, const ReadConventions& read);
/// The frames (file order) with a correction applied, shift included. Every frame is kept, with
/// the index it had; frames the shift leaves without a camera pose have none.
std::vector<Observation> apply_correction(std::span<const Observation> frames, const InputCorrection& c,
                                          const ReadConventions& read);

/// What the doctor found. Codes (docs/cli.md, "The input doctor"): robot_poses_inverted,
/// camera_poses_inverted, setup_mismatch, robot_rotation_convention, camera_rotation_convention,
/// length_scale_mismatch, pairing_shift (alarming), and input_unchecked (a note: too little to tell).
struct InputFinding {
  std::string code;
  std::string summary;  ///< one clause: "the robot poses look inverted (hand_T_base given as base_T_hand)"
  std::string text;     ///< what was seen, in numbers, and what the fix does
  bool alarming = true;
  InputCorrection fix;                       ///< the whole correction the data support (empty for notes)
  std::vector<InputCorrection> other_fixes;  ///< corrections the data cannot tell from `fix`
  std::optional<double> factor;              ///< length: camera translations over the robot's
  std::optional<int> shift;                  ///< pairing: the camera shift that fits
};

/// One reading of the data and how well it fits the invariants of A X = X B.
struct ReadingFit {
  InputCorrection correction;        ///< the reading: the session with this correction applied
  std::string description;           ///< "as given", "robot poses inverted or the other setup", ...
  std::size_t motions = 0;           ///< relative motions compared
  double angle_residual_deg = 0;     ///< median |angle(A) - angle(B)| (needs no X)
  double rotation_residual_deg = 0;  ///< median rotation residual of the best R_X (per frame, then over frames)
  double translation_residual = 0;   ///< median translation residual over the motions' translation size
  double length_factor = 1;          ///< camera translations over the robot's
  double length_factor_sigma = 0;    ///< its one-sigma (jackknife over frames)
  double target_in_front = 0;        ///< share of frames whose target lies in front of the camera (z > 0)
  Pose X, Y;                         ///< the reading's X and Y (lengths in the robot's unit)
  double score = 0;                  ///< the misfit the readings are ranked by (lower is better)
};

struct DiagnosisOptions {
  bool enabled = true;
  ReadConventions read;  ///< how the session's rotations were read (the import's record)
  /// Look for camera poses paired with the wrong robot poses (off for robot streams, whose time
  /// offset covers it).
  bool test_pairing_shift = true;
  int max_shift = 5;
  /// Metres per unit of the session's lengths (0: unknown): which side of a length mismatch to
  /// scale is chosen by whose positions fit the unit.
  double metres_per_unit = 0;
  std::string length_unit;  ///< its name, for the texts ("" when unknown)
};

struct InputDiagnosis {
  std::vector<InputFinding> findings;  ///< alarming ones first
  std::vector<ReadingFit> readings;    ///< as given first, then the best alternatives
  bool checked = false;                ///< enough motions to test the readings against each other
  /// True when the session as given fits: its rotations, translations and length factor.
  bool fits_as_given = false;
  bool alarming() const;
  /// The first alarming finding, if any.
  const InputFinding* most_likely_cause() const;
};

/// Tests the frames (file order, as the session holds them) against the mistakes above. Frames
/// without a camera pose are kept for the pairing shift. Deterministic.
InputDiagnosis diagnose_input(std::span<const Observation> frames, Setup setup, const DiagnosisOptions& options = {});

/// The other setup.
constexpr Setup other_setup(Setup s) { return s == Setup::eye_in_hand ? Setup::eye_to_hand : Setup::eye_in_hand; }

}  // namespace hec
