// embind layer of the browser viewer: the same hec modules as the command-line tool, with text
// (JSON) in and out. Errors come back as {"error": "<one line>"}, never as exceptions into JS.
#include <emscripten/bind.h>
#include <emscripten/val.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <optional>
#include <stdexcept>
#include <numbers>
#include <string>
#include <string_view>
#include <vector>
import hec;
import hec.session;
import hec.simulate;

namespace {

using nlohmann::json;

/// Most relative motions sent to the axis-sphere view (all selected ones are always kept).
constexpr std::size_t max_view_motions = 4000;
/// Every how many of n motions one is sent, to stay within max_view_motions.
std::size_t view_stride(std::size_t n) {
  return n > max_view_motions ? (n + max_view_motions - 1) / max_view_motions : 1;
}

/// {"error": message, "kind": session | calibration | input | internal} as text; the page shows
/// session errors as "<file name>: <message>", like the CLI. A message can quote the input, which
/// may not be UTF-8 (a binary file): such bytes become U+FFFD instead of making dump() throw.
std::string error_text(std::string_view what, std::string_view kind) {
  return json{{"error", std::string(what)}, {"kind", std::string(kind)}}.dump(-1, ' ', false,
                                                                              json::error_handler_t::replace);
}

json vec3(const hec::Vector3<double>& v) { return json::array({v.x(), v.y(), v.z()}); }

json pose_json(const hec::Pose& p) { return json{{"q", json::array({p.q.w, p.q.x, p.q.y, p.q.z})}, {"t", vec3(p.t)}}; }

/// Reads an optional number field; throws std::invalid_argument naming the field.
std::optional<double> number_field(const json& o, const char* name) {
  const auto it = o.find(name);
  if (it == o.end() || it->is_null()) return std::nullopt;
  if (!it->is_number() || !std::isfinite(it->get<double>()))
    throw std::invalid_argument(std::string("options.") + name + ": expected a finite number");
  return it->get<double>();
}

/// Calibration options from the page's JSON (the fields the CLI exposes); "" means defaults. The
/// tolerance defaults to the CLI's (0.1 deg, 1 mm in the session's unit).
hec::CalibrationOptions parse_options(const std::string& text, std::string_view length_unit) {
  hec::CalibrationOptions o;
  o.tolerance = hec::default_tolerance(length_unit);
  if (text.empty()) return o;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::invalid_argument("options: not a JSON object");
  if (const auto it = j.find("method"); it != j.end() && !it->is_null()) {
    const auto m = it->is_string() ? hec::method_from_string(it->get<std::string>()) : std::nullopt;
    if (!m) throw std::invalid_argument("options.method: expected robust, best-pairs, all-pairs or temporal");
    o.method = *m;
  }
  if (auto v = number_field(j, "min_angle_deg")) o.min_angle_deg = *v;
  if (auto v = number_field(j, "max_angle_deg")) o.max_angle_deg = *v;
  if (auto v = number_field(j, "pair_fraction")) o.pair_fraction = *v;
  if (auto v = number_field(j, "pair_count")) {
    if (*v < 1 || *v != std::floor(*v)) throw std::invalid_argument("options.pair_count: expected a positive integer");
    o.pair_count = static_cast<std::size_t>(*v);
  }
  if (auto v = number_field(j, "ransac_rotation_threshold_deg")) o.ransac_rotation_threshold_deg = *v;
  if (auto v = number_field(j, "ransac_translation_threshold")) o.ransac_translation_threshold = *v;
  if (auto v = number_field(j, "ransac_confidence")) o.ransac_confidence = *v;
  if (auto v = number_field(j, "seed")) {
    if (*v < 0 || *v != std::floor(*v)) throw std::invalid_argument("options.seed: expected a non-negative integer");
    o.seed = static_cast<unsigned>(*v);
  }
  if (const auto it = j.find("refine"); it != j.end() && !it->is_null()) {
    if (!it->is_boolean()) throw std::invalid_argument("options.refine: expected true or false");
    o.refine = it->get<bool>();
  }
  if (const auto it = j.find("tolerance"); it != j.end() && !it->is_null()) {
    if (!it->is_object()) throw std::invalid_argument("options.tolerance: expected {rotation_deg, translation}");
    if (auto v = number_field(*it, "rotation_deg")) o.tolerance.rotation_deg = *v;
    if (auto v = number_field(*it, "translation")) o.tolerance.translation = *v;
    if (!(o.tolerance.rotation_deg > 0 && o.tolerance.translation > 0))
      throw std::invalid_argument("options.tolerance: rotation_deg and translation must be positive");
  }
  if (o.min_angle_deg >= o.max_angle_deg)
    throw std::invalid_argument("options.min_angle_deg must be below options.max_angle_deg");
  return o;
}

/// Guidance options from the page's JSON (as `hec next-pose`): fulcrum "auto" | "none" | [x, y, z],
/// max_step {rotation_deg, translation}, candidates, seed; the session's defaults otherwise.
hec::GuidanceOptions parse_guidance_options(const std::string& text, const hec::Session& session) {
  hec::GuidanceOptions g = hec::guidance_defaults(session);
  if (text.empty()) return g;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::invalid_argument("guidance options: not a JSON object");
  if (const auto it = j.find("fulcrum"); it != j.end() && !it->is_null()) {
    if (it->is_string() && *it == "auto") {
      g.fulcrum_mode = hec::GuidanceOptions::FulcrumMode::automatic;
    } else if (it->is_string() && *it == "none") {
      g.fulcrum_mode = hec::GuidanceOptions::FulcrumMode::off;
    } else if (it->is_array() && it->size() == 3 && std::all_of(it->begin(), it->end(), [](const json& v) {
                 return v.is_number() && std::isfinite(v.get<double>());
               })) {
      g.fulcrum_mode = hec::GuidanceOptions::FulcrumMode::given;
      g.fulcrum_point = hec::Vector3<double>((*it)[0].get<double>(), (*it)[1].get<double>(), (*it)[2].get<double>());
    } else {
      throw std::invalid_argument("guidance.fulcrum: expected \"auto\", \"none\" or [x, y, z]");
    }
  }
  if (const auto it = j.find("max_step"); it != j.end() && !it->is_null()) {
    const auto r = it->is_object() ? number_field(*it, "rotation_deg") : std::nullopt;
    const auto t = it->is_object() ? number_field(*it, "translation") : std::nullopt;
    if (!r || !t || !(*r > 0 && *t > 0))
      throw std::invalid_argument("guidance.max_step: expected positive {rotation_deg, translation}");
    g.max_step = hec::StepLimit{*r, *t};
  }
  if (auto v = number_field(j, "candidates")) {
    if (*v < 1 || *v > 1e6 || *v != std::floor(*v))
      throw std::invalid_argument("guidance.candidates: expected 1 to 1000000");
    g.candidates = static_cast<int>(*v);
  }
  if (auto v = number_field(j, "seed")) {
    if (*v < 0 || *v != std::floor(*v)) throw std::invalid_argument("guidance.seed: expected a non-negative integer");
    g.seed = static_cast<unsigned>(*v);
  }
  return g;
}

/// Simulation options from JSON (field names as in hec::SimulationOptions).
hec::SimulationOptions parse_simulation_options(const std::string& text) {
  hec::SimulationOptions o;
  if (text.empty()) return o;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw std::invalid_argument("simulation options: not a JSON object");
  // A preset (like `hec simulate --preset`) fills in everything; explicit fields still win.
  if (const auto it = j.find("preset"); it != j.end()) {
    const std::string p = it->is_string() ? it->get<std::string>() : "";
    if (p != "alf1" && p != "alf2") throw std::invalid_argument("simulation.preset: expected alf1 or alf2");
    const auto seed = number_field(j, "seed").value_or(1.0);
    o = hec::alf_like_options(p == "alf1" ? 55 : 100, static_cast<std::uint64_t>(std::max(0.0, seed)));
  }
  if (const auto it = j.find("mode"); it != j.end()) {
    const std::string m = it->is_string() ? it->get<std::string>() : "";
    if (m == "endoscope")
      o.mode = hec::SimulationMode::endoscope;
    else if (m == "cone")
      o.mode = hec::SimulationMode::cone;
    else
      throw std::invalid_argument("simulation.mode: expected endoscope or cone");
  }
  if (const auto it = j.find("setup"); it != j.end()) {
    const auto s = it->is_string() ? hec::setup_from_string(it->get<std::string>()) : std::nullopt;
    if (!s) throw std::invalid_argument("simulation.setup: expected eye-in-hand or eye-to-hand");
    o.setup = *s;
  }
  auto num = [&](const char* name, double& out) {
    if (auto v = number_field(j, name)) out = *v;
  };
  if (auto v = number_field(j, "frames")) o.frames = static_cast<int>(*v);
  if (auto v = number_field(j, "seed")) o.seed = static_cast<std::uint64_t>(std::max(0.0, *v));
  if (auto v = number_field(j, "waypoints")) o.waypoints = static_cast<int>(*v);
  num("camera_rotation_noise_deg", o.camera_rotation_noise_deg);
  num("camera_translation_noise", o.camera_translation_noise);
  num("robot_rotation_noise_deg", o.robot_rotation_noise_deg);
  num("robot_translation_noise", o.robot_translation_noise);
  num("spike_fraction", o.spike_fraction);
  num("spike_rotation_deg", o.spike_rotation_deg);
  num("spike_translation", o.spike_translation);
  num("cone_half_angle_deg", o.cone_half_angle_deg);
  if (o.frames < 2 || o.frames > 5000) throw std::invalid_argument("simulation.frames: expected 2 to 5000");
  return o;
}

/// The simulated session as a session document (mm), truth under ground_truth.
hec::Session session_from_simulation(const hec::SimulatedSession& sim, const hec::SimulationOptions& o) {
  hec::Session s;
  s.length_unit = "mm";
  s.setup = sim.setup;
  s.robot_model = o.mode == hec::SimulationMode::endoscope ? "simulated endoscope robot" : "simulated (cone)";
  s.frames = hec::frames_from_observations(sim.frames);
  for (std::size_t i = 0; i < s.frames.size() && i < sim.times.size(); ++i) s.frames[i].time = sim.times[i];
  s.ground_truth = hec::GroundTruth{sim.truth_X(), sim.truth_Y(), std::nullopt};
  json extra;
  extra["simulation"] = {{"mode", o.mode == hec::SimulationMode::cone ? "cone" : "endoscope"},
                         {"seed", o.seed},
                         {"cone_half_angle_deg", o.cone_half_angle_deg},
                         {"spike_frames", sim.spike_frames}};
  s.extra = extra.dump();
  return s;
}

/// NaN (no value) as null, which JSON can hold.
json nan_to_null(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? json(x) : json(nullptr));
  return a;
}

