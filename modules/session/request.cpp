// hec.session: one calibration request for every front end. The fields and their checks are
// written once, here: the command line turns its words into this JSON object
// (native/request_options.cpp), the page and Python hand theirs in as they are.
module;
#include <nlohmann/json.hpp>
#include <array>
#include <cmath>
#include <functional>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>
module hec.session;

import :json_fields;
import hec.check;

namespace hec {

namespace {

using Kind = RequestField::Kind;

// The fields, in the order `hec calibrate --help` lists them. `sample` is a valid value other
// than the default (the front ends' agreement test sets each in turn).
constexpr std::array<RequestField, 23> fields{{
    {"method", "--method", "NAME", "robust | best-pairs | all-pairs | temporal (default robust)", Kind::text,
     "\"best-pairs\""},
    {"min_angle_deg", "--min-angle", "DEG", "Pre-selection: smallest camera rotation angle (default 10)", Kind::number,
     "12"},
    {"max_angle_deg", "--max-angle", "DEG", "Pre-selection: largest camera rotation angle (default 170)", Kind::number,
     "150"},
    {"pair_fraction", "--pair-fraction", "F", "Fraction of movement pairs kept by best-pairs selection (default 0.3)",
     Kind::number, "0.2"},
    {"pair_count", "--pair-count", "N", "Number of movement pairs kept (wins over --pair-fraction)", Kind::integer,
     "300"},
    {"ransac_rotation_threshold_deg", "--ransac-rotation", "DEG", "RANSAC rotation threshold (default: from the data)",
     Kind::number, "2"},
    {"ransac_translation_threshold", "--ransac-translation", "LENGTH",
     "RANSAC translation threshold in the session's unit (default: from the data)", Kind::number, "0.05"},
    {"ransac_confidence", "--ransac-confidence", "P", "RANSAC confidence (default 0.99)", Kind::number, "0.95"},
    {"seed", "--seed", "N", "RANSAC random seed (default 1)", Kind::integer, "3"},
    {"refine", "--no-refine", "", "Skip the non-linear refinement", Kind::switch_off, "false"},
    {"input_check", "--no-input-check", "",
     "Skip the input doctor (the check of the session's conventions, units and pairing before the solve)",
     Kind::switch_off, "false"},
    {"tolerance", "--tolerance", "ROT_DEG,LENGTH",
     "Verdict tolerance: good when 3 sigma is within it; LENGTH in the session's unit or with mm/m (default 0.1,1mm)",
     Kind::text, "\"0.2,2mm\""},
    {"time_offset", "--time-offset", "auto|SECONDS",
     "Robot stream: auto (estimate it, the default) or the offset: the image stamped t was taken at robot time t + "
     "offset",
     Kind::text, "0.02"},
    {"max_offset", "--max-offset", "SECONDS", "Robot stream: search the offset within +-SECONDS (default 1)",
     Kind::number, "0.5"},
    {"max_gap", "--max-gap", "SECONDS", "Robot stream: largest gap to interpolate across (default 5 stream periods)",
     Kind::number, "0.5"},
    {"criterion", "--criterion", "pose|image|auto",
     "What the refinement fits: pose (the frames' camera poses, the default), image (the reprojection of every corner; "
     "needs corners, target and intrinsics), or auto (image when the session has them)",
     Kind::text, "\"auto\""},
    {"robot_accuracy", "--robot-accuracy", "auto|estimated|exact|ROT_DEG,LENGTH",
     "Image criterion: the robot's pose accuracy (1 sigma per axis), exact, estimated (from the corners), or auto "
     "(estimated, and the hand corrections kept only where they predict the session's frames left out better than "
     "exact hand poses; the default)",
     Kind::text, "\"exact\""},
    {"refine_intrinsics", "--refine-intrinsics", "",
     "Image criterion: also refine focal lengths, principal point and distortion", Kind::switch_on, "true"},
    {"point", "--point", "X,Y,Z",
     "A working point in the camera frame (session unit; repeatable): the accuracy of the result there", Kind::points,
     "\"0,0,200\""},
    {"point_tolerance", "--point-tolerance", "LENGTH",
     "Verdict tolerance at the --point's: good when 3 sigma there is within LENGTH (session unit or with mm/m), in "
     "place of the translation's",
     Kind::text, "\"2mm\""},
    {"prior", "", "RESULT",
     "A stored result (hec calibrate --json) as a prior on X, its covariance plus prior_spread; the command line "
     "reads it from a file (--prior)",
     Kind::text, "null"},
    {"prior_spread", "", "ROT_DEG,LENGTH",
     "The spread of a re-mount (1 sigma per axis), added to the prior's covariance (--prior-spread; default none)",
     Kind::text, "null"},
    {"session_name", "", "NAME", "The session's file name in the input doctor's hec fix command lines", Kind::text,
     "\"s.json\""},
}};

[[noreturn]] void bad(std::string_view field, const std::string& what) { throw RequestError(std::string(field), what); }

double number_of(const json& v, std::string_view field) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) bad(field, "expected a number, got " + v.dump());
  return v.get<double>();
}

