// hec.session: the input doctor's corrections applied to whole sessions (what `hec fix` writes),
// and the `hec fix` command lines that the findings carry.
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

import :json_fields;
import hec.check;

namespace hec {

ReadConventions read_conventions(const Session& s) {
  ReadConventions r;
  if (s.import) {
    r.robot = s.import->robot.rotation;
    r.camera = s.import->camera.rotation;
    r.robot_inverted = s.import->robot.poses == "hand_T_base";
    r.camera_inverted = s.import->camera.poses == "target_T_camera";
  }
  return r;
}

DiagnosisOptions diagnosis_options(const Session& s) {
  DiagnosisOptions o;
  o.read = read_conventions(s);
  o.metres_per_unit = metres_per_unit(s.length_unit);
  o.length_unit = s.length_unit;
  o.test_pairing_shift = s.robot_stream.empty();
  return o;
}

namespace {

std::string number_option(double v) {
  std::string text = json(v).dump();  // the shortest form that reads back exactly
  if (text.size() > 2 && text.compare(text.size() - 2, 2, ".0") == 0) text.resize(text.size() - 2);
  return text;
}

std::string rotation_option(const RotationFix& f) {
  if (f.kind == RotationFix::Kind::inverse) return "inverse";
  return to_string(f.as);
}

/// A word for a POSIX shell: quoted unless it is plain.
std::string shell_word(std::string_view w) {
  const bool plain = !w.empty() && w.find_first_not_of(
                                       "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                       "_-./+=:,@%") == std::string_view::npos;
  if (plain) return std::string(w);
  std::string out = "'";
  for (char c : w) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string describe(const InputCorrection& c, const ReadConventions& read) {
  std::vector<std::string> parts;
  auto rotation = [&](const RotationFix& f, const RotationConvention& as_read, const char* side) {
    if (f.kind == RotationFix::Kind::inverse)
      parts.push_back(std::string(side) + " rotations inverted (translations kept)");
    else
      parts.push_back(std::string(side) + " rotations re-read as " + to_string(f.as) + " (read as " +
                      to_string(as_read) + ")");
  };
  if (c.robot_rotation) rotation(*c.robot_rotation, read.robot, "robot");
  if (c.camera_rotation) rotation(*c.camera_rotation, read.camera, "camera");
  if (c.invert_robot) parts.push_back("robot poses inverted");
  if (c.invert_camera) parts.push_back("camera poses inverted");
  if (c.robot_length_scale != 1) parts.push_back("robot translations times " + number_option(c.robot_length_scale));
  if (c.camera_length_scale != 1)
    parts.push_back("camera translations and target.square times " + number_option(c.camera_length_scale));
  if (c.camera_shift)
    parts.push_back("each frame given the camera pose, image and corners of frame " +
                    std::string(c.camera_shift > 0 ? "+" : "") + std::to_string(c.camera_shift) + " in file order");
  if (c.setup) parts.push_back("setup " + std::string(to_string(*c.setup)));
  std::string s;
  for (std::size_t k = 0; k < parts.size(); ++k) s += (k ? "; " : "") + parts[k];
  return s;
}

/// Moves the "detection" member (it describes the image) from one frame's extras to another's.
std::string with_detection_of(const std::string& extra, const std::string& from) {
  json e = extra.empty() ? json::object() : json::parse(extra, nullptr, false);
  if (!e.is_object()) e = json::object();
  e.erase("detection");
  if (!from.empty()) {
    const json f = json::parse(from, nullptr, false);
    if (f.is_object() && f.contains("detection")) e["detection"] = f["detection"];
  }
  return e.empty() ? std::string() : e.dump();
}

}  // namespace

std::vector<std::string> fix_options(const InputCorrection& c) {
  std::vector<std::string> o;
  if (c.robot_rotation) o.insert(o.end(), {"--robot-rotation", rotation_option(*c.robot_rotation)});
  if (c.camera_rotation) o.insert(o.end(), {"--camera-rotation", rotation_option(*c.camera_rotation)});
  if (c.invert_robot) o.push_back("--invert-robot");
  if (c.invert_camera) o.push_back("--invert-camera");
  if (c.robot_length_scale != 1) o.insert(o.end(), {"--robot-length-scale", number_option(c.robot_length_scale)});
  if (c.camera_length_scale != 1) o.insert(o.end(), {"--camera-length-scale", number_option(c.camera_length_scale)});
  if (c.camera_shift) o.insert(o.end(), {"--shift-camera", std::to_string(c.camera_shift)});
  if (c.setup) o.insert(o.end(), {"--setup", std::string(to_string(*c.setup))});
  return o;
}

InputCorrection correction_from_options(const std::vector<std::string>& o) {
  InputCorrection c;
  const auto value = [&](std::size_t& i) -> const std::string& {
    if (i + 1 >= o.size()) fail(o[i], "needs a value");
    return o[++i];
  };
  const auto number = [&](std::size_t& i) {
    const std::string& v = value(i);
    const json j = json::parse(v, nullptr, false);
    if (!j.is_number() || !std::isfinite(j.get<double>())) fail(o[i - 1], "expected a number, got \"" + v + "\"");
    return j.get<double>();
  };
  const auto rotation = [&](std::size_t& i) {
    const std::string& v = value(i);
    if (v == "inverse") return RotationFix{RotationFix::Kind::inverse, {}};
    const auto conv = rotation_convention_from_string(v);
    if (!conv) fail(o[i - 1], "unknown rotation convention \"" + v + "\"");
    return RotationFix{RotationFix::Kind::reread, *conv};
  };
  for (std::size_t i = 0; i < o.size(); ++i) {
    const std::string& k = o[i];
    if (k == "--invert-robot") {
      c.invert_robot = true;
    } else if (k == "--invert-camera") {
      c.invert_camera = true;
    } else if (k == "--robot-rotation") {
      c.robot_rotation = rotation(i);
    } else if (k == "--camera-rotation") {
      c.camera_rotation = rotation(i);
    } else if (k == "--robot-length-scale") {
      c.robot_length_scale = number(i);
    } else if (k == "--camera-length-scale") {
      c.camera_length_scale = number(i);
    } else if (k == "--shift-camera") {
      const double v = number(i);
      if (v != std::floor(v) || std::abs(v) > 1e6) fail(k, "expected a whole number of frames");
      c.camera_shift = static_cast<int>(v);
    } else if (k == "--setup") {
      const auto setup = setup_from_string(value(i));
      if (!setup) fail(k, "expected eye-in-hand or eye-to-hand");
      c.setup = *setup;
    } else {
      fail(k, "not an option of hec fix");
    }
  }
  return c;
}

std::string fixed_session_path(std::string_view path) {
  std::string p(path);
  const auto slash = p.find_last_of('/');
  const auto dot = p.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash) &&
      dot > (slash == std::string::npos ? 0 : slash + 1))
    return p.substr(0, dot) + "-fixed" + p.substr(dot);
  return p + "-fixed.json";
}

std::string fix_command(const InputCorrection& c, std::string_view session_path) {
  std::string cmd = "hec fix " + shell_word(session_path) + " -o " + shell_word(fixed_session_path(session_path));
  for (const auto& o : fix_options(c)) cmd += " " + shell_word(o);
  return cmd;
}

Session apply_correction(const Session& s, const InputCorrection& c) {
  if (c.empty()) fail("fix", "no correction asked for");
  for (const auto& [scale, name] : {std::pair{c.robot_length_scale, "--robot-length-scale"},
                                    std::pair{c.camera_length_scale, "--camera-length-scale"}})
    if (!(scale > 0 && std::isfinite(scale) && scale < 1e12 && scale > 1e-12))
      fail(name, "must be a positive finite factor, got " + short_number(scale));
  const auto n = static_cast<std::ptrdiff_t>(s.frames.size());
  if (std::abs(c.camera_shift) >= n)
    fail("--shift-camera", std::to_string(c.camera_shift) + " moves every camera pose off the session's " +
                               std::to_string(n) + " frames");
  const ReadConventions read = read_conventions(s);
  Session out = s;
  for (auto& f : out.frames)
    if (f.base_T_hand) f.base_T_hand = corrected_robot_pose(*f.base_T_hand, c, read);
  for (auto& r : out.robot_stream) r.base_T_hand = corrected_robot_pose(r.base_T_hand, c, read);
  for (std::ptrdiff_t i = 0; i < n; ++i) {
    SessionFrame& f = out.frames[std::size_t(i)];
    const std::ptrdiff_t j = i + c.camera_shift;
    if (j < 0 || j >= n) {
      f.camera_T_target.reset();
      f.image.reset();
      f.corners.clear();
      f.corner_ids.clear();
      f.extra = with_detection_of(f.extra, "");
      continue;
    }
    const SessionFrame& from = s.frames[std::size_t(j)];
    f.camera_T_target = from.camera_T_target
                            ? std::optional<Pose>(corrected_camera_pose(*from.camera_T_target, c, read))
                            : std::nullopt;
    if (c.camera_shift) {
      f.image = from.image;
      f.corners = from.corners;
      f.corner_ids = from.corner_ids;
      f.extra = with_detection_of(f.extra, from.extra);
    }
  }
  if (out.target && c.camera_length_scale != 1) out.target->scale_lengths(c.camera_length_scale);
  if (c.setup) out.setup = *c.setup;
  if (out.import) {
    if (c.robot_rotation && c.robot_rotation->kind == RotationFix::Kind::reread)
      out.import->robot.rotation = c.robot_rotation->as;
    if (c.camera_rotation && c.camera_rotation->kind == RotationFix::Kind::reread)
      out.import->camera.rotation = c.camera_rotation->as;
    // The file's poses are now held the other way round.
    const auto flip = [](std::string& poses, const char* a, const char* b) {
      if (poses == a)
        poses = b;
      else if (poses == b)
        poses = a;
    };
    if (c.invert_robot) flip(out.import->robot.poses, "base_T_hand", "hand_T_base");
    if (c.invert_camera) flip(out.import->camera.poses, "camera_T_target", "target_T_camera");
  }
  out.corrections.push_back({fix_options(c), describe(c, read)});
  return out;
}

}  // namespace hec
