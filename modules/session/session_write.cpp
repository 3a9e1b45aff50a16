// hec.session: the session writer, and the JSON of `hec calibrate --json` and `hec next-pose --json`.
module;
#include <nlohmann/json.hpp>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numbers>
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
module hec.session;

import :json_fields;
import hec.check;

namespace hec {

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
    if (s.target->square > 0) t["square"] = s.target->square;  // (0: not given, which the reader takes)
    if (s.target->type == "circles") {
      t.erase("square");
      t["spacing"] = s.target->spacing;
      t["asymmetric"] = s.target->asymmetric;
      t["marked_origin"] = s.target->marked_origin;
    }
    if (s.target->type == "charuco") {
      t["squares_x"] = s.target->squares_x;
      t["squares_y"] = s.target->squares_y;
      t["marker"] = s.target->marker;
      t["dictionary"] = s.target->dictionary;
    }
    if (s.target->type == "aprilgrid") {
      for (const char* k : {"cols", "rows", "square"}) t.erase(k);
      t["tags_x"] = s.target->tags_x;
      t["tags_y"] = s.target->tags_y;
      t["tag"] = s.target->square;
      t["spacing"] = s.target->tag_spacing;
      t["family"] = s.target->family;
    }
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
    if (!f.corners.empty()) j["corners"] = f.corners;
    if (!f.corner_ids.empty()) j["corner_ids"] = f.corner_ids;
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
  if (s.import) {
    const auto side = [](const ImportRecord::Side& d) {
      json j = json::object();
      j["file"] = d.file;
      j["rotation"] = to_string(d.rotation);
      if (!d.unit.empty()) j["unit"] = d.unit;
      if (!d.poses.empty()) j["poses"] = d.poses;
      return j;
    };
    doc["import"] = {
        {"format", s.import->format}, {"robot", side(s.import->robot)}, {"camera", side(s.import->camera)}};
  }
  if (!s.corrections.empty()) {
    json list = json::array();
    for (const auto& c : s.corrections)
      list.push_back({{"by", "hec fix"}, {"options", c.options}, {"description", c.description}});
    doc["corrections"] = std::move(list);
  }
  append_extras(doc, s.extra);
  return doc.dump(2) + "\n";
}

std::string pose_to_json(const Pose& pose) { return pose_json(pose).dump(); }

namespace {

/// A finding as the result JSON holds it: code, alarming, text, and for the input doctor's the
/// summary, the fix as a `hec fix` command line on `session_path`, the other fixes, factor, shift.
json finding_json(const QualityFinding& f, std::string_view session_path) {
  json j = {{"code", f.code}, {"alarming", f.alarming}, {"text", f.text}};
  if (!f.summary.empty()) j["summary"] = f.summary;
  if (f.fix) {
    j["fix"] = fix_command(*f.fix, session_path);
    j["fix_options"] = fix_options(*f.fix);
  }
  if (f.fix || !f.other_fixes.empty()) {
    json others = json::array();
    for (const auto& c : f.other_fixes) others.push_back(fix_command(c, session_path));
    j["other_fixes"] = std::move(others);
  }
  if (f.factor) j["factor"] = *f.factor;
  if (f.shift) j["shift"] = *f.shift;
  return j;
}

json findings_json(const std::vector<QualityFinding>& findings, std::string_view session_path) {
  json out = json::array();
  for (const auto& f : findings) out.push_back(finding_json(f, session_path));
  return out;
}

}  // namespace

json quality_json(const QualityReport& q, std::string_view session_path = "SESSION.json") {
  json j = json::object();
  j["verdict"] = std::string(to_string(q.verdict));
  j["reasons"] = q.reasons();
  j["notes"] = q.notes();
  j["findings"] = findings_json(q.findings, session_path);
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
  j["noise"] =
      q.noise ? json{{"camera_share", q.noise->camera_share}, {"robot_share", q.noise->robot_share}} : json(nullptr);
  j["frames_used"] = q.frames_used;
  j["frames_rejected"] = q.frames_rejected;
  return j;
}

