// hec.session: units, defaults, and sessions turned into observations.
module;
#include <algorithm>
#include <nlohmann/json.hpp>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
module hec.session;

import :json_fields;
import hec.check;

namespace hec {

ResultTolerance default_tolerance(std::string_view length_unit) {
  return {0.1, 1.0 * metres_per_unit("mm") / metres_per_unit(length_unit), std::string(length_unit), {}};
}

namespace {

// The rectangle of the target plane (z = 0) within `half` of `centre` along x and y, clipped to
// the board's extent [0, width] x [0, height].
std::vector<Vector3<double>> window_about(const Vector3<double>& centre, double half, double width, double height) {
  const double x0 = std::max(0.0, centre.x() - half), x1 = std::min(width, centre.x() + half);
  const double y0 = std::max(0.0, centre.y() - half), y1 = std::min(height, centre.y() + half);
  return {{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}};
}

// The bounding rectangle of points on the target plane, widened by `margin` on every side.
std::vector<Vector3<double>> padded_bounds(const std::vector<Vector3<double>>& points, double margin) {
  Vector3<double> lo = points.front(), hi = points.front();
  for (const auto& p : points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  lo.array() -= margin, hi.array() += margin;
  return {{lo.x(), lo.y(), 0}, {hi.x(), lo.y(), 0}, {hi.x(), hi.y(), 0}, {lo.x(), hi.y(), 0}};
}

// The part of the target the guidance keeps in the image; empty when the target has none.
std::vector<Vector3<double>> view_outline(const TargetInfo& t, const Vector3<double>& centre) {
  if (t.type == "chessboard" && t.cols > 0 && t.rows > 0)
    // The whole board must stay in the image: its inner corners, the squares around them and
    // the white border that the corner detector needs (taken as one more square).
    return padded_bounds(target_points(t), 2 * t.square);
  if (t.type == "circles" && t.cols > 0 && t.rows > 0)
    // The whole grid must be seen: its dots and the white about the outer ones.
    return padded_bounds(target_points(t), t.spacing);
  // A coded board counts where enough of it is seen, not the whole board.
  if (t.type == "charuco" && t.square > 0)  // the 4 x 4 squares about its centre: 9 corners, each next to a marker
    return window_about(centre, 2 * t.square, t.squares_x * t.square, t.squares_y * t.square);
  if (t.type == "aprilgrid" && t.square > 0) {  // the 2 x 2 tags about its centre: 16 corners
    const double pitch = (1 + t.tag_spacing) * t.square;
    return window_about(centre, pitch, (t.tags_x - 1) * pitch + t.square, (t.tags_y - 1) * pitch + t.square);
  }
  return {};
}

}  // namespace

GuidanceOptions guidance_defaults(const Session& s) {
  GuidanceOptions g;
  const double mm = metres_per_unit("mm") / metres_per_unit(s.length_unit);
  g.fulcrum_tolerance = 2 * mm;
  g.trocar_tolerance = 1 * mm;
  if (!s.target) return g;
  g.target_point = target_centre(*s.target);  // the point kept in view
  std::vector<Vector3<double>> outline = view_outline(*s.target, g.target_point);
  if (!outline.empty() && s.camera && s.camera->width > 0 && s.camera->height > 0) {
    const auto& K = s.camera->K;
    g.camera = CameraImage{K[0], K[4], K[2], K[5], s.camera->width, s.camera->height, s.camera->distortion};
    g.target_outline = std::move(outline);
  }
  return g;
}

std::string_view x_name(Setup setup) { return setup == Setup::eye_in_hand ? "hand_T_camera" : "base_T_camera"; }
std::string_view y_name(Setup setup) { return setup == Setup::eye_in_hand ? "base_T_target" : "hand_T_target"; }

std::optional<Setup> setup_from_string(std::string_view s) {
  if (s == "eye-in-hand") return Setup::eye_in_hand;
  if (s == "eye-to-hand") return Setup::eye_to_hand;
  return std::nullopt;
}

double metres_per_unit(std::string_view length_unit) {
  if (length_unit == "m") return 1.0;
  if (length_unit == "mm") return 0.001;
  fail("length_unit", "unknown length unit \"" + std::string(length_unit) + "\" (expected \"m\" or \"mm\")");
}

std::vector<Observation> observations(const Session& s, double time_offset) {
  if (!s.robot_stream.empty()) {
    const std::vector<TimedFrame> timed = timed_frames(s);
    return stream_observations(s.robot_stream, timed, time_offset, default_max_gap(s.robot_stream));
  }
  std::vector<Observation> out;
  out.reserve(s.frames.size());
  for (const SessionFrame& f : s.frames)
    out.push_back({f.index, f.base_T_hand.value_or(Pose::identity()), f.camera_T_target});
  return out;
}

CalibrationResult calibrate_session(const Session& s, const CalibrationOptions& options_in, const StreamOptions& stream,
                                    const Progress& progress) {
  // The input doctor reads the session as its import recorded it (unless it is off).
  CalibrationOptions options = options_in;
  if (options.diagnosis.enabled) {
    options.diagnosis = diagnosis_options(s);
    options.diagnosis.max_shift = options_in.diagnosis.max_shift;
  }
  if (s.robot_stream.empty()) return calibrate(observations(s), s.setup, options, progress);
  if (!options.image) return calibrate_stream(s.robot_stream, timed_frames(s), s.setup, options, stream, progress);
  CalibrationOptions on_poses = options;
  on_poses.image.reset();
  CalibrationResult r = calibrate_stream(s.robot_stream, timed_frames(s), s.setup, on_poses, stream, progress);
  r.image_fallback = "with a robot stream the frames are calibrated on their poses: the pose criterion is used";
  return r;
}

std::optional<ImageCriterion> image_criterion(const Session& s, std::string& why_not) {
  const bool any =
      std::any_of(s.frames.begin(), s.frames.end(), [](const SessionFrame& f) { return !f.corners.empty(); });
  if (!any) {
    why_not = "no frame has corners";
  } else if (!s.camera) {
    why_not = "the session has no camera intrinsics";
  } else if (!s.target || target_points(*s.target).empty()) {
    why_not = "the session has no chessboard, AprilTag, ChArUco, AprilGrid or circle-grid target";
  } else if (!s.robot_stream.empty()) {
    why_not = "with a robot stream the frames are calibrated on their poses";
  } else if (std::any_of(
                 s.camera->distortion.begin() + std::ptrdiff_t(std::min<std::size_t>(8, s.camera->distortion.size())),
                 s.camera->distortion.end(), [](double k) { return k != 0; })) {
    why_not =
        "the camera has distortion terms beyond the rational model's k1 k2 p1 p2 k3 k4 k5 k6 (thin prism or tilt)";
  } else {
    ImageCriterion ic;
    ic.target_points = target_points(*s.target);
    const auto& K = s.camera->K;
    ic.fx = K[0];
    ic.fy = K[4];
    ic.cx = K[2];
    ic.cy = K[5];
    for (std::size_t k = 0; k < 8 && k < s.camera->distortion.size(); ++k) ic.distortion[k] = s.camera->distortion[k];
    // Eight coefficients or more: OpenCV's rational model (its k4 k5 k6 refined with the rest).
    ic.rational_distortion = s.camera->distortion.size() >= 8;
    ic.corners.reserve(s.frames.size());
    ic.corner_ids.reserve(s.frames.size());
    for (const SessionFrame& f : s.frames) {
      ic.corners.push_back(f.corners);
      ic.corner_ids.push_back(f.corner_ids);
    }
    why_not.clear();
    return ic;
  }
  return std::nullopt;
}

std::optional<ImageCriterion> choose_criterion(const Session& s, const CriterionRequest& request, std::string& note,
                                               std::string_view asked_by) {
  using Kind = CriterionRequest::Kind;
  note.clear();
  if (request.kind == Kind::pose) return std::nullopt;
  std::string why;
  std::optional<ImageCriterion> ic = image_criterion(s, why);
  if (!ic) {
    if (request.kind == Kind::image || request.refine_intrinsics)
      note = std::string(asked_by) + " asks for the image criterion, but " + why + ": the pose criterion is used";
    return std::nullopt;
  }
  ic->robot_accuracy = request.robot_accuracy;
  ic->refine_intrinsics = request.refine_intrinsics;
  return ic;
}

std::vector<Observation> observations(const Session& s, const CalibrationResult& r) {
  return observations(s, r.time_offset ? r.time_offset->seconds : 0.0);
}

std::vector<Observation> observations_at_estimated_offset(const Session& s, const CalibrationOptions& options) {
  if (s.robot_stream.empty()) return observations(s);
  try {
    return observations(s, calibrate_session(s, options));
  } catch (const CalibrationError&) {
    return observations(s);
  }
}

std::vector<TimedFrame> timed_frames(const Session& s) {
  std::vector<TimedFrame> out;
  out.reserve(s.frames.size());
  for (const SessionFrame& f : s.frames) out.push_back({f.index, f.time.value_or(0), f.camera_T_target});
  return out;
}

std::vector<SessionFrame> frames_from_observations(const std::vector<Observation>& obs) {
  std::vector<SessionFrame> out;
  out.reserve(obs.size());
  for (const Observation& o : obs) {
    SessionFrame f;
    f.index = o.index;
    f.base_T_hand = o.base_T_hand;
    f.camera_T_target = o.camera_T_target;
    out.push_back(std::move(f));
  }
  return out;
}

Session with_length_unit(const Session& s, std::string_view length_unit) {
  const double k = metres_per_unit(s.length_unit) / metres_per_unit(length_unit);
  Session out = s;
  out.length_unit = std::string(length_unit);
  if (k == 1.0) return out;
  for (SessionFrame& f : out.frames) {
    if (f.base_T_hand) f.base_T_hand = f.base_T_hand->scaled(k);
    if (f.camera_T_target) f.camera_T_target = f.camera_T_target->scaled(k);
  }
  for (StreamSample& r : out.robot_stream) r.base_T_hand = r.base_T_hand.scaled(k);
  if (out.target) out.target->scale_lengths(k);
  if (out.ground_truth) {
    out.ground_truth->X = out.ground_truth->X.scaled(k);
    if (out.ground_truth->Y) out.ground_truth->Y = out.ground_truth->Y->scaled(k);
  }
  return out;
}

}  // namespace hec
