// hec.session: the session reader (docs/session-format.md, version 1) and the result reader.
module;
#include <nlohmann/json.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>
module hec.session;

import :json_fields;
import hec.check;

namespace hec {

SessionFrame parse_frame(const json& j, const std::string& path, bool has_stream) {
  require_object(j, path);
  SessionFrame f;
  f.index = get_int(require(j, "index", path), join(path, "index"));
  if (f.index < 0) fail(join(path, "index"), "negative frame index " + std::to_string(f.index));
  if (const json* t = optional_member(j, "time"))
    f.time = get_number(*t, join(path, "time"));
  else if (has_stream)
    fail(join(path, "time"), "missing (frames of a session with a robot_stream need their time)");
  if (const json* h = has_stream ? optional_member(j, "base_T_hand") : &require(j, "base_T_hand", path))
    f.base_T_hand = get_pose(*h, join(path, "base_T_hand"));
  if (const json* c = optional_member(j, "camera_T_target"))
    f.camera_T_target = get_pose(*c, join(path, "camera_T_target"));
  if (const json* q = optional_member(j, "joints")) f.joints = get_numbers(*q, join(path, "joints"));
  if (const json* im = optional_member(j, "image")) f.image = get_string(*im, join(path, "image"));
  if (const json* c = optional_member(j, "corners")) {
    const std::string cp = join(path, "corners");
    if (!c->is_array()) fail(cp, "expected an array of [u, v] image points, got " + describe(*c));
    f.corners.reserve(c->size());
    for (std::size_t k = 0; k < c->size(); ++k) f.corners.push_back(get_fixed<2>((*c)[k], at_index(cp, k)));
  }
  if (const json* ids = optional_member(j, "corner_ids")) {
    const std::string ip = join(path, "corner_ids");
    if (!ids->is_array()) fail(ip, "expected an array of target point numbers, got " + describe(*ids));
    for (std::size_t k = 0; k < ids->size(); ++k) f.corner_ids.push_back(get_int((*ids)[k], at_index(ip, k)));
  }
  f.extra =
      extras_of(j, {"index", "time", "base_T_hand", "camera_T_target", "joints", "image", "corners", "corner_ids"});
  return f;
}

std::size_t target_point_count(const TargetInfo& target) {
  if (target.type == "chessboard") return std::size_t(target.cols) * std::size_t(target.rows);
  if (target.type == "apriltag") return 4;
  if (target.type == "charuco") return std::size_t(target.squares_x - 1) * std::size_t(target.squares_y - 1);
  if (target.type == "circles") return std::size_t(target.cols) * std::size_t(target.rows);
  if (target.type == "aprilgrid") return 4 * std::size_t(target.tags_x) * std::size_t(target.tags_y);
  return 0;
}

std::span<const std::string_view> aruco_dictionary_names() {
  // In OpenCV's order (cv::aruco::PREDEFINED_DICTIONARY_NAME 0..20).
  static constexpr std::array<std::string_view, 21> names{
      "DICT_4X4_50",        "DICT_4X4_100",        "DICT_4X4_250",       "DICT_4X4_1000",      "DICT_5X5_50",
      "DICT_5X5_100",       "DICT_5X5_250",        "DICT_5X5_1000",      "DICT_6X6_50",        "DICT_6X6_100",
      "DICT_6X6_250",       "DICT_6X6_1000",       "DICT_7X7_50",        "DICT_7X7_100",       "DICT_7X7_250",
      "DICT_7X7_1000",      "DICT_ARUCO_ORIGINAL", "DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10",
      "DICT_APRILTAG_36h11"};
  return names;
}

std::span<const std::string_view> apriltag_family_names() {
  // OpenCV's AprilTag dictionaries (DICT_APRILTAG_16h5 .. 36h11), by the AprilTag library's names.
  static constexpr std::array<std::string_view, 4> names{"tag16h5", "tag25h9", "tag36h10", "tag36h11"};
  return names;
}

std::vector<Vector3<double>> target_points(const TargetInfo& target) {
  std::vector<Vector3<double>> p;
  const double s = target.square;
  if (target.type == "chessboard") {
    for (int k = 0; k < target.cols * target.rows; ++k)
      p.emplace_back((k % target.cols) * s, (k / target.cols) * s, 0.0);
  } else if (target.type == "apriltag") {
    p = {Vector3<double>(-s / 2, s / 2, 0), Vector3<double>(s / 2, s / 2, 0), Vector3<double>(s / 2, -s / 2, 0),
         Vector3<double>(-s / 2, -s / 2, 0)};
  } else if (target.type == "circles") {
    for (int k = 0; k < target.cols * target.rows; ++k) {
      const int i = k / target.cols, j = k % target.cols;
      p.emplace_back((target.asymmetric ? 2 * j + i % 2 : j) * target.spacing, i * target.spacing, 0.0);
    }
  } else if (target.type == "charuco") {
    const int per_row = target.squares_x - 1;
    for (int k = 0; k < per_row * (target.squares_y - 1); ++k)
      p.emplace_back((k % per_row + 1) * s, (k / per_row + 1) * s, 0.0);
  } else if (target.type == "aprilgrid") {
    const int per_row = 2 * target.tags_x;  // Kalibr's GridCalibrationTargetAprilgrid numbering
    const double pitch = (1 + target.tag_spacing) * s;
    for (int k = 0; k < per_row * 2 * target.tags_y; ++k) {
      const int r = k / per_row, c = k % per_row;
      p.emplace_back((c / 2) * pitch + (c % 2) * s, (r / 2) * pitch + (r % 2) * s, 0.0);
    }
  }
  return p;
}

Vector3<double> target_centre(const TargetInfo& target) {
  const auto points = target_points(target);
  Vector3<double> sum = Vector3<double>::Zero();
  for (const auto& p : points) sum += p;
  return points.empty() ? sum : Vector3<double>(sum / double(points.size()));
}

/// A frame's corners must be the target's points, one each.
void check_corners(const SessionFrame& f, const std::optional<TargetInfo>& target, const std::string& path) {
  if (f.corners.empty()) return;
  const std::string cp = join(path, "corners");
  if (!target) fail(cp, "image points without a target (the session needs \"target\" to say which points they are)");
  const std::size_t n = target_point_count(*target);
  if (n == 0) fail(cp, "image points of a target of type \"" + target->type + "\", whose points hec does not know");
  if (!f.corner_ids.empty()) {
    // A partial view: one distinct target point per corner.
    const std::string ip = join(path, "corner_ids");
    if (f.corner_ids.size() != f.corners.size())
      fail(ip, "holds " + std::to_string(f.corner_ids.size()) + " numbers for " + std::to_string(f.corners.size()) +
                   " corners");
    std::vector<bool> seen(n, false);
    for (std::size_t k = 0; k < f.corner_ids.size(); ++k) {
      const int id = f.corner_ids[k];
      if (id < 0 || std::size_t(id) >= n)
        fail(at_index(ip, k),
             std::to_string(id) + " is not a point of the " + target->type + " (0 to " + std::to_string(n - 1) + ")");
      if (seen[std::size_t(id)]) fail(at_index(ip, k), "point " + std::to_string(id) + " appears twice");
      seen[std::size_t(id)] = true;
    }
  } else if (f.corners.size() != n) {
    fail(cp,
         "holds " + std::to_string(f.corners.size()) + " points, the " + target->type + " has " + std::to_string(n) +
             (target->type == "charuco" || target->type == "aprilgrid" ? " (a partial view needs corner_ids)" : ""));
  }
  // Pixels of an image: a million pixels or more is no camera's.
  for (std::size_t k = 0; k < f.corners.size(); ++k)
    for (const double v : f.corners[k])
      if (!(std::abs(v) < 1e6)) fail(at_index(cp, k), "is not a pixel of an image (beyond 1e6)");
}

std::vector<StreamSample> parse_stream(const json& j) {
  const std::string path = "robot_stream";
  if (!j.is_array()) fail(path, "expected an array, got " + describe(j));
  if (j.size() < 2) fail(path, "holds " + std::to_string(j.size()) + " pose(s), at least 2 are needed to interpolate");
  std::vector<StreamSample> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string p = at_index(path, i);
    require_object(j[i], p);
    StreamSample sample;
    sample.time = get_number(require(j[i], "time", p), join(p, "time"));
    if (!out.empty() && !(sample.time > out.back().time))
      fail(join(p, "time"),
           "not increasing (" + json(sample.time).dump() + " after " + json(out.back().time).dump() + ")");
    sample.base_T_hand = get_pose(require(j[i], "base_T_hand", p), join(p, "base_T_hand"));
    if (const json* q = optional_member(j[i], "joints")) sample.joints = get_numbers(*q, join(p, "joints"));
    out.push_back(std::move(sample));
  }
  return out;
}

