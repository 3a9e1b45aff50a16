// hec.session: a stored calibration (a `hec calibrate --json` result) read back and checked
// against a session's new frames (hec.remount), and the check's JSON and sentence.
module;
#include <nlohmann/json.hpp>
#include <Eigen/Core>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
module hec.session;

import :json_fields;
import hec.check;

namespace hec {

namespace {

/// A symmetric 6 x 6 matrix of finite numbers with a non-negative diagonal.
Eigen::Matrix<double, 6, 6> get_covariance(const json& j, const std::string& path) {
  require_object(j, path);
  const std::string p = join(path, "matrix");
  const json& m = require(j, "matrix", path);
  if (!m.is_array() || m.size() != 6) fail(p, "expected 6 rows of 6 numbers");
  Eigen::Matrix<double, 6, 6> C;
  for (std::size_t i = 0; i < 6; ++i) {
    const auto row = get_fixed<6>(m[i], at_index(p, i));
    for (std::size_t k = 0; k < 6; ++k) C(Eigen::Index(i), Eigen::Index(k)) = row[k];
  }
  if (!((C - C.transpose()).cwiseAbs().maxCoeff() <= 1e-9 * (C.cwiseAbs().maxCoeff() + 1e-300)))
    fail(p, "not symmetric");
  if (!(C.diagonal().minCoeff() >= 0)) fail(p, "a variance on the diagonal is negative");
  return C;
}

FrameNoise get_frame_noise(const json& j, const std::string& path) {
  require_object(j, path);
  FrameNoise n;
  auto non_negative = [&](std::string_view key) {
    const double v = get_number(require(j, key, path), join(path, key));
    if (!(v >= 0)) fail(join(path, key), "must not be negative");
    return v;
  };
  n.camera_rotation_sigma = non_negative("camera_rotation_deg") * deg;
  n.robot_rotation_sigma = non_negative("robot_rotation_deg") * deg;
  n.robot_translation_sigma = non_negative("robot_translation");
  const std::string p = join(path, "camera_translation_covariance");
  const json& S = require(j, "camera_translation_covariance", path);
  if (!S.is_array() || S.size() != 3) fail(p, "expected 3 rows of 3 numbers");
  for (std::size_t i = 0; i < 3; ++i) {
    const auto row = get_fixed<3>(S[i], at_index(p, i));
    for (std::size_t k = 0; k < 3; ++k) n.camera_translation_covariance(Eigen::Index(i), Eigen::Index(k)) = row[k];
  }
  if (!(n.camera_translation_covariance.diagonal().minCoeff() >= 0)) fail(p, "a variance on the diagonal is negative");
  return n;
}

}  // namespace

StoredCalibration parse_stored_calibration(std::string_view text) {
  const json j = parse_text(text, "result");
  require_object(j, "");
  StoredCalibration s;
  const std::string setup = get_string(require(j, "setup", ""), "setup");
  const auto parsed = setup_from_string(setup);
  if (!parsed) fail("setup", "expected eye_in_hand or eye_to_hand, got \"" + setup + "\"");
  s.setup = *parsed;
  const std::string x(x_name(s.setup));
  s.X = get_pose(require(j, x, ""), x);
  s.length_unit = get_string(require(j, "length_unit", ""), "length_unit");
  check_unit(s.length_unit, "length_unit");
  if (const json* c = optional_member(j, "X_covariance"); c && !c->is_null()) {
    s.X_covariance = get_covariance(*c, "X_covariance");
  } else {
    // A result written before X_covariance: the one-sigma figures per axis, without correlations.
    const json* u = optional_member(j, "uncertainty");
    if (!u || u->is_null())
      fail("uncertainty", "the result has neither X_covariance nor uncertainty: calibrate with the refinement on");
    require_object(*u, "uncertainty");
    const double rot = get_number(require(*u, "rotation_deg", "uncertainty"), "uncertainty.rotation_deg") * deg;
    const auto xyz = get_fixed<3>(require(*u, "translation_xyz", "uncertainty"), "uncertainty.translation_xyz");
    s.X_covariance.setZero();
    for (int k = 0; k < 3; ++k) {
      s.X_covariance(k, k) = rot * rot / 3;
      s.X_covariance(3 + k, 3 + k) = xyz[std::size_t(k)] * xyz[std::size_t(k)];
    }
    s.derived = "X_covariance from uncertainty (per axis, no correlations)";
  }
  if (const json* n = optional_member(j, "frame_noise"); n && !n->is_null()) {
    s.noise = get_frame_noise(*n, "frame_noise");
  } else {
    // The motions' residual RMS: a relative motion carries the noise of two frames.
    const double rot = get_number(require(j, "rotation_rms_deg", ""), "rotation_rms_deg") * deg;
    const double trans = get_number(require(j, "translation_rms", ""), "translation_rms");
    s.noise.camera_rotation_sigma = rot / std::sqrt(6.0);
    s.noise.camera_translation_covariance = Matrix3<double>::Identity() * (trans * trans / 6);
    s.derived += std::string(s.derived.empty() ? "" : "; ") + "frame noise from the motions' residual RMS";
  }
  if (!(s.noise.camera_rotation_sigma > 0 || s.noise.robot_rotation_sigma > 0))
    fail("frame_noise", "no rotation noise: the stored result cannot weigh new frames");
  return s;
}

StoredCalibration in_unit(const StoredCalibration& stored, std::string_view length_unit) {
  StoredCalibration s = stored;
  const double k = metres_per_unit(stored.length_unit) / metres_per_unit(length_unit);
  s.length_unit = std::string(length_unit);
  s.X.t *= k;
  s.X_covariance.topRightCorner<3, 3>() *= k;
  s.X_covariance.bottomLeftCorner<3, 3>() *= k;
  s.X_covariance.bottomRightCorner<3, 3>() *= k * k;
  s.noise.camera_translation_covariance *= k * k;
  s.noise.robot_translation_sigma *= k;
  return s;
}

CheckResult check_session(const StoredCalibration& stored, const Session& session, const CheckOptions& options) {
  if (stored.setup != session.setup)
    throw CalibrationError(CalibrationError::Kind::invalid_input,
                           "the stored calibration is " + std::string(to_string(stored.setup)) + ", the session " +
                               std::string(to_string(session.setup)));
  if (!session.robot_stream.empty())
    throw CalibrationError(CalibrationError::Kind::invalid_input,
                           "a check takes frames with their own hand poses, not a robot stream");
  return check_calibration(in_unit(stored, session.length_unit), observations(session), options);
}

CheckOptions check_options_from_json(std::string_view text) {
  const json j = json::parse(text.empty() ? std::string_view("{}") : text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw RequestError("options", "expected a JSON object of check options");
  CheckOptions o;
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.value().is_null()) continue;
    if (it.key() == "alpha") {
      const json& a = it.value();
      if (!a.is_number() || !(a.get<double>() > 0 && a.get<double>() < 1))
        throw RequestError("alpha", "must lie in (0, 1), got " + a.dump());
      o.alpha = a.get<double>();
    } else if (it.key() == "point") {
      // The calibration request's reader of working points, and its messages.
      o.points = calibration_request_from_json(json{{"point", it.value()}}.dump()).options.points;
    } else {
      throw RequestError(it.key(), "not an option of a check (alpha, point)");
    }
  }
  return o;
}