namespace {
json uncertainty_json(const std::optional<CalibrationResult::Uncertainty>& u) {
  if (!u) return nullptr;
  return {{"rotation_deg", u->rotation_deg},
          {"translation", u->translation},
          {"translation_xyz", vec3_json(u->translation_xyz)}};
}

json point_uncertainty_json(const std::vector<PointUncertainty>& points) {
  json out = json::array();
  for (const auto& p : points)
    out.push_back({{"point", vec3_json(p.point)},
                   {"sigma", p.sigma},
                   {"sigma_xyz", vec3_json(p.sigma_xyz)},
                   {"frame", "camera"}});
  return out;
}

/// The image criterion's hand corrections against exact hand poses on the held-out frames.
json hand_choice_json(const CalibrationResult::ImageFit::HandChoice& h) {
  return {{"corrections_px", h.corrections_px},
          {"exact_px", h.exact_px},
          {"exact_better", h.exact_better},
          {"p_value", h.p_value},
          {"chosen", h.exact ? "exact" : "corrections"},
          {"frames", h.frames},
          {"folds", h.folds}};
}

json prior_use_json(const CalibrationResult::PriorUse& p) {
  return {{"used", p.used}, {"p_value", p.p_value}, {"rotation_deg", p.rotation_deg}, {"translation", p.translation}};
}

json suggestion_json(const PoseSuggestion& s) {
  json j = json::object();
  j["base_T_hand"] = pose_json(s.base_T_hand);
  j["predicted_uncertainty"] = uncertainty_json(s.predicted);
  if (!s.predicted_points.empty()) j["predicted_point_uncertainty"] = point_uncertainty_json(s.predicted_points);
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
  if (n.current && !n.current->point_uncertainty.empty())
    j["current_point_uncertainty"] = point_uncertainty_json(n.current->point_uncertainty);
  if (n.current && n.current->prior) j["prior"] = prior_use_json(*n.current->prior);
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
    if (f.reference_frames > 0) {
      j["fulcrum"]["reference_frames"] = f.reference_frames;
      j["fulcrum"]["reference_point_sigma"] = f.reference_point_sigma;
    }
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
constexpr std::string_view covariance_parametrisation =
    "rows and columns rx ry rz tx ty tz: X perturbed as (exp([r]x) R, t + d), r the rotation vector in radians in "
    "X's parent frame (hand for eye-in-hand, base for eye-to-hand), d in the session's unit";

json covariance_json(const Eigen::Matrix<double, 6, 6>& C) {
  json rows = json::array();
  for (int i = 0; i < 6; ++i) {
    json row = json::array();
    for (int k = 0; k < 6; ++k) row.push_back(C(i, k));
    rows.push_back(std::move(row));
  }
  return {{"parametrisation", covariance_parametrisation}, {"matrix", std::move(rows)}};
}

json frame_noise_json(const FrameNoise& n) {
  json S = json::array();
  for (int i = 0; i < 3; ++i)
    S.push_back({n.camera_translation_covariance(i, 0), n.camera_translation_covariance(i, 1),
                 n.camera_translation_covariance(i, 2)});
  return {{"camera_rotation_deg", n.camera_rotation_sigma / deg},
          {"camera_translation_covariance", std::move(S)},
          {"robot_rotation_deg", n.robot_rotation_sigma / deg},
          {"robot_translation", n.robot_translation_sigma}};
}

}  // namespace

namespace {
json result_object(const CalibrationResult& r, std::string_view length_unit, std::string_view session_path) {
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
    doc["uncertainty"] = {
        {"rotation_deg", u.rotation_deg},
        {"translation", u.translation},
        {"translation_xyz", json::array({u.translation_xyz.x(), u.translation_xyz.y(), u.translation_xyz.z()})}};
  }
  if (r.X_covariance) doc["X_covariance"] = covariance_json(*r.X_covariance);
  if (r.frame_noise) doc["frame_noise"] = frame_noise_json(*r.frame_noise);
  if (!r.point_uncertainty.empty()) doc["point_uncertainty"] = point_uncertainty_json(r.point_uncertainty);
  if (r.prior) doc["prior"] = prior_use_json(*r.prior);
  doc["quality"] = quality_json(r.quality, session_path);
  if (r.input.checked || !r.input.readings.empty()) {
    // The input doctor's readings: the session as given first, then the best alternatives.
    json readings = json::array();
    for (const auto& f : r.input.readings)
      readings.push_back({{"reading", f.description},
                          {"fix_options", fix_options(f.correction)},
                          {"motions", f.motions},
                          {"angle_residual_deg", f.angle_residual_deg},
                          {"rotation_residual_deg", f.rotation_residual_deg},
                          {"translation_residual", f.translation_residual},
                          {"length_factor", f.length_factor},
                          {"length_factor_sigma", f.length_factor_sigma},
                          {"target_in_front", f.target_in_front}});
    doc["input_check"] = {
        {"checked", r.input.checked}, {"fits_as_given", r.input.fits_as_given}, {"readings", std::move(readings)}};
  }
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
  doc["criterion"] = r.image ? "image" : "pose";
  if (!r.image_fallback.empty()) doc["criterion_note"] = r.image_fallback;
  if (r.criterion_choice) {
    const auto& c = *r.criterion_choice;
    doc["criterion_choice"] = {{"pose_px", c.pose_px}, {"image_px", c.image_px}, {"chosen", c.image ? "image" : "pose"},
                               {"frames", c.frames},   {"folds", c.folds},       {"pose_better", c.pose_better},
                               {"p_value", c.p_value}};
    if (c.hand) doc["criterion_choice"]["hand"] = hand_choice_json(*c.hand);
  }
  if (r.image) {
    const auto& f = *r.image;
    json im = json::object();
    im["rms_px"] = f.rms_px;
    im["robust_scale_px"] = f.robust_scale_px;
    im["corners"] = f.corners;
    im["iterations"] = f.iterations;
    im["robot_accuracy"] = {{"rotation_deg", f.robot_accuracy.rotation_deg},
                            {"translation", f.robot_accuracy.translation},
                            {"estimated", f.robot_accuracy_estimated}};
    if (f.robot_accuracy_estimated) im["pixel_sigma"] = f.pixel_sigma;
    if (f.hand_choice) im["robot_accuracy"]["held_out"] = hand_choice_json(*f.hand_choice);
    json frames = json::array();
    for (const auto& e : f.frames)
      frames.push_back({{"index", e.index}, {"rms_px", e.rms_px}, {"inconsistent", e.inconsistent}});
    im["frames"] = std::move(frames);
    im["frames_without_corners"] = f.frames_without_corners;
    if (f.intrinsics) {
      const auto& v = *f.intrinsics;
      json in = {{"K", json::array({v[0], 0.0, v[2], 0.0, v[1], v[3], 0.0, 0.0, 1.0})},
                 {"distortion", std::vector<double>(v.begin() + 4, v.end())}};
      if (f.intrinsics_sigma) {
        const auto& e = *f.intrinsics_sigma;
        in["sigma"] = {{"fx", e[0]},
                       {"fy", e[1]},
                       {"cx", e[2]},
                       {"cy", e[3]},
                       {"distortion", std::vector<double>(e.begin() + 4, e.end())}};
      }
      im["intrinsics"] = std::move(in);
    }
    doc["image"] = std::move(im);
  }
  return doc;
}
}  // namespace

