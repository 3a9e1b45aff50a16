// Implementation of hec.session with nlohmann-json (ordered, so files keep a stable field order).
module;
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

import hec.check;

namespace hec {
namespace {

using json = nlohmann::ordered_json;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw SessionError(path.empty() ? what : path + ": " + what);
}

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}
std::string at_index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string describe(const json& j) {
  if (j.is_string()) return "a string";
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "a number";
}

/// Rejects deep nesting before nlohmann builds (and later recursively destroys) the tree.
void check_depth(std::string_view text) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      if (++depth > max_json_depth)
        fail("", "nesting deeper than " + std::to_string(max_json_depth) + " levels at byte " + std::to_string(i));
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

/// Where the parser is, as a field path (`frames[3].base_T_hand.t[1]`), from nlohmann's events.
class PathTracker {
 public:
  bool operator()(int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        element_started();
        stack_.push_back({event == E::array_start, {}, -1});
        break;
      case E::object_end:
      case E::array_end:
        if (!stack_.empty()) stack_.pop_back();
        break;
      case E::key:
        if (!stack_.empty() && parsed.is_string()) stack_.back().key = parsed.get<std::string>();
        break;
      case E::value:
        // Members of objects are reported after their key; elements of arrays counted here.
        element_started();
        break;
    }
    return true;
  }
  /// The path of the value being read now (the next element of the innermost array).
  std::string next_value_path() const {
    std::string p;
    for (std::size_t i = 0; i < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      const bool last = i + 1 == stack_.size();
      if (f.is_array) p += "[" + std::to_string(last ? f.index + 1 : f.index) + "]";
      else if (!f.key.empty()) p += (p.empty() ? "" : ".") + f.key;
    }
    return p;
  }

 private:
  struct Frame {
    bool is_array;
    std::string key;
    long index;
  };
  void element_started() {
    if (!stack_.empty() && stack_.back().is_array) ++stack_.back().index;
  }
  std::vector<Frame> stack_;
};

json parse_text(std::string_view text, std::string_view what) {
  std::size_t first = 0;
  while (first < text.size() && (text[first] == ' ' || text[first] == '\n' || text[first] == '\r' || text[first] == '\t'))
    ++first;
  if (first == text.size()) fail("", std::string("empty input (no JSON ") + std::string(what) + ")");
  check_depth(text);
  // Parsed plainly: the callback parser, which tracks the field path for the message of a
  // number out of range, costs time quadratic in the number of frames (it scans the parent
  // container at every object end). Only such an error makes it read the text a second time.
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line L, column C: ..."; e.byte
    // counts the characters read, so the offending one is at offset byte - 1.
    std::string msg = e.what();
    const auto colon = msg.find(": ");
    if (colon != std::string::npos) msg = msg.substr(colon + 2);
    fail("", "invalid JSON at byte " + std::to_string(e.byte > 0 ? e.byte - 1 : 0) + ": " + msg);
  } catch (const json::out_of_range&) {
    // A number too large for a double ("1e999"): read again, following the path to it.
    auto tracker = std::make_shared<PathTracker>();
    try {
      (void)json::parse(text.begin(), text.end(), [tracker](int depth, json::parse_event_t event, json& parsed) {
        return (*tracker)(depth, event, parsed);
      });
    } catch (const json::out_of_range& e) {
      const std::string msg = e.what();
      const auto a = msg.find('\''), b = msg.rfind('\'');
      const std::string token = a != std::string::npos && b > a ? msg.substr(a + 1, b - a - 1) : std::string();
      fail(tracker->next_value_path(), "non-finite number " + token);
    }
    fail("", "invalid JSON: a number out of range");
  } catch (const json::exception& e) {
    fail("", std::string("invalid JSON: ") + e.what());
  }
}

const json& require(const json& obj, std::string_view key, const std::string& path) {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(join(path, key), "missing");
  return *it;
}

/// The member or nullptr when it is absent or null.
const json* optional_member(const json& obj, std::string_view key) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return nullptr;
  return &*it;
}