/// A whole number of at most `max`.
long long whole_of(const json& v, std::string_view field, long long min, long long max) {
  const double d = number_of(v, field);
  if (d != std::floor(d) || d < double(min) || d > double(max))
    bad(field,
        "expected a whole number from " + std::to_string(min) + " to " + std::to_string(max) + ", got " + v.dump());
  return static_cast<long long>(d);
}

bool boolean_of(const json& v, std::string_view field) {
  if (!v.is_boolean()) bad(field, "expected true or false, got " + v.dump());
  return v.get<bool>();
}

/// "2.5", "2.5mm" or "0.002m": the value and its unit ("" for the session's); empty when the text
/// is not one.
std::optional<std::pair<double, std::string>> length_in_text(std::string t) {
  std::string unit;
  if (t.size() > 2 && t.compare(t.size() - 2, 2, "mm") == 0) {
    unit = "mm";
    t.resize(t.size() - 2);
  } else if (t.size() > 1 && t.back() == 'm') {
    unit = "m";
    t.pop_back();
  }
  const json n = json::parse(t, nullptr, false);
  if (!n.is_number() || !std::isfinite(n.get<double>())) return std::nullopt;
  return std::pair{n.get<double>(), unit};
}

/// "ROT_DEG,LENGTH" with LENGTH optionally ending in mm or m; [rot, length]; or
/// {"rotation_deg", "translation"} (the length in the session's unit).
RotationAndLength rotation_and_length_of(const json& v, std::string_view field) {
  RotationAndLength r;
  if (v.is_object()) {
    const auto rot = v.find("rotation_deg"), len = v.find("translation");
    if (rot == v.end() || len == v.end()) bad(field, "expected {\"rotation_deg\": deg, \"translation\": length}");
    r.rotation_deg = number_of(*rot, field);
    r.length = number_of(*len, field);
  } else if (v.is_array()) {
    if (v.size() != 2) bad(field, "expected [rotation_deg, length]");
    r.rotation_deg = number_of(v[0], field);
    r.length = number_of(v[1], field);
  } else if (v.is_string()) {
    const std::string text = v.get<std::string>();
    const auto comma = text.find(',');
    const auto expected = [&] { bad(field, "expected ROT_DEG,LENGTH (e.g. 0.1,1mm), got \"" + text + "\""); };
    if (comma == std::string::npos) expected();
    const json rotation = json::parse(text.substr(0, comma), nullptr, false);
    const auto length = length_in_text(text.substr(comma + 1));
    if (!rotation.is_number() || !std::isfinite(rotation.get<double>()) || !length) expected();
    r.rotation_deg = rotation.get<double>();
    std::tie(r.length, r.length_unit) = *length;
  } else {
    bad(field, "expected ROT_DEG,LENGTH, [rotation_deg, length] or {rotation_deg, translation}, got " + v.dump());
  }
  return r;
}

/// A length "2.5", "2.5mm", "0.002m" or a number: the value and its unit ("" for the session's).
std::pair<double, std::string> length_of(const json& v, std::string_view field) {
  if (v.is_number()) return {number_of(v, field), ""};
  const auto length = v.is_string() ? length_in_text(v.get<std::string>()) : std::nullopt;
  if (!length) bad(field, "expected a length (e.g. 2mm), got " + v.dump());
  return *length;
}

/// Working points: "x,y,z", [x, y, z], or a list of either.
std::vector<Vector3<double>> points_of(const json& v, std::string_view field) {
  auto one = [&](const json& p) {
    json numbers = p;
    if (p.is_string()) numbers = json::parse("[" + p.get<std::string>() + "]", nullptr, false);
    if (!numbers.is_array() || numbers.size() != 3)
      bad(field, "expected a point X,Y,Z (e.g. 0,0,200), got " + p.dump());
    Vector3<double> x;
    for (int k = 0; k < 3; ++k) {
      if (!numbers[std::size_t(k)].is_number() || !std::isfinite(numbers[std::size_t(k)].get<double>()))
        bad(field, "expected a point X,Y,Z (e.g. 0,0,200), got " + p.dump());
      x[k] = numbers[std::size_t(k)].get<double>();
    }
    return x;
  };
  if (v.is_string() || (v.is_array() && v.size() == 3 && v[0].is_number())) return {one(v)};
  if (!v.is_array()) bad(field, "expected a point X,Y,Z or a list of points, got " + v.dump());
  std::vector<Vector3<double>> out;
  for (const auto& p : v) out.push_back(one(p));
  return out;
}