CameraInfo parse_camera(const json& j) {
  const std::string path = "camera";
  require_object(j, path);
  CameraInfo c;
  c.width = get_int(require(j, "width", path), "camera.width");
  c.height = get_int(require(j, "height", path), "camera.height");
  if (c.width <= 0) fail("camera.width", "must be positive");
  if (c.height <= 0) fail("camera.height", "must be positive");
  c.K = get_fixed<9>(require(j, "K", path), "camera.K");
  if (!(c.K[0] > 0 && c.K[4] > 0)) fail("camera.K", "focal lengths K[0] and K[4] must be positive");
  if (const json* d = optional_member(j, "distortion")) {
    c.distortion = get_numbers(*d, "camera.distortion");
    const std::size_t n = c.distortion.size();
    if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
      fail("camera.distortion", "holds " + std::to_string(n) +
                                    " coefficients: OpenCV's model has 4 or 5 (k1 k2 p1 p2 [k3]), 8 (the rational "
                                    "model's k1 k2 p1 p2 k3 k4 k5 k6), 12 or 14");
  }
  return c;
}

TargetInfo parse_target(const json& j) {
  const std::string path = "target";
  require_object(j, path);
  TargetInfo t;
  t.type = get_string(require(j, "type", path), "target.type");
  if (const json* c = optional_member(j, "cols")) t.cols = get_int(*c, "target.cols");
  if (const json* r = optional_member(j, "rows")) t.rows = get_int(*r, "target.rows");
  if (t.cols < 0) fail("target.cols", "must not be negative");
  if (t.rows < 0) fail("target.rows", "must not be negative");
  if (const json* s = optional_member(j, "square")) {
    t.square = get_number(*s, "target.square");
    if (!(t.square > 0)) fail("target.square", "must be positive");
  }
  if (t.type == "circles") {
    t.cols = get_int(require(j, "cols", path), "target.cols");
    t.rows = get_int(require(j, "rows", path), "target.rows");
    if (t.cols < 2 || t.cols > 100) fail("target.cols", "must be 2 to 100");
    if (t.rows < 2 || t.rows > 100) fail("target.rows", "must be 2 to 100");
    t.spacing = get_number(require(j, "spacing", path), "target.spacing");
    if (!(t.spacing > 0)) fail("target.spacing", "must be positive");
    const auto flag = [&](const char* key) {
      const json* v = optional_member(j, key);
      if (v && !v->is_boolean()) fail(std::string("target.") + key, "expected true or false, got " + describe(*v));
      return v && v->get<bool>();
    };
    t.asymmetric = flag("asymmetric");
    t.marked_origin = flag("marked_origin");
    if (t.asymmetric && t.marked_origin)
      fail("target.marked_origin", "an asymmetric grid needs no mark (its layout fixes its frame)");
    if (!t.asymmetric && !t.marked_origin && t.cols == t.rows)
      fail("target.marked_origin",
           "a square symmetric grid needs its origin marked (its numbering is otherwise ambiguous by quarter turns)");
  }
  if (t.type == "charuco") {
    t.squares_x = get_int(require(j, "squares_x", path), "target.squares_x");
    t.squares_y = get_int(require(j, "squares_y", path), "target.squares_y");
    if (t.squares_x < 3 || t.squares_x > 100) fail("target.squares_x", "must be 3 to 100");
    if (t.squares_y < 3 || t.squares_y > 100) fail("target.squares_y", "must be 3 to 100");
    if (!(t.square > 0)) fail("target.square", "missing (the side of a ChArUco square)");
    t.marker = get_number(require(j, "marker", path), "target.marker");
    if (!(t.marker > 0 && t.marker < t.square)) fail("target.marker", "must be positive and smaller than the square");
    t.dictionary = get_string(require(j, "dictionary", path), "target.dictionary");
    const auto names = aruco_dictionary_names();
    if (std::find(names.begin(), names.end(), t.dictionary) == names.end())
      fail("target.dictionary", "\"" + t.dictionary + "\" is not an OpenCV ArUco dictionary (e.g. DICT_6X6_250)");
  }
  if (t.type == "aprilgrid") {
    t.tags_x = get_int(require(j, "tags_x", path), "target.tags_x");
    t.tags_y = get_int(require(j, "tags_y", path), "target.tags_y");
    if (t.tags_x < 1 || t.tags_x > 100) fail("target.tags_x", "must be 1 to 100");
    if (t.tags_y < 1 || t.tags_y > 100) fail("target.tags_y", "must be 1 to 100");
    if (t.tags_x * t.tags_y < 2) fail("target.tags_x", "a grid of one tag is an \"apriltag\" target");
    t.square = get_number(require(j, "tag", path), "target.tag");
    if (!(t.square > 0)) fail("target.tag", "must be positive (the tag's side, edge to edge of its black border)");
    t.tag_spacing = get_number(require(j, "spacing", path), "target.spacing");
    if (!(t.tag_spacing > 0 && t.tag_spacing <= 10))
      fail("target.spacing",
           "must be above 0 and at most 10 (the gap between tags over the tag's side, Kalibr's "
           "tagSpacing)");
    t.family = get_string(require(j, "family", path), "target.family");
    const auto families = apriltag_family_names();
    if (std::find(families.begin(), families.end(), t.family) == families.end())
      fail("target.family", "\"" + t.family +
                                "\" is not an AprilTag family hec detects (tag36h11, tag36h10, tag25h9 or "
                                "tag16h5)");
  }
  return t;
}