void require_object(const json& j, const std::string& path) {
  if (!j.is_object()) fail(path, "expected an object, got " + describe(j));
}

double get_number(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "expected a number, got " + describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "non-finite number");
  return v;
}

int get_int(const json& j, const std::string& path) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) <= 2147483647.0) return static_cast<int>(v);
    fail(path, "expected an integer, got " + j.dump());
  }
  if (!j.is_number_integer()) fail(path, "expected an integer, got " + describe(j));
  if (j.is_number_unsigned()) {
    const auto u = j.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) fail(path, "integer out of range");
    return static_cast<int>(u);
  }
  const auto v = j.get<std::int64_t>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) fail(path, "integer out of range");
  return static_cast<int>(v);
}

std::string get_string(const json& j, const std::string& path) {
  if (!j.is_string()) fail(path, "expected a string, got " + describe(j));
  return j.get<std::string>();
}

std::vector<double> get_numbers(const json& j, const std::string& path) {
  if (!j.is_array()) fail(path, "expected an array of numbers, got " + describe(j));
  std::vector<double> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(get_number(j[i], at_index(path, i)));
  return out;
}

template <std::size_t N>
std::array<double, N> get_fixed(const json& j, const std::string& path) {
  if (!j.is_array()) fail(path, "expected an array of " + std::to_string(N) + " numbers, got " + describe(j));
  if (j.size() != N)
    fail(path, "expected " + std::to_string(N) + " numbers, got " + std::to_string(j.size()));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = get_number(j[i], at_index(path, i));
  return out;
}

Pose get_pose(const json& j, const std::string& path) {
  require_object(j, path);
  const auto q = get_fixed<4>(require(j, "q", path), join(path, "q"));
  const auto t = get_fixed<3>(require(j, "t", path), join(path, "t"));
  const Quat quat{q[0], q[1], q[2], q[3]};
  const double n = quat.norm();
  // docs/session-format.md: readers normalise q and reject |q| outside [0.9, 1.1].
  if (!(std::abs(n - 1) <= quaternion_norm_tolerance))
    fail(join(path, "q"), "quaternion norm " + short_number(n) + " outside [0.9, 1.1]");
  // A quaternion that is unit to rounding is kept as written, so that reading what was written
  // gives back the same numbers (normalising again would move the last bits).
  const bool unit = std::abs(n - 1.0) <= 4 * std::numeric_limits<double>::epsilon();
  return Pose{unit ? quat : quat * (1.0 / n), Vector3<double>(t[0], t[1], t[2])};
}

json pose_json(const Pose& p) {
  json j = json::object();
  j["q"] = json::array({p.q.w, p.q.x, p.q.y, p.q.z});
  j["t"] = json::array({p.t.x(), p.t.y(), p.t.z()});
  return j;
}

std::string extras_of(const json& obj, std::initializer_list<std::string_view> known) {
  json extra = json::object();
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool is_known = false;
    for (auto k : known) is_known = is_known || it.key() == k;
    if (!is_known) extra[it.key()] = it.value();
  }
  return extra.empty() ? std::string() : extra.dump();
}

void append_extras(json& obj, const std::string& extra) {
  if (extra.empty()) return;
  const json e = json::parse(extra, nullptr, false);
  if (!e.is_object()) return;
  for (auto it = e.begin(); it != e.end(); ++it)
    if (!obj.contains(it.key())) obj[it.key()] = it.value();
}