/// The robot-stream options (time_offset "auto" or seconds, max_offset, max_gap) of the options JSON.
hec::StreamOptions parse_stream_options(const std::string& text) {
  hec::StreamOptions o;
  if (text.empty()) return o;
  const json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return o;
  if (const auto it = j.find("time_offset"); it != j.end() && !it->is_null()) {
    if (it->is_number() && std::isfinite(it->get<double>()))
      o.time_offset = it->get<double>();
    else if (!(it->is_string() && *it == "auto"))
      throw std::invalid_argument("options.time_offset: expected \"auto\" or seconds");
  }
  if (auto v = number_field(j, "max_offset")) {
    if (!(*v >= 0 && *v <= 3600)) throw std::invalid_argument("options.max_offset: expected 0 to 3600 s");
    o.max_offset = *v;
  }
  if (auto v = number_field(j, "max_gap")) {
    if (!(*v > 0)) throw std::invalid_argument("options.max_gap: expected a positive number of seconds");
    o.max_gap = *v;
  }
  return o;
}

/// What the views need beyond the CLI's JSON: trajectories and all motion axes.
json views_json(const hec::Session& session, const std::vector<hec::Observation>& obs,
                const hec::CalibrationResult& r) {
  json v;
  v["setup"] = std::string(hec::to_string(r.setup));
  v["length_unit"] = session.length_unit;
  v["X"] = pose_json(r.X);
  v["Y"] = pose_json(r.Y);
  v["singular_values"] = r.singular_values;
  v["condition_number"] = r.condition_number;
  // Trajectories in the robot base: the hand, and the camera (eye-in-hand: base_T_hand * X;
  // eye-to-hand the camera is fixed at X and the target moves: base_T_hand * Y).
  json hand = json::array(), moving = json::array();
  for (const auto& o : obs) {
    hand.push_back(pose_json(o.base_T_hand));
    moving.push_back(pose_json(o.base_T_hand * (r.setup == hec::Setup::eye_in_hand ? r.X : r.Y)));
  }
  v["base_T_hand"] = std::move(hand);
  v[r.setup == hec::Setup::eye_in_hand ? "base_T_camera" : "base_T_target"] = std::move(moving);
  if (session.ground_truth) v["truth_X"] = pose_json(session.ground_truth->X);
  // Motion axes: thin out evenly beyond max_view_motions, keeping every selected motion.
  const std::size_t n = r.motions.size();
  const std::size_t stride = view_stride(n);
  json motions = json::array();
  for (std::size_t i = 0; i < n; ++i) {
    const auto& m = r.motions[i];
    if (!m.selected && i % stride != 0) continue;
    motions.push_back({m.frame_i, m.frame_k, vec3(m.camera_axis), m.camera_angle_deg,
                       (m.preselected ? 1 : 0) + (m.selected ? 2 : 0) + (m.inlier ? 4 : 0)});
  }
  v["motions_format"] = "[frame_i, frame_k, camera_axis, angle_deg, 1 preselected | 2 selected | 4 inlier]";
  v["motions"] = std::move(motions);
  v["motions_total"] = n;
  json fe = json::array();
  for (const auto& e : r.frame_errors)
    fe.push_back({{"index", e.index},
                  {"rejected", e.rejected},
                  {"difference_norm", e.difference_norm},
                  {"rotation_deg", e.rotation_deg},
                  {"translation", e.translation},
                  {"relative_rotation_deg", e.relative_rotation_deg},
                  {"relative_translation", e.relative_translation}});
  v["frame_errors"] = std::move(fe);
  v["frames_used"] = r.frames_used;
  v["frames_rejected"] = r.frames_rejected;
  v["frames_skipped"] = r.frames_skipped;
  if (r.time_offset) {
    const auto& t = *r.time_offset;
    v["time_offset"] = {{"seconds", t.seconds},
                        {"uncertainty", t.uncertainty ? json(*t.uncertainty) : json(nullptr)},
                        {"estimated", t.estimated},
                        {"coarse_seconds", t.coarse_seconds},
                        {"correlation_peak", t.correlation_peak},
                        {"curve_offsets", t.curve_offsets},
                        {"curve_correlation", nan_to_null(t.curve_correlation)},
                        {"frames_uncovered", r.frames_uncovered},
                        {"robot_stream_poses", session.robot_stream.size()}};
  }
  return v;
}

