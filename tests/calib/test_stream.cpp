// Unsynchronised streams (hec.stream) on simulated recordings with a known time offset: the
// interpolation against exact screw motions, the offset against the simulator's, X against the
// error obtained with the true offset, and the refusals.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

import hec;

using namespace hec;

namespace {

/// 100 x rotation error in degrees + translation error in mm (as in the guidance tests).
double error_of(const CalibrationResult& r, const SimulatedStream& s) {
  return 100 * angle_between(r.X.q, s.hand_T_camera.q) / deg + (r.X.t - s.hand_T_camera.t).norm();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

StreamSimulationOptions short_recording(std::uint64_t seed, double offset) {
  StreamSimulationOptions o;
  o.seed = seed;
  o.time_offset = offset;
  o.duration = 12;  // 300 images at 25 Hz, 1200 robot poses at 100 Hz
  return o;
}
}  // namespace

TEST_CASE("ScLERP between stream samples is exact on a screw motion; gaps and the outside give nothing") {
  // A constant twist: H(t) = H0 * exp(t * xi), sampled every 10 ms.
  const Pose H0{Quat::from_axis_angle(Vector3<double>(0.2, -0.5, 0.8), 0.7), Vector3<double>(400, -30, 250)};
  const DualQuat D0 = DualQuat::from_transform(H0);
  const DualQuat step = DualQuat::from_transform(
      Pose{Quat::from_axis_angle(Vector3<double>(0.6, 0.3, -0.2), 0.35), Vector3<double>(12, -4, 7)});
  auto truth = [&](double t) { return (D0 * step.pow(t)).normalized().to_transform(); };
  std::vector<StreamSample> stream;
  for (int j = 0; j <= 100; ++j) stream.push_back({0.01 * j, truth(0.01 * j), {}});
  for (double t : {0.0, 0.0031, 0.25, 0.5049, 0.999, 1.0}) {
    const auto H = interpolate_stream(stream, t, 0.05);
    REQUIRE(H);
    CHECK(angle_between(H->q, truth(t).q) < 1e-12);
    CHECK((H->t - truth(t).t).norm() < 1e-9);
  }
  CHECK_FALSE(interpolate_stream(stream, -0.001, 0.05));
  CHECK_FALSE(interpolate_stream(stream, 1.0001, 0.05));
  stream.erase(stream.begin() + 40, stream.begin() + 50);  // a 110 ms gap
  CHECK_FALSE(interpolate_stream(stream, 0.45, 0.05));
  CHECK(interpolate_stream(stream, 0.45, 0.2));
  CHECK(stream_period(stream) == doctest::Approx(0.01));
  CHECK(default_max_gap(stream) == doctest::Approx(0.05));
}

TEST_CASE("offsets from -200 to +200 ms are found within 1 ms, and X as well as with the true offset" *
          doctest::test_suite("study")) {
  std::vector<double> ratio, z;
  for (double offset : {-0.2, -0.0437, 0.0, 0.0915, 0.2}) {
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      CAPTURE(offset);
      CAPTURE(seed);
      const SimulatedStream s = simulate_stream(short_recording(seed, offset));
      const CalibrationResult r = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand);
      REQUIRE(r.time_offset);
      REQUIRE(r.time_offset->estimated);
      REQUIRE(r.time_offset->uncertainty);
      CHECK(std::abs(r.time_offset->seconds - offset) < 1e-3);
      z.push_back((r.time_offset->seconds - offset) / *r.time_offset->uncertainty);
      StreamOptions given;
      given.time_offset = offset;
      const CalibrationResult t = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand, {}, given);
      CHECK_FALSE(t.time_offset->estimated);
      ratio.push_back(error_of(r, s) / error_of(t, s));
    }
  }
  double zz = 0;
  for (double v : z) zz += v * v;
  const double rms_z = std::sqrt(zz / double(z.size()));
  MESSAGE("20 recordings: median error ratio (estimated / true offset) " << median(ratio)
                                                                         << ", RMS of offset error / sigma " << rms_z);
  CHECK(median(ratio) <= 1.1);
  // The one-sigma is honest: the errors are about that size, neither far smaller nor larger.
  CHECK(rms_z > 0.4);
  CHECK(rms_z < 2.0);
}