SessionFrame parse_frame(const json& j, const std::string& path, bool has_stream) {
  require_object(j, path);
  SessionFrame f;
  f.index = get_int(require(j, "index", path), join(path, "index"));
  if (f.index < 0) fail(join(path, "index"), "negative frame index " + std::to_string(f.index));
  if (const json* t = optional_member(j, "time")) f.time = get_number(*t, join(path, "time"));
  else if (has_stream) fail(join(path, "time"), "missing (frames of a session with a robot_stream need their time)");
  if (const json* h = has_stream ? optional_member(j, "base_T_hand") : &require(j, "base_T_hand", path))
    f.base_T_hand = get_pose(*h, join(path, "base_T_hand"));
  if (const json* c = optional_member(j, "camera_T_target"))
    f.camera_T_target = get_pose(*c, join(path, "camera_T_target"));
  if (const json* q = optional_member(j, "joints")) f.joints = get_numbers(*q, join(path, "joints"));
  if (const json* im = optional_member(j, "image")) f.image = get_string(*im, join(path, "image"));
  f.extra = extras_of(j, {"index", "time", "base_T_hand", "camera_T_target", "joints", "image"});
  return f;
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
      fail(join(p, "time"), "not increasing (" + json(sample.time).dump() + " after " + json(out.back().time).dump() + ")");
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
  if (const json* d = optional_member(j, "distortion")) c.distortion = get_numbers(*d, "camera.distortion");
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
  return t;
}

GroundTruth parse_truth(const json& j, Setup setup) {
  const std::string path = "ground_truth";
  require_object(j, path);
  const Setup other = setup == Setup::eye_in_hand ? Setup::eye_to_hand : Setup::eye_in_hand;
  if (j.contains(x_name(other)) && !j.contains(x_name(setup)))
    fail(join(path, x_name(other)),
         std::string("given for an ") + std::string(to_string(setup)) + " session, expected " + std::string(x_name(setup)));
  GroundTruth g;
  g.X = get_pose(require(j, x_name(setup), path), join(path, x_name(setup)));
  if (const json* y = optional_member(j, y_name(setup))) g.Y = get_pose(*y, join(path, y_name(setup)));
  if (const json* t = optional_member(j, "time_offset")) g.time_offset = get_number(*t, join(path, "time_offset"));
  return g;
}

void check_unit(const std::string& unit, const std::string& path) {
  if (unit != "m" && unit != "mm") fail(path, "unknown length unit \"" + unit + "\" (expected \"m\" or \"mm\")");
}

}  // namespace

ResultTolerance default_tolerance(std::string_view length_unit) {
  return {0.1, 1.0 * metres_per_unit("mm") / metres_per_unit(length_unit), std::string(length_unit)};
}

GuidanceOptions guidance_defaults(const Session& s) {
  GuidanceOptions g;
  const double mm = metres_per_unit("mm") / metres_per_unit(s.length_unit);
  g.fulcrum_tolerance = 2 * mm;
  g.trocar_tolerance = 0.5 * mm;
  const bool board = s.target && s.target->type == "chessboard" && s.target->cols > 0 && s.target->rows > 0;
  if (board) {
    // The board's centre, in the frame of its first inner corner.
    g.target_point = Vector3<double>(0.5 * (s.target->cols - 1) * s.target->square,
                                     0.5 * (s.target->rows - 1) * s.target->square, 0);
  }
  if (board && s.camera && s.camera->width > 0 && s.camera->height > 0) {
    // The whole board must stay in the image: its inner corners, the squares around them and
    // the white border that the corner detector needs (taken as one more square).
    const auto& K = s.camera->K;
    g.camera = CameraImage{K[0], K[4], K[2], K[5], s.camera->width, s.camera->height, s.camera->distortion};
    const double q = s.target->square, w = (s.target->cols + 1) * q, h = (s.target->rows + 1) * q;
    g.target_outline = {{-2 * q, -2 * q, 0}, {w, -2 * q, 0}, {w, h, 0}, {-2 * q, h, 0}};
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
    const auto [it, inserted] = seen.emplace(f.index, i);
    if (!inserted)
      fail(join(path, "index"), "duplicate frame index " + std::to_string(f.index) + " (also in frames[" +
                                    std::to_string(it->second) + "])");
    s.frames.push_back(std::move(f));
  }
  if (const json* g = optional_member(doc, "ground_truth")) s.ground_truth = parse_truth(*g, s.setup);
  s.extra = extras_of(doc, {"format", "version", "length_unit", "setup", "robot", "camera", "target", "frames",
                            "robot_stream", "ground_truth"});
  return s;
}

