// The recorder's bracketed exposure: an exposure whose bracket of joint readings was held up is
// taken again from a live camera (and only from one), at most 4 times, and the kept exposure is
// the last one triggered.
#include <doctest/doctest.h>

#include <chrono>
#include <thread>

#include "hw/capture/exposure.hpp"

using namespace hec::hw;

namespace {

/// A robot whose joint 1 counts the readings; `hold_ms` delays the readings from `hold_from` on.
class CountingLink final : public RobotLink {
 public:
  int readings = 0, hold_from = -1, hold_until = 1 << 30;
  int hold_ms = 0;
  std::string name() const override { return "counting link"; }
  JointValues read_joints() override {
    if (readings >= hold_from && readings < hold_until && hold_from >= 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(hold_ms));
    JointValues q{};
    q[0] = readings++;
    return q;
  }
  std::pair<RobotState, RobotError> read_status() override { return {}; }
  void move_to(const JointValues&) override {}
  JointValues read_sim_truth() override { return {}; }
  SimWorld read_sim_world() override { return {}; }
  int retries() const override { return 0; }
  int rejected_frames() const override { return 0; }
};

class CountingSource final : public FrameSource {
 public:
  explicit CountingSource(bool live) : live_(live) {}
  int triggers = 0;
  bool trigger() override { return ++triggers, true; }
  cv::Mat retrieve() override { return {}; }
  bool live() const override { return live_; }

 private:
  bool live_;
};

/// A recorder's exposure set-up after five quick brackets (the judge's first median), with the
/// retakes and triggers counted from there.
struct WarmedUp {
  CountingLink link;
  CountingSource source;
  RoundTripJudge judge{0.25};
  int retakes = 0;
  explicit WarmedUp(bool live) : source(live) {
    for (int k = 0; k < 5; ++k) expose_bracketed(link, source, judge, retakes);
    retakes = 0;
    source.triggers = 0;
  }
  /// Holds up the readings from the next one on, for `count` readings.
  void hold(int ms, int count = 1 << 20) {
    link.hold_from = link.readings;
    link.hold_until = link.readings + count;
    link.hold_ms = ms;
  }
  Exposure expose() { return expose_bracketed(link, source, judge, retakes); }
};

}  // namespace

TEST_CASE("a held-up bracket is exposed again from a live camera, and the last exposure is kept") {
  WarmedUp r(true);
  r.hold(100, 1);  // the next bracket's first reading
  const Exposure e = r.expose();
  CHECK(r.retakes >= 1);
  CHECK(r.source.triggers == 1 + r.retakes);
  CHECK(e.seconds < 0.1);  // not the held-up bracket
  // The kept readings are the last two: the readings of the last trigger's bracket.
  CHECK(e.after[0] == r.link.readings - 1);
  CHECK(e.before[0] == r.link.readings - 2);
}

TEST_CASE("a held-up bracket of a file or folder source is kept: exposing again would skip an image") {
  WarmedUp r(false);
  r.hold(100);
  const Exposure e = r.expose();
  CHECK(r.retakes == 0);
  CHECK(r.source.triggers == 1);
  CHECK(e.seconds >= 0.1);
}

TEST_CASE("a link that stays slow costs at most 4 exposures again per frame") {
  WarmedUp r(true);
  r.hold(30);  // every reading from here on
  r.expose();
  CHECK(r.retakes == 4);
  CHECK(r.source.triggers == 5);
}

TEST_CASE("the judge: the first 5 steps set the median; 1 ms and the relative slack above it are usual") {
  RoundTripJudge judge(0.25);
  for (int k = 0; k < 5; ++k) CHECK(judge.usual(0.010));
  CHECK(judge.usual(0.010 * 1.25 + 0.0009));
  CHECK_FALSE(judge.usual(0.010 * 1.25 + 0.0011));
  RoundTripJudge strict;
  for (int k = 0; k < 5; ++k) CHECK(strict.usual(0.010));
  CHECK(strict.usual(0.0109));
  CHECK_FALSE(strict.usual(0.0111));
}
