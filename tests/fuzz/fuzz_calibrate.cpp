// Fuzz target: the pipeline hec::calibrate (modules/calib/calibrate.cppm) fed with arbitrary
// poses, finite and non-finite. The first bytes choose the setup, method, refinement and the
// number of frames (at most 24, so one run stays fast); every number then comes from one
// selector byte: small values, extremes (1e308, denormals, NaN, infinities) or 8 raw bytes.
// calibrate must throw CalibrationError or return finite transforms with unit quaternions; so
// must the next-pose guidance (hec.guidance) on the same frames, when flag bit 6 asks for it,
// and calibrate_stream (hec.stream) with the hand poses as a robot stream, when bit 7 does.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <vector>

import hec.calibrate;
import hec.guidance;
import hec.stream;

namespace {
struct Reader {
  const std::uint8_t* data;
  std::size_t size, pos = 0;
  std::uint8_t byte() { return pos < size ? data[pos++] : 0; }
  double number() {
    const std::uint8_t sel = byte();
    if (sel < 160) return (static_cast<double>(sel) - 80.0) / 16.0;  // -5 .. 5, steps of 1/16
    switch (sel) {
      case 160:
        return 1e308;
      case 161:
        return -1e308;
      case 162:
        return std::numeric_limits<double>::denorm_min();
      case 163:
        return 4.9e-320;
      case 164:
        return std::numeric_limits<double>::quiet_NaN();
      case 165:
        return std::numeric_limits<double>::infinity();
      case 166:
        return -std::numeric_limits<double>::infinity();
      case 167:
        return 1e-12;
      case 168:
        return 1e12;
      case 169:
        return std::numeric_limits<double>::epsilon();
      default:
        break;
    }
    if (sel < 240) return (static_cast<double>(sel) - 200.0) * 25.0;  // -1000 .. 975
    std::uint8_t raw[8] = {};
    for (auto& b : raw) b = byte();
    double d = 0;
    std::memcpy(&d, raw, sizeof d);
    return d;
  }
};

hec::Pose pose(Reader& r, bool normalize) {
  hec::Pose p;
  p.q = {r.number(), r.number(), r.number(), r.number()};
  if (normalize) {
    const double n = std::sqrt(p.q.w * p.q.w + p.q.x * p.q.x + p.q.y * p.q.y + p.q.z * p.q.z);
    if (std::isfinite(n) && n > 1e-150) p.q = {p.q.w / n, p.q.x / n, p.q.y / n, p.q.z / n};
  }
  p.t = hec::Vector3<double>(r.number(), r.number(), r.number());
  return p;
}

bool finite_unit(const hec::Pose& p) {
  const double n = p.q.w * p.q.w + p.q.x * p.q.x + p.q.y * p.q.y + p.q.z * p.q.z;
  return std::isfinite(n) && std::abs(n - 1.0) < 1e-6 && p.t.allFinite();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Reader r{data, size};
  const std::uint8_t flags = r.byte();
  const hec::Setup setup = (flags & 1) ? hec::Setup::eye_to_hand : hec::Setup::eye_in_hand;
  hec::CalibrationOptions options;
  static const hec::Method methods[] = {hec::Method::robust, hec::Method::best_pairs, hec::Method::all_pairs,
                                        hec::Method::temporal};
  options.method = methods[(flags >> 1) & 3];
  options.refine = (flags & 8) != 0;
  const bool normalize = (flags & 16) == 0;
  if (flags & 32) options.min_angle_deg = 0;
  const std::size_t n = r.byte() % 25;
  std::vector<hec::Observation> frames;
  for (std::size_t i = 0; i < n; ++i) {
    hec::Observation o;
    o.index = static_cast<int>(r.byte() % 32);  // duplicates are allowed on purpose
    o.base_T_hand = pose(r, normalize);
    if (r.byte() % 8 != 0) o.camera_T_target = pose(r, normalize);
    frames.push_back(o);
  }
  try {
    const hec::CalibrationResult res = hec::calibrate(frames, setup, options);
    if (!finite_unit(res.X)) std::abort();
  } catch (const hec::CalibrationError&) {
  }
  if (flags & 128) {
    // The hand poses as a robot stream and the camera poses as timed frames, times from the
    // input (increasing or not), the offset estimated or given.
    std::vector<hec::StreamSample> stream;
    std::vector<hec::TimedFrame> timed;
    double t = 0;
    for (const auto& f : frames) {
      t += r.number();
      stream.push_back({t, f.base_T_hand, {}});
      timed.push_back({f.index, t + r.number(), f.camera_T_target});
    }
    hec::StreamOptions so;
    const std::uint8_t how = r.byte();
    if (how & 1) so.time_offset = r.number();
    if (how & 2) so.max_offset = r.number();
    if (how & 4) so.max_gap = r.number();
    try {
      const hec::CalibrationResult res = hec::calibrate_stream(stream, timed, setup, options, so);
      if (!finite_unit(res.X) || !res.time_offset || !std::isfinite(res.time_offset->seconds)) std::abort();
    } catch (const hec::CalibrationError&) {
    }
  }
  if (flags & 64) {
    hec::GuidanceOptions g;
    g.candidates = 40;
    g.alternatives = 1;
    try {
      const hec::NextPose next = hec::suggest_next_pose(frames, setup, options, g);
      if (next.suggestions.empty()) std::abort();
      for (const auto& s : next.suggestions)
        if (!finite_unit(s.base_T_hand)) std::abort();
    } catch (const hec::CalibrationError&) {
    }
  }
  return 0;
}
