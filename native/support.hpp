// Shared pieces of the `hec` commands: exit codes, one-line failures, file I/O (atomic writes),
// progress on stderr, pose formatting. Include this header LAST (it imports hec modules, and
// with clang-19 + libstdc++ every #include must come before the first import).
#pragma once
#include <chrono>
#include <stdexcept>
#include <string>
#include <string_view>

import hec;
import hec.session;

namespace hec::cli {

/// Exit status of `hec` (docs/cli.md).
enum ExitCode : int {
  exit_ok = 0,
  exit_usage = 1,             ///< bad command line
  exit_bad_input = 2,         ///< malformed input file
  exit_cannot_calibrate = 3,  ///< the data cannot determine the answer
  exit_io = 4,                ///< cannot read or write a file
  exit_internal = 5,          ///< unexpected internal error
  exit_inconsistent = 6,      ///< `hec check`: the stored calibration does not fit the new frames
};

/// A command's failure: printed as one line `hec: <message>` on stderr, exit with `code`.
class Failure : public std::runtime_error {
 public:
  Failure(int code, const std::string& message) : std::runtime_error(message), code_(code) {}
  int code() const { return code_; }

 private:
  int code_;
};

/// The whole file as bytes. Throws Failure(exit_io) naming the path.
std::string read_file(const std::string& path);

/// Writes `content` to a temporary file in the same folder, fsyncs it and renames it over
/// `path`, so a crash never leaves half a file. Throws Failure(exit_io).
void write_file_atomic(const std::string& path, std::string_view content);

/// Reads and parses a session file; errors are prefixed with the path. Throws Failure.
Session load_session(const std::string& path);

/// Progress on stderr for long runs: silent during the first second, then at most one line a
/// second (stage and 10 % step).
class ProgressPrinter {
 public:
  explicit ProgressPrinter(std::string prefix = "hec");
  void operator()(std::string_view stage, double fraction);
  /// As a hec::Progress callback (holds a reference to this printer).
  Progress callback();

 private:
  std::string prefix_;
  std::chrono::steady_clock::time_point start_, last_print_;
  std::string last_stage_;
  int last_step_ = -1;
};

/// A rotation and a length given together on the command line as "ROT_DEG,LENGTH" (tolerances,
/// step limits). LENGTH may end in "mm" or "m"; a plain number is in `length_unit`. The result
/// is in degrees and in `length_unit`. Throws Failure(exit_usage) naming `option`.
struct RotationLength {
  double rotation_deg = 0, length = 0;
};
RotationLength parse_rotation_length(const std::string& text, std::string_view option, std::string_view length_unit);

/// Three numbers "x,y,z". Throws Failure(exit_usage) naming `option`.
Vector3<double> parse_vector3(const std::string& text, std::string_view option);

/// Guidance options from the command line's words on top of the session's defaults
/// (guidance_defaults): `fulcrum` is auto, none or x,y,z (base frame, session unit);
/// `target_point` x,y,z in the target frame, or "" for the default; the fulcrum tolerance in mm.
GuidanceOptions guidance_options_for(const Session& s, const std::string& fulcrum, const std::string& target_point,
                                     double fulcrum_tolerance_mm);

/// Sets one field of a frame's extra fields (`value` is JSON text), keeping the others.
void set_frame_extra(SessionFrame& f, std::string_view key, std::string_view value);

/// The verdict with its reasons and notes, several lines (each ends in a newline); the input
/// doctor's findings with their `hec fix` command lines on `session_path`.
std::string describe_quality(const QualityReport& quality, Setup setup, std::string_view length_unit,
                             std::string_view session_path = "SESSION.json");

/// The findings: alarming ones as "  - text", the others as "  note: text", each with its fixes.
std::string describe_findings(const QualityReport& quality, std::string_view session_path);

/// A Failure (exit 3) for data that cannot be calibrated: the reason and, when the input doctor
/// found one, the likely cause and its fix, on one line. With `json`, the error object
/// (calibration_error_to_json) goes to stdout first.
Failure cannot_calibrate(const CalibrationError& error, std::string_view session_path, bool json);

/// Multi-line readable description of a pose (quaternion, axis-angle, Euler, 4x4 matrix).
std::string describe_pose(const Pose& pose, std::string_view length_unit, std::string_view indent);

}  // namespace hec::cli