hec::Progress js_progress(const emscripten::val& fn) {
  if (fn.isUndefined() || fn.isNull()) return {};
  return [fn](std::string_view stage, double fraction) { fn(std::string(stage), fraction); };
}

/// Runs `body`, turning every exception into {"error": ...}.
template <class F>
std::string guarded(F&& body) {
  try {
    return body();
  } catch (const hec::SessionError& e) {
    return error_text(e.what(), "session");
  } catch (const hec::CalibrationError& e) {
    return error_text(std::string("cannot calibrate: ") + e.what(), "calibration");
  } catch (const std::invalid_argument& e) {
    return error_text(e.what(), "input");
  } catch (const std::exception& e) {
    return error_text(std::string("internal error: ") + e.what(), "internal");
  } catch (...) {
    return error_text("internal error", "internal");
  }
}

/// The criterion of the options JSON (as `hec calibrate --criterion`, --robot-accuracy,
/// --refine-intrinsics): "pose" (default) | "image" | "auto"; robot_accuracy "auto" | "exact" |
/// {rotation_deg, translation}; refine_intrinsics true | false. Sets options.image from the
/// session, and `note` when an image criterion asked for cannot be had.
/// The options' criterion, robot_accuracy and refine_intrinsics as a request.
hec::CriterionRequest criterion_request(const json& j) {
  using Kind = hec::CriterionRequest::Kind;
  hec::CriterionRequest r;
  if (const auto it = j.find("criterion"); it != j.end() && !it->is_null()) {
    if (*it == "image")
      r.kind = Kind::image;
    else if (*it == "auto")
      r.kind = Kind::automatic;
    else if (*it != "pose")
      throw std::invalid_argument("options.criterion: expected pose, image or auto");
  }
  if (const auto it = j.find("refine_intrinsics"); it != j.end() && !it->is_null()) {
    if (!it->is_boolean()) throw std::invalid_argument("options.refine_intrinsics: expected true or false");
    r.refine_intrinsics = it->get<bool>();
  }
  if (const auto it = j.find("robot_accuracy"); it != j.end() && !it->is_null() && *it != "auto") {
    if (*it == "exact") {
      r.robot_accuracy = hec::PoseAccuracy{0, 0};
    } else if (it->is_object()) {
      const auto rot = number_field(*it, "rotation_deg"), t = number_field(*it, "translation");
      if (!rot || !t || *rot < 0 || *t < 0)
        throw std::invalid_argument("options.robot_accuracy: expected rotation_deg and translation, not negative");
      r.robot_accuracy = hec::PoseAccuracy{*rot, *t};
    } else {
      throw std::invalid_argument(
          "options.robot_accuracy: expected \"auto\", \"exact\" or {rotation_deg, translation}");
    }
  }
  return r;
}