std::string name_of(const json& v, std::string_view field, std::initializer_list<std::string_view> allowed) {
  std::string list;
  for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
  if (!v.is_string()) bad(field, "expected one of " + list + ", got " + v.dump());
  const std::string s = v.get<std::string>();
  for (auto a : allowed)
    if (s == a) return s;
  bad(field, "expected one of " + list + ", got \"" + s + "\"");
}

}  // namespace

namespace {
/// `text` with every {key} replaced by name(key).
std::string spelt(const std::string& text, const std::function<std::string(std::string_view)>& name) {
  std::string out;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto close = text[i] == '{' ? text.find('}', i) : std::string::npos;
    if (close == std::string::npos) {
      out += text[i];
      continue;
    }
    const std::string_view key(text.data() + i + 1, close - i - 1);
    out += name ? name(key) : std::string(key);
    i = close;
  }
  return out;
}
}  // namespace

RequestError::RequestError(std::string field, const std::string& what)
    : std::invalid_argument(field + ": " + spelt(what, {})), field_(std::move(field)), message_(what) {}

std::string RequestError::message(const std::function<std::string(std::string_view key)>& name) const {
  return spelt(message_, name);
}

std::string RequestError::describe(const std::function<std::string(std::string_view key)>& name) const {
  return (name ? name(field_) : field_) + ": " + message(name);
}

std::span<const RequestField> calibration_request_fields() { return fields; }

const RequestField* request_field(std::string_view key) {
  for (const auto& f : fields)
    if (f.key == key) return &f;
  return nullptr;
}

CalibrationRequest calibration_request_from_json(std::string_view text) {
  const json j = json::parse(text.empty() ? std::string_view("{}") : text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw RequestError("options", "expected a JSON object of request fields");
  CalibrationRequest r;
  CalibrationOptions& o = r.options;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const json& v = it.value();
    if (!request_field(k)) bad(k, "not a field of a calibration request (docs/cli.md lists them)");
    if (v.is_null()) continue;  // null: the default
    if (k == "method") {
      o.method = *method_from_string(name_of(v, k, {"robust", "best-pairs", "all-pairs", "temporal"}));
    } else if (k == "min_angle_deg") {
      o.min_angle_deg = number_of(v, k);
    } else if (k == "max_angle_deg") {
      o.max_angle_deg = number_of(v, k);
    } else if (k == "pair_fraction") {
      o.pair_fraction = number_of(v, k);
    } else if (k == "pair_count") {
      o.pair_count = static_cast<std::size_t>(whole_of(v, k, 1, 100000000));
    } else if (k == "ransac_rotation_threshold_deg") {
      o.ransac_rotation_threshold_deg = number_of(v, k);
    } else if (k == "ransac_translation_threshold") {
      o.ransac_translation_threshold = number_of(v, k);
    } else if (k == "ransac_confidence") {
      o.ransac_confidence = number_of(v, k);
    } else if (k == "seed") {
      o.seed = static_cast<unsigned>(whole_of(v, k, 0, std::numeric_limits<unsigned>::max()));
    } else if (k == "refine") {
      o.refine = boolean_of(v, k);
    } else if (k == "input_check") {
      o.diagnosis.enabled = boolean_of(v, k);
    } else if (k == "tolerance") {
      r.tolerance = rotation_and_length_of(v, k);
    } else if (k == "time_offset") {
      if (!(v.is_string() && v.get<std::string>() == "auto")) {
        // The command line's words arrive as text: a number in a string is a number.
        const json n = v.is_string() ? json::parse(v.get<std::string>(), nullptr, false) : v;
        if (!n.is_number() || !std::isfinite(n.get<double>()))
          bad(k, "expected auto or seconds (e.g. 0.035), got " + v.dump());
        r.stream.time_offset = n.get<double>();
      }
    } else if (k == "max_offset") {
      r.stream.max_offset = number_of(v, k);
    } else if (k == "max_gap") {
      r.stream.max_gap = number_of(v, k);
    } else if (k == "criterion") {
      const std::string c = name_of(v, k, {"pose", "image", "auto"});
      r.criterion.kind = c == "pose"    ? CriterionRequest::Kind::pose
                         : c == "image" ? CriterionRequest::Kind::image
                                        : CriterionRequest::Kind::automatic;
    } else if (k == "robot_accuracy") {
      r.criterion.hand_corrections_by_held_out_frames = !(v.is_string() && v.get<std::string>() == "estimated");
      if (v.is_string() && v.get<std::string>() == "exact") {
        r.criterion.robot_accuracy = PoseAccuracy{0, 0};
      } else if (!(v.is_string() && (v.get<std::string>() == "auto" || v.get<std::string>() == "estimated"))) {
        const RotationAndLength a = rotation_and_length_of(v, k);
        if (!a.length_unit.empty())
          bad(k, "give the length in the session's unit (no mm or m): the accuracy is not converted");
        r.criterion.robot_accuracy = PoseAccuracy{a.rotation_deg, a.length};
      }
    } else if (k == "refine_intrinsics") {
      r.criterion.refine_intrinsics = boolean_of(v, k);
    } else if (k == "point") {
      o.points = points_of(v, k);
    } else if (k == "point_tolerance") {
      r.point_tolerance = length_of(v, k);
    } else if (k == "prior") {
      try {
        r.prior = parse_stored_calibration(v.is_string() ? v.get<std::string>() : v.dump());
      } catch (const SessionError& e) {
        bad(k, std::string("not a stored result: ") + e.what());
      }
    } else if (k == "prior_spread") {
      r.prior_spread = rotation_and_length_of(v, k);
    } else if (k == "session_name") {
      if (!v.is_string() || v.get<std::string>().empty()) bad(k, "expected a file name");
      r.session_name = v.get<std::string>();
    }
  }
  if (auto e = validate(r)) throw *e;
  return r;
}

