// Timing of the recorder's link requests and exposures: which took clearly longer than usual,
// and an exposure bracketed by joint readings that is taken again when its bracket was held up.
#pragma once
#include <deque>

#include "hw/capture/frame_source.hpp"
#include "hw/robot/robot_link.hpp"

namespace hec::hw {

/// Judges the duration of each timed step (a link request, a bracket of readings) against the
/// recent ones. A reading stamped with the middle of its request is uncertain by half the
/// request; one that took clearly longer than usual (the process or the link was held up) is
/// too uncertain.
class RoundTripJudge {
 public:
  /// `relative_slack`: a fraction of the median also allowed (for steps whose duration varies
  /// with what they wait for, such as a camera's next frame).
  explicit RoundTripJudge(double relative_slack = 0) : relative_slack_(relative_slack) {}
  /// True when `seconds` is at most 1 ms (and `relative_slack` of the median) above the median
  /// of the last 64 steps; true for the first 5, which set the median.
  bool usual(double seconds);

 private:
  static constexpr double slack = 1e-3;
  double relative_slack_;
  std::deque<double> recent_;
};

/// One exposure bracketed by joint readings: their average is the pose at the exposure while
/// the robot moves, as long as the exposure lies in the middle of the bracket.
struct Exposure {
  JointValues before{}, after{};
  bool exposed = false;  ///< false: the source has ended
  double seconds = 0;    ///< from the first reading's request to the second one's reply
};

/// Reads the joints, triggers the camera, reads the joints. A bracket clearly longer than the
/// recent ones leaves the exposure anywhere in it, so the averaged pose can be off by up to half
/// the motion across it: a live source exposes again, up to 4 times, and the last exposure is
/// kept (it is the one `source.retrieve()` gives). `retakes` counts the exposures taken again.
Exposure expose_bracketed(RobotLink& link, FrameSource& source, RoundTripJudge& judge, int& retakes);

}  // namespace hec::hw