/// Sets options.image from the options text (its criterion fields); `note` says why the image
/// criterion that was asked for is not used.
void apply_criterion(const std::string& text, const hec::Session& session, hec::CalibrationOptions& o,
                     std::string& note) {
  if (text.empty()) return;
  o.image = hec::choose_criterion(session, criterion_request(json::parse(text, nullptr, false)), note,
                                  "the page's criterion option");
}

/// The session's file name the page gives in options.session_name (for the `hec fix` command
/// lines of the input doctor's findings), or "SESSION.json".
std::string session_name(const std::string& options_text) {
  const json j = json::parse(options_text, nullptr, false);
  if (j.is_object())
    if (const auto it = j.find("session_name"); it != j.end() && it->is_string() && !it->get<std::string>().empty())
      return it->get<std::string>();
  return "SESSION.json";
}

/// calibrate(sessionText, optionsText) -> the text `hec calibrate --json` prints, or {"error"}.
std::string calibrate_text(const std::string& session_text, const std::string& options_text) {
  return guarded([&] {
    const hec::Session session = hec::parse_session(session_text);
    hec::CalibrationOptions options = parse_options(options_text, session.length_unit);
    std::string criterion_note;
    apply_criterion(options_text, session, options, criterion_note);
    auto r = hec::calibrate_session(session, options, parse_stream_options(options_text));
    if (!criterion_note.empty()) r.image_fallback = criterion_note;
    return hec::result_to_json(r, session.length_unit, options, session_name(options_text));
  });
}

