#include "hw/capture/exposure.hpp"

#include <algorithm>
#include <chrono>
#include <vector>

namespace hec::hw {

bool RoundTripJudge::usual(double seconds) {
  bool ok = true;
  if (recent_.size() >= 5) {
    std::vector<double> sorted(recent_.begin(), recent_.end());
    std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
    const double median = sorted[sorted.size() / 2];
    ok = seconds <= median * (1 + relative_slack_) + slack;
  }
  recent_.push_back(seconds);  // also the slow ones: a link that becomes slower is followed
  if (recent_.size() > 64) recent_.pop_front();
  return ok;
}

Exposure expose_bracketed(RobotLink& link, FrameSource& source, RoundTripJudge& judge, int& retakes) {
  auto once = [&] {
    Exposure e;
    const auto t0 = std::chrono::steady_clock::now();
    e.before = link.read_joints();
    e.exposed = source.trigger();
    e.after = link.read_joints();
    e.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return e;
  };
  Exposure e = once();
  for (int n = 1; e.exposed && source.live() && !judge.usual(e.seconds) && n < 5; ++n, ++retakes) e = once();
  return e;
}

}  // namespace hec::hw