TEST_CASE("zero offset is found as zero; robot pose spikes in the stream are still rejected") {
  StreamSimulationOptions o = short_recording(7, 0.0);
  o.spike_fraction = 0.01;  // 12 spiked robot poses, each spoiling the images next to it
  const SimulatedStream s = simulate_stream(o);
  const CalibrationResult r = calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand);
  CHECK(std::abs(r.time_offset->seconds) < 1e-3);
  CHECK(std::abs(r.time_offset->seconds) < 4 * *r.time_offset->uncertainty);
  // The images whose interpolated hand pose carries at least half a spike (1 deg, 2.5 mm).
  int spoiled = 0;
  for (const auto& f : s.frames) {
    double weight = 0;
    for (int j : s.spike_samples)
      weight = std::max(weight, 1 - std::abs(f.time - s.robot_stream[std::size_t(j)].time) / 0.01);
    if (weight < 0.5) continue;
    ++spoiled;
    CHECK(std::find(r.frames_rejected.begin(), r.frames_rejected.end(), f.index) != r.frames_rejected.end());
  }
  CHECK(spoiled >= 2);
  CHECK(angle_between(r.X.q, s.hand_T_camera.q) / deg < 0.02);
  CHECK((r.X.t - s.hand_T_camera.t).norm() < 0.1);
}

TEST_CASE("streams without motion, or without frames, are refused with the reason") {
  StreamSimulationOptions o = short_recording(3, 0.05);
  o.still = true;
  const SimulatedStream s = simulate_stream(o);
  try {
    calibrate_stream(s.robot_stream, s.frames, Setup::eye_in_hand);
    FAIL("expected a CalibrationError");
  } catch (const CalibrationError& e) {
    CHECK(e.kind() == CalibrationError::Kind::degenerate);
    CHECK(std::string(e.what()).find("hardly turns") != std::string::npos);
  }
  const SimulatedStream m = simulate_stream(short_recording(3, 0.05));
  std::vector<TimedFrame> few(m.frames.begin(), m.frames.begin() + 5);
  CHECK_THROWS_AS(calibrate_stream(m.robot_stream, few, Setup::eye_in_hand), CalibrationError);
  // A given offset far outside the stream leaves no frame covered.
  StreamOptions away;
  away.time_offset = 100;
  CHECK_THROWS_AS(calibrate_stream(m.robot_stream, m.frames, Setup::eye_in_hand, {}, away), CalibrationError);
}

TEST_CASE("frames outside the stream are skipped and reported") {
  const SimulatedStream s = simulate_stream(short_recording(5, 0.1));
  std::vector<TimedFrame> frames = s.frames;
  frames.push_back({9000, s.robot_stream.back().time + 5, frames.back().camera_T_target});  // after the stream
  StreamOptions given;
  given.time_offset = 0.1;
  const CalibrationResult r = calibrate_stream(s.robot_stream, frames, Setup::eye_in_hand, {}, given);
  REQUIRE(r.frames_uncovered.size() == 1);
  CHECK(r.frames_uncovered[0] == 9000);
  CHECK(std::find(r.frames_skipped.begin(), r.frames_skipped.end(), 9000) != r.frames_skipped.end());
}

TEST_CASE("gaps in the stream beside frames: those frames leave the offset's refinement, the rest calibrates") {
  // Samples missing for 0.07 s (7 periods, more than the largest gap interpolated across) at
  // several places: a frame right next to a gap has stream poses at the ends of its refinement
  // window (+-0.1 s) but not all through it.
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    CAPTURE(seed);
    const SimulatedStream s = simulate_stream(short_recording(seed, 0.04));
    std::vector<StreamSample> gappy;
    for (const auto& sample : s.robot_stream) {
      const double phase = std::fmod(sample.time, 2.0);
      if (!(phase > 1.0 && phase < 1.07)) gappy.push_back(sample);
    }
    REQUIRE(gappy.size() < s.robot_stream.size());
    const CalibrationResult r = calibrate_stream(gappy, s.frames, Setup::eye_in_hand);
    REQUIRE(r.time_offset);
    CHECK(std::abs(r.time_offset->seconds - 0.04) < 0.002);
    CHECK(!r.frames_uncovered.empty());
  }
}