GroundTruth parse_truth(const json& j, Setup setup) {
  const std::string path = "ground_truth";
  require_object(j, path);
  const Setup other = setup == Setup::eye_in_hand ? Setup::eye_to_hand : Setup::eye_in_hand;
  if (j.contains(x_name(other)) && !j.contains(x_name(setup)))
    fail(join(path, x_name(other)), std::string("given for an ") + std::string(to_string(setup)) +
                                        " session, expected " + std::string(x_name(setup)));
  GroundTruth g;
  g.X = get_pose(require(j, x_name(setup), path), join(path, x_name(setup)));
  if (const json* y = optional_member(j, y_name(setup))) g.Y = get_pose(*y, join(path, y_name(setup)));
  if (const json* t = optional_member(j, "time_offset")) g.time_offset = get_number(*t, join(path, "time_offset"));
  return g;
}

ImportRecord parse_import(const json& j) {
  const std::string path = "import";
  require_object(j, path);
  ImportRecord r;
  r.format = get_string(require(j, "format", path), "import.format");
  const auto side = [&](const char* name, ImportRecord::Side& d) {
    const std::string p = join(path, name);
    const json* o = optional_member(j, name);
    if (!o) return;
    require_object(*o, p);
    if (const json* f = optional_member(*o, "file")) d.file = get_string(*f, join(p, "file"));
    if (const json* rot = optional_member(*o, "rotation")) {
      const std::string name_ = get_string(*rot, join(p, "rotation"));
      const auto c = rotation_convention_from_string(name_);
      if (!c) fail(join(p, "rotation"), "unknown rotation convention \"" + name_ + "\"");
      d.rotation = *c;
    }
    if (const json* u = optional_member(*o, "unit")) d.unit = get_string(*u, join(p, "unit"));
    if (const json* q = optional_member(*o, "poses")) d.poses = get_string(*q, join(p, "poses"));
  };
  side("robot", r.robot);
  side("camera", r.camera);
  return r;
}

