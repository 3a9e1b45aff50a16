// Implementation of hec.stream.
module;
#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <tuple>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>
module hec.stream;

import hec.dualquat;
import hec.refine;

import hec.check;

namespace hec {
namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}

/// The frames with a camera pose, in time order.
std::vector<TimedFrame> seen_in_time_order(std::span<const TimedFrame> frames) {
  std::vector<TimedFrame> seen;
  for (const auto& f : frames)
    if (f.camera_T_target) seen.push_back(f);
  std::stable_sort(seen.begin(), seen.end(), [](const TimedFrame& a, const TimedFrame& b) { return a.time < b.time; });
  return seen;
}

/// The joint refinement's cost at one time offset, X and Y re-optimised from a warm start.
struct Profile {
  std::span<const StreamSample> stream;
  std::span<const TimedFrame> frames;  ///< the frames the profile uses (all covered)
  Setup setup;
  double max_gap, rotation_scale, translation_scale;
  Pose X, Y;  ///< warm start, updated by every evaluation

  JointRefinementResult at(double offset) {
    const std::vector<Observation> obs = stream_observations(stream, frames, offset, max_gap);
    std::vector<Observation> good;
    for (const auto& o : obs)
      if (o.camera_T_target) good.push_back(o);
    JointRefinementResult r = refine_hand_eye_joint(X, Y, good, setup, rotation_scale, translation_scale);
    if (good.size() != frames.size()) r.final_cost = std::numeric_limits<double>::infinity();
    X = r.X;
    Y = r.Y;
    return r;
  }
};

/// True when the stream interpolates every time in [t0, t1]: both within it, and no two successive
/// samples over that stretch more than max_gap apart.
bool covered_throughout(std::span<const StreamSample> stream, double t0, double t1, double max_gap) {
  if (stream.empty() || !(t0 >= stream.front().time) || !(t1 <= stream.back().time) || !(t0 <= t1)) return false;
  auto it =
      std::upper_bound(stream.begin(), stream.end(), t0, [](double v, const StreamSample& s) { return v < s.time; });
  if (it != stream.begin()) --it;
  for (; it + 1 != stream.end() && it->time < t1; ++it)
    if ((it + 1)->time - it->time > max_gap) return false;
  return true;
}

}  // namespace

double stream_period(std::span<const StreamSample> stream) {
  if (stream.size() < 2) return 0;
  std::vector<double> dt;
  dt.reserve(stream.size() - 1);
  for (std::size_t i = 1; i < stream.size(); ++i) dt.push_back(stream[i].time - stream[i - 1].time);
  return median(std::move(dt));
}

double default_max_gap(std::span<const StreamSample> stream) { return 5 * stream_period(stream); }

std::optional<Pose> interpolate_stream(std::span<const StreamSample> stream, double t, double max_gap) {
  if (stream.empty() || !(t >= stream.front().time) || !(t <= stream.back().time)) return std::nullopt;
  const auto it =
      std::upper_bound(stream.begin(), stream.end(), t, [](double v, const StreamSample& s) { return v < s.time; });
  if (it == stream.end()) return stream.back().base_T_hand;  // t is the last time stamp
  const StreamSample& b = *it;
  const StreamSample& a = *(it - 1);
  const double span = b.time - a.time;
  if (span > max_gap) return std::nullopt;
  const double u = span > 0 ? (t - a.time) / span : 0;
  // Screw-linear interpolation: constant linear and angular velocity along the screw between them.
  return sclerp(DualQuat::from_transform(a.base_T_hand), DualQuat::from_transform(b.base_T_hand), u).to_transform();
}

std::vector<Observation> stream_observations(std::span<const StreamSample> stream, std::span<const TimedFrame> frames,
                                             double time_offset, double max_gap, std::vector<int>* uncovered) {
  std::vector<Observation> out;
  out.reserve(frames.size());
  const Pose fallback = stream.empty() ? Pose::identity() : stream.front().base_T_hand;
  for (const auto& f : frames) {
    const std::optional<Pose> H = interpolate_stream(stream, f.time + time_offset, max_gap);
    if (!H && uncovered) uncovered->push_back(f.index);
    out.push_back({f.index, H ? *H : fallback, H ? f.camera_T_target : std::nullopt});
  }
  return out;
}