/// fix_session(sessionText, fixOptionsJson) -> the corrected session (what `hec fix` writes), from
/// a finding's fix_options list, or {"error"}.
std::string fix_session_text(const std::string& session_text, const std::string& fix_options_text) {
  return guarded([&] {
    const hec::Session session = hec::parse_session(session_text);
    const json j = json::parse(fix_options_text, nullptr, false);
    if (!j.is_array()) throw std::invalid_argument("fix options: expected a list of hec fix options");
    std::vector<std::string> options;
    for (const auto& v : j) {
      if (!v.is_string()) throw std::invalid_argument("fix options: expected strings");
      options.push_back(v.get<std::string>());
    }
    return hec::to_json(hec::apply_correction(session, hec::correction_from_options(options)));
  });
}

/// analyse(sessionText, optionsText, progress) -> {"result": "<CLI JSON text>", "views": {...}}.
/// For data that cannot be calibrated: the camera rotation axes of its relative motions (status
/// 1 where the angle lies in the options' range), which show why (parallel axes, too few).
json motion_axes_json(const hec::Session& session, const hec::CalibrationOptions& options) {
  std::vector<hec::Observation> frames;
  for (const auto& o : hec::observations(session))
    if (o.camera_T_target) frames.push_back(o);
  json motions = json::array();
  const auto all = hec::build_motions(frames, session.setup, hec::MotionGraph::all_pairs, 0.0, std::numbers::pi,
                                      options.max_motions);
  std::vector<hec::Vector3<double>> in_range_axes;
  const std::size_t stride = view_stride(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    const auto& m = all[i];
    const double angle_deg = m.camera_angle / hec::deg;
    const bool in_range = angle_deg >= options.min_angle_deg && angle_deg <= options.max_angle_deg;
    if (in_range) in_range_axes.push_back(m.camera_axis);
    if (i % stride == 0)
      motions.push_back({frames[m.i].index, frames[m.k].index, vec3(m.camera_axis), angle_deg, in_range ? 1 : 0});
  }
  // Why it failed, for the axis sphere: how the axes in the angle range spread (hec.quality).
  const auto spread = hec::spread_of_axes(in_range_axes);
  return json{
      {"setup", std::string(hec::to_string(session.setup))},
      {"motions", std::move(motions)},
      {"motions_total", all.size()},
      {"motions_in_range", in_range_axes.size()},
      {"angle_range_deg", {options.min_angle_deg, options.max_angle_deg}},
      {"axes_spread", in_range_axes.empty() ? json(nullptr)
                                            : json{{"principal_camera_axis", vec3(spread.principal)},
                                                   {"least_camera_axis", vec3(spread.least)},
                                                   {"spread_deg", spread.spread_deg},
                                                   {"near_parallel", spread.spread_deg < hec::min_axis_spread_deg}}}};
}