std::string result_to_json(const CalibrationResult& r, std::string_view length_unit) {
  return result_object(r, length_unit, "SESSION.json").dump(2) + "\n";
}

std::string calibration_error_to_json(const CalibrationError& e, std::string_view session_path) {
  json doc = json::object();
  doc["error"] = {{"kind", std::string(to_string(e.kind()))}, {"message", e.what()}};
  std::vector<QualityFinding> findings;
  for (const auto& f : e.findings()) findings.push_back(quality_finding(f));
  doc["findings"] = findings_json(findings, session_path);
  return doc.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

std::string describe_calibration_error(const CalibrationError& e, std::string_view session_path) {
  std::string line = e.what();
  if (const InputFinding* f = e.most_likely_cause())
    line += "; the likely cause: " + f->summary + " (fix: " + fix_command(f->fix, session_path) + ")";
  return line;
}

std::string result_to_json(const CalibrationResult& r, std::string_view length_unit, const CalibrationOptions& o,
                           std::string_view session_path) {
  json doc = result_object(r, length_unit, session_path);
  json opt = json::object();
  opt["method"] = std::string(to_string(o.method));
  opt["min_angle_deg"] = o.min_angle_deg;
  opt["max_angle_deg"] = o.max_angle_deg;
  opt["pair_fraction"] = o.pair_fraction;
  opt["pair_count"] = o.pair_count ? json(*o.pair_count) : json(nullptr);
  opt["ransac_rotation_threshold_deg"] =
      o.ransac_rotation_threshold_deg ? json(*o.ransac_rotation_threshold_deg) : json(nullptr);
  opt["ransac_translation_threshold"] =
      o.ransac_translation_threshold ? json(*o.ransac_translation_threshold) : json(nullptr);
  opt["ransac_confidence"] = o.ransac_confidence;
  opt["seed"] = o.seed;
  opt["refine"] = o.refine;
  opt["tolerance"] = {{"rotation_deg", o.tolerance.rotation_deg}, {"translation", o.tolerance.translation}};
  if (o.tolerance.at_point) opt["point_tolerance"] = *o.tolerance.at_point;
  if (o.prior) opt["prior"] = {{"X", pose_json(o.prior->X.X)}, {"covariance", covariance_json(o.prior->X.covariance)}};
  if (!o.points.empty()) {
    json points = json::array();
    for (const auto& p : o.points) points.push_back(vec3_json(p));
    opt["points"] = std::move(points);
  }
  opt["criterion"] = o.image ? "image" : "pose";
  if (o.image) {
    opt["robot_accuracy"] = o.image->robot_accuracy ? json{{"rotation_deg", o.image->robot_accuracy->rotation_deg},
                                                           {"translation", o.image->robot_accuracy->translation}}
                                                    : json("auto");
    opt["refine_intrinsics"] = o.image->refine_intrinsics;
  }
  doc["options"] = std::move(opt);
  return doc.dump(2) + "\n";
}

}  // namespace hec