SpeedCorrelation correlate_angular_speed(std::span<const StreamSample> stream, std::span<const TimedFrame> frames,
                                         double max_offset, double max_gap) {
  const std::vector<TimedFrame> seen = seen_in_time_order(frames);
  // Pairs of frames with the pattern about 0.2 s apart (at least two camera periods; not across
  // a gap): over a longer interval the rotation outgrows the camera poses' noise, which over
  // one period can be as large as the rotation itself.
  std::vector<double> dts;
  for (std::size_t k = 1; k < seen.size(); ++k) dts.push_back(seen[k].time - seen[k - 1].time);
  const double camera_period = median(dts);
  const double interval = std::max(2 * camera_period, 0.2);
  struct SpeedPair {
    double t0, t1, camera_speed;
  };
  std::vector<SpeedPair> pairs;
  double sq = 0;
  std::size_t far = 0;
  for (std::size_t k = 0; k < seen.size(); ++k) {
    far = std::max(far, k + 1);
    while (far < seen.size() && seen[far].time - seen[k].time < interval) ++far;
    if (far >= seen.size()) break;
    const double dt = seen[far].time - seen[k].time;
    if (!(dt > 0) || dt > 1.5 * interval + 3 * camera_period) continue;
    const double angle = angle_between(seen[k].camera_T_target->q, seen[far].camera_T_target->q);
    pairs.push_back({seen[k].time, seen[far].time, angle / dt});
    sq += (angle / dt) * (angle / dt);
  }
  SpeedCorrelation out;
  out.speed_pairs = pairs.size();
  if (pairs.size() < 10)
    throw CalibrationError(CalibrationError::Kind::too_few_frames,
                           "the time offset needs at least 10 pairs of frames with the pattern about " +
                               fixed_number(interval, 2) + " s apart, found " + std::to_string(pairs.size()) +
                               "; give --time-offset");
  out.camera_speed_rms_deg = std::sqrt(sq / double(pairs.size())) / deg;
  // How far the camera turns in all: from its first orientation, the largest angle reached.
  double range = 0;
  for (const auto& f : seen)
    range = std::max(range, angle_between(seen.front().camera_T_target->q, f.camera_T_target->q));
  if (range < 5 * deg)
    throw CalibrationError(CalibrationError::Kind::degenerate,
                           "the camera hardly turns (at most " + fixed_number(range / deg, 2) +
                               " deg from its first pose over " + std::to_string(seen.size()) +
                               " frames): a still recording shows no time offset; move while recording, or give "
                               "--time-offset");
  // Grid: a quarter of the finer of the two periods, at most 4001 offsets.
  const double period = stream_period(stream);
  double step = 0.25 * std::min(camera_period, period > 0 ? period : camera_period);
  step = std::max({step, 2 * max_offset / 4000, 1e-6});
  const int half = static_cast<int>(std::ceil(max_offset / step));
  // Spearman's rank correlation: a robot pose spike makes one speed huge, which would dominate
  // a plain correlation; its rank is merely the highest.
  auto ranks = [](const std::vector<double>& v) {
    std::vector<std::size_t> order(v.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
    std::vector<double> r(v.size());
    for (std::size_t i = 0; i < order.size(); ++i) r[order[i]] = double(i);
    return r;
  };
  double best = -2;
  int best_i = -1;
  std::vector<double> robot_speed, camera_speed;
  for (int i = -half; i <= half; ++i) {
    const double d = i * step;
    robot_speed.clear();
    camera_speed.clear();
    for (const auto& p : pairs) {
      const auto a = interpolate_stream(stream, p.t0 + d, max_gap);
      const auto b = a ? interpolate_stream(stream, p.t1 + d, max_gap) : std::nullopt;
      if (!b) continue;
      robot_speed.push_back(angle_between(a->q, b->q) / (p.t1 - p.t0));
      camera_speed.push_back(p.camera_speed);
    }
    double c = std::numeric_limits<double>::quiet_NaN();
    if (robot_speed.size() >= 10) {
      const std::vector<double> rx = ranks(robot_speed), ry = ranks(camera_speed);
      const double n = double(rx.size()), mean = 0.5 * (n - 1);
      double sxy = 0, sxx = 0, syy = 0;
      for (std::size_t k = 0; k < rx.size(); ++k) {
        sxy += (rx[k] - mean) * (ry[k] - mean);
        sxx += (rx[k] - mean) * (rx[k] - mean);
        syy += (ry[k] - mean) * (ry[k] - mean);
      }
      if (sxx > 0 && syy > 0) c = sxy / std::sqrt(sxx * syy);
    }
    out.offsets.push_back(d);
    out.correlation.push_back(c);
    if (c > best) {
      best = c;
      best_i = static_cast<int>(out.offsets.size()) - 1;
    }
  }
  if (best_i < 0)
    throw CalibrationError(CalibrationError::Kind::too_few_frames,
                           "the robot stream covers too few of the camera frames at any time offset within " +
                               fixed_number(max_offset, 3) + " s");
  if (best < 0.5)
    throw CalibrationError(CalibrationError::Kind::degenerate,
                           "the robot's and the camera's angular speeds do not match at any time offset within " +
                               fixed_number(max_offset, 3) + " s (best rank correlation " + fixed_number(best, 2) +
                               " at " + fixed_number(out.offsets[std::size_t(best_i)], 4) +
                               " s): are the two streams from the same recording? A larger --max-offset, or give "
                               "--time-offset");
  out.best_offset = out.offsets[std::size_t(best_i)];
  out.peak = best;
  // Parabola through the peak and its neighbours.
  const std::size_t i = std::size_t(best_i);
  if (i > 0 && i + 1 < out.offsets.size() && std::isfinite(out.correlation[i - 1]) &&
      std::isfinite(out.correlation[i + 1])) {
    const double cm = out.correlation[i - 1], c0 = out.correlation[i], cp = out.correlation[i + 1];
    const double den = cm - 2 * c0 + cp;
    if (den < 0) out.best_offset += std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5) * step;
  }
  return out;
}