std::optional<RequestError> validate(const CalibrationRequest& r) {
  const CalibrationOptions& o = r.options;
  auto error = [](std::string_view field, const std::string& what) {
    return std::optional<RequestError>(RequestError(std::string(field), what));
  };
  if (!(o.min_angle_deg >= 0 && o.min_angle_deg <= 180)) return error("min_angle_deg", "must lie in 0..180 degrees");
  if (!(o.max_angle_deg >= 0 && o.max_angle_deg <= 180)) return error("max_angle_deg", "must lie in 0..180 degrees");
  if (!(o.min_angle_deg < o.max_angle_deg))
    return error("min_angle_deg",
                 short_number(o.min_angle_deg) + " must be below {max_angle_deg} " + short_number(o.max_angle_deg));
  if (!(o.pair_fraction > 0 && o.pair_fraction <= 1)) return error("pair_fraction", "must lie in (0, 1]");
  if (o.ransac_rotation_threshold_deg && !(*o.ransac_rotation_threshold_deg > 0))
    return error("ransac_rotation_threshold_deg", "must be positive");
  if (o.ransac_translation_threshold && !(*o.ransac_translation_threshold > 0))
    return error("ransac_translation_threshold", "must be positive");
  if (!(o.ransac_confidence > 0 && o.ransac_confidence < 1)) return error("ransac_confidence", "must lie in (0, 1)");
  if (r.tolerance && !(r.tolerance->rotation_deg > 0 && r.tolerance->length > 0))
    return error("tolerance", "both values must be positive, got " + short_number(r.tolerance->rotation_deg) + "," +
                                  short_number(r.tolerance->length) + r.tolerance->length_unit);
  if (!(r.stream.max_offset >= 0 && r.stream.max_offset <= 3600))
    return error("max_offset", "must lie in 0..3600 seconds");
  if (r.stream.max_gap && !(*r.stream.max_gap > 0)) return error("max_gap", "must be a positive number of seconds");
  if (r.criterion.robot_accuracy &&
      !(r.criterion.robot_accuracy->rotation_deg >= 0 && r.criterion.robot_accuracy->translation >= 0))
    return error("robot_accuracy", "must not be negative");
  if (r.point_tolerance && !(r.point_tolerance->first > 0))
    return error("point_tolerance", "must be positive, got " + short_number(r.point_tolerance->first));
  if (r.point_tolerance && o.points.empty()) return error("point_tolerance", "needs a working point ({point})");
  if (o.points.size() > 100) return error("point", "at most 100 working points");
  if (r.prior_spread && !r.prior) return error("prior_spread", "needs a prior ({prior})");
  if (r.prior_spread && !(r.prior_spread->rotation_deg >= 0 && r.prior_spread->length >= 0))
    return error("prior_spread", "must not be negative");
  if (r.prior && r.criterion.kind != CriterionRequest::Kind::pose)
    return error("prior", "is applied under the pose criterion, not {criterion} " +
                              std::string(r.criterion.kind == CriterionRequest::Kind::image ? "image" : "auto"));
  if (r.criterion.kind == CriterionRequest::Kind::pose && r.criterion.refine_intrinsics)
    return error("refine_intrinsics", "needs the image criterion, not {criterion} pose");
  return std::nullopt;
}

