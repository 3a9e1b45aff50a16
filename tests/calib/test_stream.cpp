// Unsynchronised streams (hec.stream) on simulated recordings with a known time offset.
#include <doctest/doctest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

import hec;

using namespace hec;

namespace {
constexpr double deg = std::numbers::pi / 180;

struct Errors {
  double rotation_deg, translation;
};
Errors errors_of(const CalibrationResult& r, const SimulatedStream& s) {
  return {angle_between(r.X.q, s.hand_T_camera.q) / deg, (r.X.t - s.hand_T_camera.t).norm()};
}
}  // namespace

TEST_CASE("TMP explore") {
  for (double offset : {-0.2, -0.05, 0.0, 0.013, 0.2}) {
    StreamSimulationOptions o;
    o.seed = 1;
    o.time_offset = offset;
    const auto s = simulate_stream(o);
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    StreamOptions fixed;
    fixed.time_offset = offset;
    const auto rt = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand, {}, fixed);
    const auto e = errors_of(r, s), et = errors_of(rt, s);
    MESSAGE("offset " << offset << " est " << r.time_offset->seconds << " coarse " << r.time_offset->coarse_seconds
                      << " sigma " << r.time_offset->uncertainty.value_or(-1) << " err " << e.rotation_deg << " / "
                      << e.translation << " with truth " << et.rotation_deg << " / " << et.translation << "  1sig "
                      << r.uncertainty->rotation_deg << " / " << r.uncertainty->translation << " t " << secs << " s frames "
                      << s.frames.size());
    CHECK(std::abs(r.time_offset->seconds - offset) < 1e-3);
  }
}