std::string to_json(const Session& s) {
  check_unit(s.length_unit, "length_unit");
  json doc = json::object();
  doc["format"] = "hec-session";
  doc["version"] = 1;
  doc["length_unit"] = s.length_unit;
  doc["setup"] = std::string(to_string(s.setup));
  if (s.robot_model) doc["robot"] = json{{"model", *s.robot_model}};
  if (s.camera) {
    json c = json::object();
    c["width"] = s.camera->width;
    c["height"] = s.camera->height;
    c["K"] = s.camera->K;
    c["distortion"] = s.camera->distortion;
    doc["camera"] = c;
  }
  if (s.target) {
    json t = json::object();
    t["type"] = s.target->type;
    t["cols"] = s.target->cols;
    t["rows"] = s.target->rows;
    t["square"] = s.target->square;
    doc["target"] = t;
  }
  json frames = json::array();
  for (const SessionFrame& f : s.frames) {
    json j = json::object();
    j["index"] = f.index;
    if (f.time) j["time"] = *f.time;
    if (f.base_T_hand) j["base_T_hand"] = pose_json(*f.base_T_hand);
    j["camera_T_target"] = f.camera_T_target ? pose_json(*f.camera_T_target) : json(nullptr);
    if (f.joints) j["joints"] = *f.joints;
    if (f.image) j["image"] = *f.image;
    append_extras(j, f.extra);
    frames.push_back(std::move(j));
  }
  doc["frames"] = std::move(frames);
  if (!s.robot_stream.empty()) {
    json stream = json::array();
    for (const StreamSample& r : s.robot_stream) {
      json j = json::object();
      j["time"] = r.time;
      j["base_T_hand"] = pose_json(r.base_T_hand);
      if (!r.joints.empty()) j["joints"] = r.joints;
      stream.push_back(std::move(j));
    }
    doc["robot_stream"] = std::move(stream);
  }
  if (s.ground_truth) {
    json g = json::object();
    g[std::string(x_name(s.setup))] = pose_json(s.ground_truth->X);
    if (s.ground_truth->Y) g[std::string(y_name(s.setup))] = pose_json(*s.ground_truth->Y);
    if (s.ground_truth->time_offset) g["time_offset"] = *s.ground_truth->time_offset;
    doc["ground_truth"] = g;
  }
  append_extras(doc, s.extra);
  return doc.dump(2) + "\n";
}

std::vector<Observation> observations(const Session& s, double time_offset) {
  if (!s.robot_stream.empty()) {
    const std::vector<TimedFrame> timed = timed_frames(s);
    return stream_observations(s.robot_stream, timed, time_offset, default_max_gap(s.robot_stream));
  }
  std::vector<Observation> out;
  out.reserve(s.frames.size());
  for (const SessionFrame& f : s.frames) out.push_back({f.index, f.base_T_hand.value_or(Pose::identity()), f.camera_T_target});
  return out;
}

CalibrationResult calibrate_session(const Session& s, const CalibrationOptions& options, const StreamOptions& stream,
                                    const Progress& progress) {
  if (s.robot_stream.empty()) return calibrate(observations(s), s.setup, options, progress);
  return calibrate_stream(s.robot_stream, timed_frames(s), s.setup, options, stream, progress);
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
  if (out.target) out.target->square *= k;
  if (out.ground_truth) {
    out.ground_truth->X = out.ground_truth->X.scaled(k);
    if (out.ground_truth->Y) out.ground_truth->Y = out.ground_truth->Y->scaled(k);
  }
  return out;
}

std::string pose_to_json(const Pose& pose) { return pose_json(pose).dump(); }

namespace {
json vec3_json(const Vector3<double>& v) { return json::array({v.x(), v.y(), v.z()}); }
}  // namespace