std::string check_sentence(const CheckResult& r, Setup setup, std::string_view length_unit) {
  const std::string unit = " " + std::string(length_unit);
  const std::string frames = std::to_string(r.frames_used.size()) + " new frames";
  std::string s;
  if (r.consistent) {
    s = "consistent: the stored " + std::string(x_name(setup)) + " predicts the " + frames +
        " within their noise (p = " + p_value_text(r.p_value) + ")";
  } else if (r.X_new) {
    s = "the camera has moved by about " + significant(r.change.translation, 2) + unit + " and " +
        significant(r.change.rotation_deg, 2) + " deg since the stored calibration (p = " + p_value_text(r.p_value) +
        "): recalibrate";
  } else {
    s = "the stored " + std::string(x_name(setup)) + " does not predict the " + frames +
        " (p = " + p_value_text(r.p_value) + "): recalibrate";
  }
  for (const auto& p : r.points)
    if (p.change_sigma)
      s += "; at the working point " + describe_point(p.stored.point, unit) + " it " +
           (r.consistent ? "moved by " : "has moved by about ") + significant(p.change, 2) + unit + " (1 sigma " +
           significant(*p.change_sigma, 2) + unit + ")";
  if (!r.frames_rejected.empty()) {
    std::string list;
    for (std::size_t i = 0; i < r.frames_rejected.size(); ++i)
      list += (i ? ", " : "") + std::to_string(r.frames_rejected[i]);
    s += "; frame" + std::string(r.frames_rejected.size() > 1 ? "s " : " ") + list + " left out as pose spike" +
         (r.frames_rejected.size() > 1 ? "s" : "");
  }
  return s;
}

