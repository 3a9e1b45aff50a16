// hec.stream: unsynchronised streams. The robot reports poses at its own rate and clock, the
// camera delivers frames at another, stamped by a clock that is off by an unknown time offset.
// A frame's hand pose is the robot stream interpolated (screw-linear, ScLERP) at the frame's
// time plus the offset; the offset is found from the correlation of the two angular speeds,
// then refined as one more unknown of the joint refinement (as in Furrer et al., FSR 2017, who
// estimate it for hand-eye calibration; here by the profile of the refinement's cost).
module;
#include <optional>
#include <span>
#include <vector>
export module hec.stream;

export import hec.calibrate;

export namespace hec {

/// One pose of the robot stream, on the robot's clock.
struct StreamSample {
  double time = 0;  ///< seconds, increasing along the stream
  Pose base_T_hand;
  std::vector<double> joints;  ///< joint values when the robot reports them (may be empty)
};

/// One camera frame, on the camera's clock.
struct TimedFrame {
  int index = 0;
  double time = 0;                      ///< seconds (camera clock)
  std::optional<Pose> camera_T_target;  ///< empty: pattern not found
};

/// Median spacing of the stream's time stamps (0 for fewer than 2 samples).
double stream_period(std::span<const StreamSample> stream);

/// The default largest gap between two stream samples to interpolate across: 5 periods.
double default_max_gap(std::span<const StreamSample> stream);

/// The hand pose at robot time `t`: ScLERP between the samples around it. Empty outside the
/// stream or between samples more than `max_gap` apart. Precondition: times increasing.
std::optional<Pose> interpolate_stream(std::span<const StreamSample> stream, double t, double max_gap);

/// The frames as the calibration consumes them: the hand pose of each is the stream at
/// `time + time_offset` (the image stamped t was taken when the robot clock read t + offset).
/// A frame that the stream does not cover (outside it, or in a gap) gets no camera pose, so
/// the calibration skips it like a frame without the pattern; its index goes to `uncovered`.
std::vector<Observation> stream_observations(std::span<const StreamSample> stream, std::span<const TimedFrame> frames,
                                             double time_offset, double max_gap, std::vector<int>* uncovered = nullptr);

/// Correlation of the robot's and the camera's angular speed over a range of time offsets.
/// The camera's speed between two consecutive frames with the pattern, and the robot's over the
/// same two instants shifted by the offset, are the same rotation angle for a rigid mount (the
/// two motions of A X = X B turn by the same angle); their Pearson correlation peaks at the offset.
struct SpeedCorrelation {
  std::vector<double> offsets;      ///< seconds, evenly spaced over [-max_offset, max_offset]
  std::vector<double> correlation;  ///< Pearson correlation at each offset (NaN where too few pairs)
  double best_offset = 0;           ///< peak, refined by a parabola through its neighbours
  double peak = 0;                  ///< correlation at the peak
  std::size_t speed_pairs = 0;      ///< consecutive camera frames used
  double camera_speed_rms_deg = 0;  ///< RMS angular speed of the camera, deg/s
};

/// The correlation curve. Throws CalibrationError (degenerate) when the camera does not turn
/// (RMS angular speed below 0.5 deg/s) or fewer than 10 pairs of consecutive frames with the
/// pattern exist.
SpeedCorrelation correlate_angular_speed(std::span<const StreamSample> stream, std::span<const TimedFrame> frames,
                                         double max_offset, double max_gap);

struct StreamOptions {
  std::optional<double> time_offset;  ///< seconds; empty: estimate it
  double max_offset = 1.0;            ///< the estimate is searched in [-max_offset, max_offset]
  std::optional<double> max_gap;      ///< seconds; empty: default_max_gap(stream)
};

/// Calibrates from a robot stream and timed camera frames: with a given offset, calibrate() on
/// the interpolated frames; otherwise the offset is estimated first (coarse: the angular-speed
/// correlation; fine: the minimum of the joint refinement's cost over the offset, X and Y
/// re-optimised at each offset, on the frames the linear robust estimate kept). The result's
/// time_offset holds the offset and its one-sigma (from the cost's curvature), and the
/// uncertainty of X includes what the offset's uncertainty adds. Throws CalibrationError.
CalibrationResult calibrate_stream(std::span<const StreamSample> stream, std::span<const TimedFrame> frames,
                                   Setup setup, const CalibrationOptions& calibration = {},
                                   const StreamOptions& options = {}, const Progress& progress = {});

}  // namespace hec