CalibrationResult calibrate_stream(std::span<const StreamSample> stream_in, std::span<const TimedFrame> frames_in,
                                   Setup setup, const CalibrationOptions& calibration, const StreamOptions& options,
                                   const Progress& progress) {
  // The input checks of calibrate(), for the stream and the frames: finite times, increasing
  // along the stream; finite poses with unit quaternions up to drift (then normalised).
  auto bad = [](const std::string& what) { throw CalibrationError(CalibrationError::Kind::invalid_input, what); };
  auto checked = [&](Pose p, const std::string& where) {
    const double n2 = p.q.w * p.q.w + p.q.x * p.q.x + p.q.y * p.q.y + p.q.z * p.q.z;
    if (!std::isfinite(n2) || !p.t.allFinite() || !(p.t.cwiseAbs().maxCoeff() < 1e150))
      bad(where + ": non-finite or too large pose");
    if (!(std::abs(std::sqrt(n2) - 1) <= quaternion_norm_tolerance))
      bad(where + ": quaternion norm outside [0.9, 1.1]");
    p.q = p.q.normalized();
    return p;
  };
  std::vector<StreamSample> stream(stream_in.begin(), stream_in.end());
  for (std::size_t i = 0; i < stream.size(); ++i) {
    const std::string where = "robot stream sample " + std::to_string(i);
    if (!std::isfinite(stream[i].time) || std::abs(stream[i].time) > 1e12) bad(where + ": time not finite");
    if (i > 0 && !(stream[i].time > stream[i - 1].time)) bad(where + ": time not increasing");
    stream[i].base_T_hand = checked(stream[i].base_T_hand, where);
  }
  std::vector<TimedFrame> frames(frames_in.begin(), frames_in.end());
  for (auto& f : frames) {
    const std::string where = "frame " + std::to_string(f.index);
    if (!std::isfinite(f.time) || std::abs(f.time) > 1e12) bad(where + ": time not finite");
    if (f.camera_T_target) f.camera_T_target = checked(*f.camera_T_target, where);
  }
  if (stream.size() < 2)
    throw CalibrationError(
        CalibrationError::Kind::too_few_frames,
        "the robot stream holds " + std::to_string(stream.size()) + " pose(s), at least 2 are needed");
  const double max_gap = options.max_gap ? *options.max_gap : default_max_gap(stream);
  if (!(max_gap >= 0)) throw CalibrationError(CalibrationError::Kind::invalid_input, "max gap must not be negative");
  if (!(options.max_offset >= 0) || !std::isfinite(options.max_offset))
    throw CalibrationError(CalibrationError::Kind::invalid_input, "max offset must be a non-negative number");
  auto with_offset = [&](double offset, const CalibrationOptions& o) {
    std::vector<int> uncovered;
    const std::vector<Observation> obs = stream_observations(stream, frames, offset, max_gap, &uncovered);
    // (The time offset stands in for the input doctor's pairing shift.)
    CalibrationOptions with_stream = o;
    with_stream.diagnosis.test_pairing_shift = false;
    CalibrationResult r = calibrate(obs, setup, with_stream, progress);
    r.frames_uncovered = std::move(uncovered);
    return r;
  };
  if (options.time_offset) {
    if (!std::isfinite(*options.time_offset))
      throw CalibrationError(CalibrationError::Kind::invalid_input, "the time offset must be a finite number");
    CalibrationResult r = with_offset(*options.time_offset, calibration);
    r.time_offset =
        CalibrationResult::TimeOffset{*options.time_offset, false, std::nullopt, *options.time_offset, 0, {}, {}};
    return r;
  }

  // Coarse: the angular speeds.
  if (progress) progress("time offset", 0);
  const SpeedCorrelation corr = correlate_angular_speed(stream, frames, options.max_offset, max_gap);
  const double grid = corr.offsets.size() > 1 ? corr.offsets[1] - corr.offsets[0] : 1e-3;

  // The robust linear estimate at the coarse offset: which frames are spikes, the scales, a start.
  CalibrationOptions first = calibration;
  first.added_X_covariance.reset();
  const CalibrationResult r0 = with_offset(corr.best_offset, first);

  // Fine: the offset as a 13th unknown of the joint refinement. At each offset X and Y are
  // re-optimised (the profile), then a Gauss-Newton step in the offset: d <- d - g / S, with
  // g = sum_f J_d,f^T r_f and S the offset's information once X and Y are accounted for (Schur
  // complement). J_d,f, how frame f's residual moves with the offset, comes from the hand's
  // velocity over +-2 stream periods, not from the interpolation between two samples: the
  // interpolated pose is noisier at a sample than between two, and minimising the cost itself
  // would pull the offset between samples (a bias of up to a quarter of the stream period).
  const std::set<int> used(r0.frames_used.begin(), r0.frames_used.end());
  const double period = stream_period(stream);
  const double w = 2 * period;  // half-window of the velocity
  // The coarse peak is broad (its error up to a few tens of ms): search within two camera
  // periods or 8 grid steps of it.
  const double camera_period =
      frames.size() > 1 ? std::abs(frames.back().time - frames.front().time) / double(frames.size() - 1) : 0;
  const double radius = std::max(8 * grid, 2 * camera_period);
  const double window = radius + 2 * w;
  // Kept: the frames whose hand poses the stream gives throughout the window (a gap inside it, not
  // only at its ends, leaves the velocity or the pose of some offset without samples).
  std::vector<TimedFrame> kept;
  for (const auto& f : frames)
    if (f.camera_T_target && used.count(f.index) &&
        covered_throughout(stream, f.time + corr.best_offset - window, f.time + corr.best_offset + window, max_gap))
      kept.push_back(f);
  if (kept.size() < 3)
    throw CalibrationError(CalibrationError::Kind::too_few_frames,
                           "the robot stream covers only " + std::to_string(kept.size()) +
                               " of the frames kept by the robust estimate around the offset found (" +
                               fixed_number(corr.best_offset, 4) + " s)");
  Profile profile{stream, kept, setup, max_gap, r0.frame_rotation_scale, r0.frame_translation_scale, r0.X, r0.Y};
  using Mat13 = Eigen::Matrix<double, 13, 13>;
  using Vec13 = Eigen::Matrix<double, 13, 1>;
  struct Linearised {
    Mat13 H;
    Vec13 g;
    double cost;
  };
  auto linearise = [&](double d) {
    const JointRefinementResult rf = profile.at(d);
    Linearised L{Mat13::Zero(), Vec13::Zero(), rf.final_cost};
    for (const auto& f : kept) {
      const double t = f.time + d;
      const Pose H = interpolate_stream(stream, t, max_gap).value();
      const Pose Hm = interpolate_stream(stream, t - w, max_gap).value(),
                 Hp = interpolate_stream(stream, t + w, max_gap).value();
      // Body-frame velocity of the hand (rotation vector and translation per second).
      const Pose step = Hm.inverse() * Hp;
      const Vector3<double> omega = step.q.to_rotation_vector() / (2 * w), v = step.t / (2 * w);
      constexpr double h = 1e-3;
      const Observation o{f.index, H, f.camera_T_target};
      auto moved = [&](double dt) {
        Observation m = o;
        m.base_T_hand = H * Pose{Quat::from_rotation_vector(omega * dt), v * dt};
        return joint_residual(rf.X, rf.Y, m, setup, profile.rotation_scale, profile.translation_scale);
      };
      Eigen::Matrix<double, 6, 13> J;
      J.leftCols<12>() =
          joint_residual_jacobian(rf.X, rf.Y, o, setup, profile.rotation_scale, profile.translation_scale);
      J.col(12) = (moved(h) - moved(-h)) / (2 * h);
      const Eigen::Matrix<double, 6, 1> r =
          joint_residual(rf.X, rf.Y, o, setup, profile.rotation_scale, profile.translation_scale);
      L.H.noalias() += J.transpose() * J;
      L.g.noalias() += J.transpose() * r;
    }
    return L;
  };
  // The offset's Gauss-Newton step and information from the 13 x 13 system.
  auto offset_step = [](const Linearised& L) {
    const Eigen::Matrix<double, 12, 12> Htt = L.H.topLeftCorner<12, 12>();
    const Eigen::Matrix<double, 12, 1> Htd = L.H.topRightCorner<12, 1>();
    const Eigen::LDLT<Eigen::Matrix<double, 12, 12>> ldlt(Htt);
    const Eigen::Matrix<double, 12, 1> b = ldlt.solve(Htd);
    const double schur = L.H(12, 12) - Htd.dot(b);
    const double gd = L.g[12] - b.dot(L.g.head<12>());
    return std::tuple<double, double, Eigen::Matrix<double, 12, 1>>{-gd / schur, schur, b};
  };
  double best = corr.best_offset;
  Linearised L = linearise(best);
  for (int it = 0; it < 30; ++it) {
    const auto [step, schur, b] = offset_step(L);
    (void)b;
    if (!(schur > 0) || !std::isfinite(step)) break;
    const double next = best + std::clamp(step, -0.5 * radius, 0.5 * radius);
    if (std::abs(next - corr.best_offset) > radius) break;  // left the window: keep the last
    best = next;
    L = linearise(best);
    if (std::abs(step) < 1e-12) break;
  }
  if (progress) progress("time offset", 1);

  // One sigma from the offset's information with the variance factor cost / (6n - 13), and what
  // it adds to X: X moves with the offset by -H_XX^-1 H_Xd (first order).
  std::optional<double> sigma;
  std::optional<Eigen::Matrix<double, 6, 6>> added;
  {
    const auto [step, schur, b] = offset_step(L);
    (void)step;
    const double dof = 6.0 * double(kept.size()) - 13;
    if (schur > 0 && dof > 0) {
      const double s = std::sqrt(L.cost / dof / schur);
      if (std::isfinite(s)) {
        sigma = s;
        const Eigen::Matrix<double, 6, 1> dX_dd = -b.head<6>();
        // In the session's unit: the translation part of the residual is scaled, X is not.
        added = Eigen::Matrix<double, 6, 6>(dX_dd * dX_dd.transpose() * s * s);
      }
    }
  }

  CalibrationOptions last = calibration;
  if (added)
    last.added_X_covariance = calibration.added_X_covariance ? *calibration.added_X_covariance + *added : *added;
  CalibrationResult r = with_offset(best, last);
  r.time_offset =
      CalibrationResult::TimeOffset{best, true, sigma, corr.best_offset, corr.peak, corr.offsets, corr.correlation};
  return r;
}

}  // namespace hec