std::vector<SessionCorrection> parse_corrections(const json& j) {
  const std::string path = "corrections";
  if (!j.is_array()) fail(path, "expected an array, got " + describe(j));
  std::vector<SessionCorrection> out;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string p = at_index(path, i);
    require_object(j[i], p);
    SessionCorrection c;
    if (const json* o = optional_member(j[i], "options")) {
      if (!o->is_array()) fail(join(p, "options"), "expected an array of strings, got " + describe(*o));
      for (std::size_t k = 0; k < o->size(); ++k)
        c.options.push_back(get_string((*o)[k], at_index(join(p, "options"), k)));
    }
    if (const json* d = optional_member(j[i], "description")) c.description = get_string(*d, join(p, "description"));
    out.push_back(std::move(c));
  }
  return out;
}

Session parse_session_checked(std::string_view json_text);

Session parse_session(std::string_view json_text) {
  try {
    return parse_session_checked(json_text);
  } catch (const json::exception& e) {
    // Every check above runs before nlohmann could throw; this is a safety net only.
    throw SessionError(std::string("invalid session: ") + e.what());
  }
}

Session parse_session_checked(std::string_view json_text) {
  const json doc = parse_text(json_text, "session");
  if (!doc.is_object()) fail("", "expected a JSON object at the top level, got " + describe(doc));
  Session s;
  const std::string format = get_string(require(doc, "format", ""), "format");
  if (format != "hec-session") fail("format", "expected \"hec-session\", got \"" + format + "\"");
  const int version = get_int(require(doc, "version", ""), "version");
  if (version != 1) fail("version", "unsupported version " + std::to_string(version) + " (this reader knows 1)");
  s.length_unit = get_string(require(doc, "length_unit", ""), "length_unit");
  check_unit(s.length_unit, "length_unit");
  const std::string setup = get_string(require(doc, "setup", ""), "setup");
  const auto parsed_setup = setup_from_string(setup);
  if (!parsed_setup) fail("setup", "unknown setup \"" + setup + "\" (expected \"eye-in-hand\" or \"eye-to-hand\")");
  s.setup = *parsed_setup;
  if (const json* r = optional_member(doc, "robot")) {
    require_object(*r, "robot");
    if (const json* m = optional_member(*r, "model")) s.robot_model = get_string(*m, "robot.model");
  }
  if (const json* c = optional_member(doc, "camera")) s.camera = parse_camera(*c);
  if (const json* t = optional_member(doc, "target")) s.target = parse_target(*t);

  if (const json* r = optional_member(doc, "robot_stream")) s.robot_stream = parse_stream(*r);
  const json& frames = require(doc, "frames", "");
  if (!frames.is_array()) fail("frames", "expected an array, got " + describe(frames));
  if (frames.empty()) fail("frames", "empty (a session needs at least one frame)");
  std::map<int, std::size_t> seen;
  s.frames.reserve(frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string path = at_index("frames", i);
    SessionFrame f = parse_frame(frames[i], path, !s.robot_stream.empty());
    check_corners(f, s.target, path);
    const auto [it, inserted] = seen.emplace(f.index, i);
    if (!inserted)
      fail(join(path, "index"), "duplicate frame index " + std::to_string(f.index) + " (also in frames[" +
                                    std::to_string(it->second) + "])");
    s.frames.push_back(std::move(f));
  }
  if (const json* g = optional_member(doc, "ground_truth")) s.ground_truth = parse_truth(*g, s.setup);
  if (const json* i = optional_member(doc, "import")) s.import = parse_import(*i);
  if (const json* c = optional_member(doc, "corrections")) s.corrections = parse_corrections(*c);
  s.extra = extras_of(doc, {"format", "version", "length_unit", "setup", "robot", "camera", "target", "frames",
                            "robot_stream", "ground_truth", "import", "corrections"});
  return s;
}

