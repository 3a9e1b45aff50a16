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
    throw std::invalid_argument(std::string("options.") + name + ": expected a number");
  return it->get<double>();
}

/// The page's options object as a calibration request (hec.session's one reader: the fields of
/// `hec calibrate`); its errors name options.KEY.
hec::CalibrationRequest request_of(const std::string& options_text) {
  try {
    return hec::calibration_request_from_json(options_text);
  } catch (const hec::RequestError& e) {
    throw std::invalid_argument(e.describe([](std::string_view key) { return "options." + std::string(key); }));
  }
}

/// The request's calibration options for a session in `length_unit` (the simulated ones: mm).
hec::CalibrationOptions options_for(const hec::CalibrationRequest& request, std::string_view length_unit) {
  hec::Session shell;
  shell.length_unit = std::string(length_unit);
  return hec::resolved_options(shell, request);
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

/// calibrate_session on a request, its errors naming options.KEY.
hec::CalibrationResult calibrate_request(const hec::Session& session, const hec::CalibrationRequest& request,
                                         const hec::Progress& progress) {
  try {
    return hec::calibrate_session(session, request, progress);
  } catch (const hec::RequestError& e) {
    throw std::invalid_argument(e.describe([](std::string_view key) { return "options." + std::string(key); }));
  }
}

/// calibrate(sessionText, optionsText) -> the text `hec calibrate --json` prints, or {"error"}.
std::string calibrate_text(const std::string& session_text, const std::string& options_text) {
  return guarded([&] {
    const hec::Session session = hec::parse_session(session_text);
    const hec::CalibrationRequest request = request_of(options_text);
    return hec::result_to_json(calibrate_request(session, request, {}), session, request);
  });
}

/// check(storedText, sessionText, optionsJson {alpha, point}) -> what `hec check --json` prints
/// for a stored result (`hec calibrate --json`) and a session of new frames, or {"error"}.
std::string check_text(const std::string& stored_text, const std::string& session_text,
                       const std::string& options_text) {
  return guarded([&] {
    hec::StoredCalibration stored;
    try {
      stored = hec::parse_stored_calibration(stored_text);
    } catch (const hec::SessionError& e) {
      throw std::invalid_argument(std::string("stored result: ") + e.what());
    }
    const hec::Session session = hec::parse_session(session_text);
    hec::CheckOptions options;
    try {
      options = hec::check_options_from_json(options_text);
    } catch (const hec::RequestError& e) {
      throw std::invalid_argument(e.describe([](std::string_view key) { return "options." + std::string(key); }));
    }
    try {
      const hec::CheckResult r = hec::check_session(stored, session, options);
      return hec::check_to_json(r, hec::in_unit(stored, session.length_unit), options);
    } catch (const hec::CalibrationError& e) {
      throw std::invalid_argument(std::string("cannot check: ") + e.what());
    }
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
    const hec::CalibrationRequest request = request_of(options_text);
    try {
      const auto r = calibrate_request(session, request, js_progress(progress));
      const auto obs = hec::observations(session, r);
      json out;
      out["result"] = hec::result_to_json(r, session, request);
      out["views"] = views_json(session, obs, r);
      return out.dump();
    } catch (const hec::CalibrationError& e) {
      json out = json::parse(error_text(std::string("cannot calibrate: ") + e.what(), "calibration"));
      out["views"] = motion_axes_json(session, hec::resolved_options(session, request));
      out["failure"] = std::string(hec::to_string(e.kind()));
      // What the input doctor found: the likely cause, with its fix.
      out["findings"] = json::parse(hec::calibration_error_to_json(e, request.session_name))["findings"];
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
    const auto co = options_for(request_of(options_text), "mm");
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
    const hec::CalibrationRequest request = request_of(options_text);
    hec::CalibrationOptions options = hec::resolved_options(session, request);
    const hec::GuidanceOptions g = parse_guidance_options(guidance_text, session);
    // A misread session's motions are not the robot's: no pose advice until it is fixed.
    const hec::InputDiagnosis doctor =
        hec::diagnose_input(hec::observations(session), session.setup, hec::diagnosis_options(session));
    if (doctor.alarming()) {
      const hec::CalibrationError e(hec::CalibrationError::Kind::invalid_input, "the session looks misread",
                                    doctor.findings);
      json out =
          json::parse(error_text("no next pose: " + hec::describe_calibration_error(e, request.session_name), "input"));
      out["findings"] = json::parse(hec::calibration_error_to_json(e, request.session_name))["findings"];
      return out.dump(-1, ' ', false, json::error_handler_t::replace);
    }
    const auto next =
        hec::suggest_next_pose(hec::observations_at_estimated_offset(session, options), session.setup, options, g);
    return hec::next_pose_to_json(next, session.setup, session.length_unit);
  });
}

/// request_fields() -> [{key, flag, value, help, sample}]: the options calibrate, analyse and
/// next_pose take (the same table as `hec calibrate`'s options and Python's keyword arguments).
std::string request_fields_text() {
  json out = json::array();
  for (const auto& f : hec::calibration_request_fields())
    out.push_back({{"key", f.key}, {"flag", f.flag}, {"value", f.value}, {"help", f.help}, {"sample", f.sample}});
  return out.dump();
}

}  // namespace

EMSCRIPTEN_BINDINGS(hec) {
  emscripten::function("calibrate", &calibrate_text);
  emscripten::function("analyse", &analyse);
  emscripten::function("simulate", &simulate_text);
  emscripten::function("demo_point", &demo_point);
  emscripten::function("next_pose", &next_pose_text);
  emscripten::function("fix_session", &fix_session_text);
  emscripten::function("check", &check_text);
  emscripten::function("request_fields", &request_fields_text);
}