json quality_json(const QualityReport& q) {
  json j = json::object();
  j["verdict"] = std::string(to_string(q.verdict));
  j["reasons"] = q.reasons();
  j["notes"] = q.notes();
  json findings = json::array();
  for (const auto& f : q.findings) findings.push_back({{"code", f.code}, {"alarming", f.alarming}, {"text", f.text}});
  j["findings"] = std::move(findings);
  j["tolerance"] = {{"rotation_deg", q.tolerance.rotation_deg}, {"translation", q.tolerance.translation}};
  j["three_sigma"] = q.rotation_3sigma_deg && q.translation_3sigma
                         ? json{{"rotation_deg", *q.rotation_3sigma_deg}, {"translation", *q.translation_3sigma}}
                         : json(nullptr);
  if (q.least_determined) {
    const auto& l = *q.least_determined;
    j["least_determined"] = {{"rotation_axis", vec3_json(l.rotation_axis)},
                             {"rotation_deg", l.rotation_deg},
                             {"translation_direction", vec3_json(l.translation_direction)},
                             {"translation", l.translation}};
  } else {
    j["least_determined"] = nullptr;
  }
  j["axis_spread_deg"] = q.axis_spread_deg;
  j["principal_camera_axis"] = vec3_json(q.principal_camera_axis);
  j["missing_rotation_axis"] = vec3_json(q.missing_rotation_axis);
  j["median_rotation_deg"] = q.median_rotation_deg;
  j["noise"] = q.noise ? json{{"camera_share", q.noise->camera_share}, {"robot_share", q.noise->robot_share}}
                       : json(nullptr);
  j["frames_used"] = q.frames_used;
  j["frames_rejected"] = q.frames_rejected;
  return j;
}

namespace {
json uncertainty_json(const std::optional<CalibrationResult::Uncertainty>& u) {
  if (!u) return nullptr;
  return {{"rotation_deg", u->rotation_deg}, {"translation", u->translation}, {"translation_xyz", vec3_json(u->translation_xyz)}};
}

json suggestion_json(const PoseSuggestion& s) {
  json j = json::object();
  j["base_T_hand"] = pose_json(s.base_T_hand);
  j["predicted_uncertainty"] = uncertainty_json(s.predicted);
  j["camera_rotation_axis"] = s.camera_rotation_axis ? vec3_json(*s.camera_rotation_axis) : json(nullptr);
  j["instruction"] = s.instruction;
  j["from_frame"] = s.from_frame;
  j["step"] = {{"rotation_deg", s.step_rotation_deg}, {"translation", s.step_translation}};
  j["predicted_camera_T_target"] = s.predicted ? pose_json(s.camera_T_target) : json(nullptr);
  j["score"] = s.score;
  return j;
}
}  // namespace

std::string next_pose_to_json(const NextPose& n, Setup setup, std::string_view length_unit) {
  json j = json::object();
  if (!n.suggestions.empty()) j = suggestion_json(n.suggestions.front());
  j["current_uncertainty"] = uncertainty_json(n.current ? n.current->uncertainty : std::nullopt);
  j["basis"] = n.basis;
  if (n.basis != "information") j["generic_reason"] = n.generic_reason;
  j["current_frame"] = n.current_frame;
  j["setup"] = std::string(to_string(setup));
  j["length_unit"] = std::string(length_unit);
  j["step_limit"] = {{"rotation_deg", n.step_limit.rotation_deg}, {"translation", n.step_limit.translation}};
  if (n.fulcrum) {
    const auto& f = *n.fulcrum;
    j["fulcrum"] = {{"point", vec3_json(f.point)},
                    {"line_point", vec3_json(f.line_point)},
                    {"line_direction", vec3_json(f.line_direction)},
                    {"rms_distance", f.rms_distance},
                    {"point_sigma", f.point_sigma},
                    {"uncertain_direction", vec3_json(f.uncertain_direction)},
                    {"source", f.given ? "option" : "session"}};
  } else {
    j["fulcrum"] = nullptr;
  }
  if (n.current) {
    j[std::string(x_name(setup))] = pose_json(n.current->X);
    j["quality"] = quality_json(n.current->quality);
  } else {
    j["quality"] = nullptr;
  }
  json alts = json::array();
  for (std::size_t i = 1; i < n.suggestions.size(); ++i) alts.push_back(suggestion_json(n.suggestions[i]));
  j["alternatives"] = std::move(alts);
  return j.dump(2) + "\n";
}