std::string analyse(const std::string& session_text, const std::string& options_text, const emscripten::val& progress) {
  return guarded([&] {
    const hec::Session session = hec::parse_session(session_text);
    hec::CalibrationOptions options = parse_options(options_text, session.length_unit);
    std::string criterion_note;
    apply_criterion(options_text, session, options, criterion_note);
    try {
      auto r = hec::calibrate_session(session, options, parse_stream_options(options_text), js_progress(progress));
      if (!criterion_note.empty()) r.image_fallback = criterion_note;
      const auto obs = hec::observations(session, r);
      json out;
      out["result"] = hec::result_to_json(r, session.length_unit, options, session_name(options_text));
      out["views"] = views_json(session, obs, r);
      return out.dump();
    } catch (const hec::CalibrationError& e) {
      json out = json::parse(error_text(std::string("cannot calibrate: ") + e.what(), "calibration"));
      out["views"] = motion_axes_json(session, options);
      out["failure"] = std::string(hec::to_string(e.kind()));
      // What the input doctor found: the likely cause, with its fix.
      out["findings"] = json::parse(hec::calibration_error_to_json(e, session_name(options_text)))["findings"];
      return out.dump(-1, ' ', false, json::error_handler_t::replace);
    }
  });
}

/// simulate(optionsJson) -> a session document.
std::string simulate_text(const std::string& options_text) {
  return guarded([&] {
    const auto o = parse_simulation_options(options_text);
    return hec::to_json(session_from_simulation(hec::simulate(o), o));
  });
}