CalibrationResult calibrate_session(const Session& s, const CalibrationRequest& request, const Progress& progress) {
  if (auto e = validate(request)) throw *e;
  if (request.stream.time_offset && s.robot_stream.empty())
    throw RequestError("time_offset", "the session has no robot_stream (its frames hold their own hand poses)");
  CalibrationOptions options = resolved_options(s, request);
  std::string note;
  const bool explicit_image = request.criterion.kind == CriterionRequest::Kind::image;
  options.image = choose_criterion(
      s, request.criterion, note,
      request.criterion.refine_intrinsics && !explicit_image ? "refine_intrinsics" : "criterion image");
  // auto: the criterion that predicts the session's own held-out frames better; with the robot's
  // accuracy estimated, the image criterion with and without hand corrections.
  std::optional<CalibrationResult::CriterionChoice> choice;
  const bool automatic = request.criterion.kind == CriterionRequest::Kind::automatic;
  const bool hand =
      options.image && !options.image->robot_accuracy && request.criterion.hand_corrections_by_held_out_frames;
  if (options.image && s.robot_stream.empty() && (automatic || hand)) {
    if (progress) progress("choosing the criterion on frames left out", 0);
    choice = choose_criterion_by_held_out_frames(observations(s), s.setup, options,
                                                 HeldOutCandidates{.pose = automatic, .exact_hand = hand});
    if (choice && !choice->image) options.image.reset();
    if (choice && choice->image && choice->hand && choice->hand->exact)
      options.image->robot_accuracy = PoseAccuracy{0, 0};
  }
  CalibrationResult r = calibrate_session(s, options, request.stream, progress);
  if (!note.empty()) r.image_fallback = note;
  if (choice && choice->hand && r.image) r.image->hand_choice = choice->hand;
  if (automatic) r.criterion_choice = choice;
  return r;
}

namespace {
/// The factor from a length in `unit` ("" for the session's own) to the session's unit.
double to_session_unit(const std::string& unit, const Session& s) {
  return unit.empty() ? 1.0 : metres_per_unit(unit) / metres_per_unit(s.length_unit);
}
}  // namespace

CalibrationOptions resolved_options(const Session& s, const CalibrationRequest& request) {
  CalibrationOptions options = request.options;
  options.tolerance = default_tolerance(s.length_unit);
  if (request.tolerance) {
    options.tolerance = {request.tolerance->rotation_deg,
                         request.tolerance->length * to_session_unit(request.tolerance->length_unit, s),
                         s.length_unit,
                         {}};
  }
  if (request.prior) {
    if (request.prior->setup != s.setup)
      throw RequestError("prior", "the stored calibration is " + std::string(to_string(request.prior->setup)) +
                                      ", the session " + std::string(to_string(s.setup)));
    const StoredCalibration p = in_unit(*request.prior, s.length_unit);
    Eigen::Matrix<double, 6, 6> C = p.X_covariance;
    if (request.prior_spread) {
      const auto& sp = *request.prior_spread;
      const double rot = sp.rotation_deg * std::numbers::pi / 180;
      const double len = sp.length * to_session_unit(sp.length_unit, s);
      for (int k = 0; k < 3; ++k) {
        C(k, k) += rot * rot;
        C(3 + k, 3 + k) += len * len;
      }
    }
    options.prior = CalibrationOptions::Prior{XPrior{p.X, C}, p.noise, 0.01};
  }
  if (request.point_tolerance) {
    const auto& [length, unit] = *request.point_tolerance;
    options.tolerance.at_point = length * to_session_unit(unit, s);
  }
  return options;
}

std::string result_to_json(const CalibrationResult& r, const Session& s, const CalibrationRequest& request) {
  CalibrationOptions options = resolved_options(s, request);
  std::string note;  // (the options as used: the criterion the session allowed)
  options.image = choose_criterion(s, request.criterion, note, "");
  return result_to_json(r, s.length_unit, options, request.session_name);
}

}  // namespace hec