ResultTransforms parse_result(std::string_view json_text) {
  const json doc = parse_text(json_text, "result");
  if (!doc.is_object()) fail("", "expected a JSON object at the top level, got " + describe(doc));
  ResultTransforms r;
  const bool in_hand = doc.contains("hand_T_camera"), to_hand = doc.contains("base_T_camera");
  if (in_hand == to_hand) fail("", "expected exactly one of hand_T_camera or base_T_camera");
  r.setup = in_hand ? Setup::eye_in_hand : Setup::eye_to_hand;
  if (const json* s = optional_member(doc, "setup")) {
    const auto st = setup_from_string(get_string(*s, "setup"));
    if (!st || *st != r.setup) fail("setup", "does not match the transform given");
  }
  r.length_unit = get_string(require(doc, "length_unit", ""), "length_unit");
  check_unit(r.length_unit, "length_unit");
  r.X = get_pose(doc[std::string(x_name(r.setup))], std::string(x_name(r.setup)));
  if (const json* y = optional_member(doc, y_name(r.setup))) r.Y = get_pose(*y, std::string(y_name(r.setup)));
  if (const json* t = optional_member(doc, "time_offset")) {
    require_object(*t, "time_offset");
    r.time_offset = get_number(require(*t, "seconds", "time_offset"), "time_offset.seconds");
  }
  return r;
}

}  // namespace hec