/// demo_point(simulationJson, optionsJson): one point of the axis-parallelism demo: simulate,
/// calibrate, and compare with the truth. -> {condition_number, rotation_error_deg, ...}.
std::string demo_point(const std::string& simulation_text, const std::string& options_text) {
  return guarded([&] {
    const auto so = parse_simulation_options(simulation_text);
    const auto co = parse_options(options_text, "mm");
    const auto sim = hec::simulate(so);
    json out{{"cone_half_angle_deg", so.cone_half_angle_deg}};
    try {
      const auto r = hec::calibrate(sim.frames, sim.setup, co);
      const hec::Pose d = sim.truth_X().inverse() * r.X;
      out["condition_number"] = r.condition_number;
      out["rotation_error_deg"] = d.q.to_axis_angle().angle / hec::deg;
      out["translation_error"] = (r.X.t - sim.truth_X().t).norm();
      out["frames_used"] = r.frames_used.size();
      out["motions_selected"] = r.motions_selected;
      out["motions_preselected"] = r.motions_preselected;
      if (r.uncertainty) {
        out["rotation_sigma_deg"] = r.uncertainty->rotation_deg;
        out["translation_sigma"] = r.uncertainty->translation;
      }
    } catch (const hec::CalibrationError& e) {
      out["failed"] = e.what();  // the degenerate end of the sweep: no answer at all
    }
    return out.dump();
  });
}

/// next_pose(sessionText, guidanceOptionsText, calibrationOptionsText) -> the text `hec next-pose
/// --json` prints, or {"error"}.
std::string next_pose_text(const std::string& session_text, const std::string& guidance_text,
                           const std::string& options_text) {
  return guarded([&] {
    const hec::Session session = hec::parse_session(session_text);
    hec::CalibrationOptions options = parse_options(options_text, session.length_unit);
    const hec::GuidanceOptions g = parse_guidance_options(guidance_text, session);
    // A misread session's motions are not the robot's: no pose advice until it is fixed.
    const hec::InputDiagnosis doctor =
        hec::diagnose_input(hec::observations(session), session.setup, hec::diagnosis_options(session));
    if (doctor.alarming()) {
      const hec::CalibrationError e(hec::CalibrationError::Kind::invalid_input, "the session looks misread",
                                    doctor.findings);
      json out = json::parse(
          error_text("no next pose: " + hec::describe_calibration_error(e, session_name(options_text)), "input"));
      out["findings"] = json::parse(hec::calibration_error_to_json(e, session_name(options_text)))["findings"];
      return out.dump(-1, ' ', false, json::error_handler_t::replace);
    }
    const auto next =
        hec::suggest_next_pose(hec::observations_at_estimated_offset(session, options), session.setup, options, g);
    return hec::next_pose_to_json(next, session.setup, session.length_unit);
  });
}

}  // namespace

EMSCRIPTEN_BINDINGS(hec) {
  emscripten::function("calibrate", &calibrate_text);
  emscripten::function("analyse", &analyse);
  emscripten::function("simulate", &simulate_text);
  emscripten::function("demo_point", &demo_point);
  emscripten::function("next_pose", &next_pose_text);
  emscripten::function("fix_session", &fix_session_text);
}