namespace {
json result_object(const CalibrationResult& r, std::string_view length_unit) {
  json doc = json::object();
  doc[std::string(x_name(r.setup))] = pose_json(r.X);
  doc[std::string(y_name(r.setup))] = pose_json(r.Y);
  doc["setup"] = std::string(to_string(r.setup));
  doc["length_unit"] = std::string(length_unit);
  doc["frames_used"] = r.frames_used.size();
  doc["frames_rejected"] = r.frames_rejected;
  doc["frames_skipped"] = r.frames_skipped;
  doc["frames_used_indices"] = r.frames_used;
  doc["motions_total"] = r.motions_total;
  doc["motions_preselected"] = r.motions_preselected;
  doc["pairs_selected"] = r.pairs_selected;
  doc["motions_selected"] = r.motions_selected;
  doc["motions_inlier"] = r.motions_inlier;
  doc["condition_number"] = r.condition_number;
  doc["singular_values"] = r.singular_values;
  doc["rotation_rms_deg"] = r.rotation_rms_deg;
  doc["translation_rms"] = r.translation_rms;
  if (r.uncertainty) {
    const auto& u = *r.uncertainty;
    doc["uncertainty"] = {{"rotation_deg", u.rotation_deg},
                          {"translation", u.translation},
                          {"translation_xyz", json::array({u.translation_xyz.x(), u.translation_xyz.y(), u.translation_xyz.z()})}};
  }
  doc["quality"] = quality_json(r.quality);
  if (r.time_offset) {
    const auto& t = *r.time_offset;
    json o = json::object();
    o["seconds"] = t.seconds;
    o["uncertainty"] = t.uncertainty ? json(*t.uncertainty) : json(nullptr);
    o["estimated"] = t.estimated;
    if (t.estimated) {
      o["coarse_seconds"] = t.coarse_seconds;
      o["correlation_peak"] = t.correlation_peak;
    }
    doc["time_offset"] = std::move(o);
    doc["frames_uncovered"] = r.frames_uncovered;
  }
  json errors = json::array();
  for (const FrameError& e : r.frame_errors) {
    json j = json::object();
    j["index"] = e.index;
    j["rejected"] = e.rejected;
    j["difference_norm"] = e.difference_norm;
    j["euler_deg"] = json::array({e.euler_deg.x(), e.euler_deg.y(), e.euler_deg.z()});
    j["rotation_deg"] = e.rotation_deg;
    j["translation"] = e.translation;
    j["relative_rotation_deg"] = e.relative_rotation_deg;
    j["relative_translation"] = e.relative_translation;
    errors.push_back(std::move(j));
  }
  doc["frame_errors"] = std::move(errors);
  return doc;
}
}  // namespace

std::string result_to_json(const CalibrationResult& r, std::string_view length_unit) {
  return result_object(r, length_unit).dump(2) + "\n";
}

std::string result_to_json(const CalibrationResult& r, std::string_view length_unit,
                           const CalibrationOptions& o) {
  json doc = result_object(r, length_unit);
  json opt = json::object();
  opt["method"] = std::string(to_string(o.method));
  opt["min_angle_deg"] = o.min_angle_deg;
  opt["max_angle_deg"] = o.max_angle_deg;
  opt["pair_fraction"] = o.pair_fraction;
  opt["pair_count"] = o.pair_count ? json(*o.pair_count) : json(nullptr);
  opt["ransac_rotation_threshold_deg"] = o.ransac_rotation_threshold_deg ? json(*o.ransac_rotation_threshold_deg) : json(nullptr);
  opt["ransac_translation_threshold"] = o.ransac_translation_threshold ? json(*o.ransac_translation_threshold) : json(nullptr);
  opt["ransac_confidence"] = o.ransac_confidence;
  opt["seed"] = o.seed;
  opt["refine"] = o.refine;
  opt["tolerance"] = {{"rotation_deg", o.tolerance.rotation_deg}, {"translation", o.tolerance.translation}};
  doc["options"] = std::move(opt);
  return doc.dump(2) + "\n";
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