std::string check_to_json(const CheckResult& r, const StoredCalibration& stored, const CheckOptions& options) {
  json doc = json::object();
  doc["consistent"] = r.consistent;
  doc["p_value"] = r.p_value;
  doc["alpha"] = options.alpha;
  doc["sentence"] = check_sentence(r, stored.setup, stored.length_unit);
  doc["test"] = r.test;
  doc["statistic"] = r.statistic;
  doc["degrees_of_freedom"] = r.test == "change" ? json::array({6, r.degrees_of_freedom}) : json(r.degrees_of_freedom);
  json change = json::object();
  if (r.X_new) {
    change["rotation_deg"] = r.change.rotation_deg;
    change["translation"] = r.change.translation;
    change["rotation_sigma_deg"] = *r.change.rotation_sigma_deg;
    change["translation_sigma"] = *r.change.translation_sigma;
    change["rotation_vector_deg"] = vec3_json(r.change.rotation_vector / deg);
    change["translation_vector"] = vec3_json(r.change.translation_vector);
  }
  doc["change"] = r.X_new ? change : json(nullptr);
  doc["noise_ratio"] = r.noise_ratio ? json(*r.noise_ratio) : json(nullptr);
  doc["frames_used"] = r.frames_used.size();
  doc["frames_used_indices"] = r.frames_used;
  doc["frames_rejected"] = r.frames_rejected;
  doc["frames_skipped"] = r.frames_skipped;
  doc["setup"] = std::string(to_string(stored.setup));
  doc["length_unit"] = stored.length_unit;
  const std::string x(x_name(stored.setup));
  doc["stored_" + x] = pose_json(stored.X);
  doc["new_" + x] = r.X_new ? pose_json(*r.X_new) : json(nullptr);
  doc[std::string(y_name(stored.setup))] = pose_json(r.Y);
  if (!r.points.empty()) {
    json points = json::array();
    for (const auto& p : r.points) {
      json o = {{"point", vec3_json(p.stored.point)},
                {"sigma", p.stored.sigma},
                {"sigma_xyz", vec3_json(p.stored.sigma_xyz)},
                {"frame", "camera"}};
      o["change"] = p.change_sigma ? json(p.change) : json(nullptr);
      o["change_sigma"] = p.change_sigma ? json(*p.change_sigma) : json(nullptr);
      points.push_back(std::move(o));
    }
    doc["point_uncertainty"] = std::move(points);
  }
  if (!stored.derived.empty()) doc["stored_derived"] = stored.derived;
  return doc.dump(2) + "\n";
}

}  // namespace hec
