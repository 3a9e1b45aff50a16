// Shared pieces of the `hec` commands: file I/O, progress, pose formatting.
#include <fcntl.h>
#include <unistd.h>

#include <fmt/core.h>
#include <nlohmann/json.hpp>
#include <Eigen/Core>
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <vector>

#include "support.hpp"

namespace hec::cli {

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Failure(exit_io, path + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Failure(exit_io, path + ": cannot open (" + std::strerror(errno) + ")");
  // Straight into a string of the file's size (no stream-buffer copy); blocks after that, for
  // files that grow while read or report no size (pipes).
  std::string text;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec && size > 0) {
    text.resize(static_cast<std::size_t>(size));
    in.read(text.data(), static_cast<std::streamsize>(size));
    text.resize(static_cast<std::size_t>(in.gcount()));
  }
  char block[1 << 16];
  while (in.read(block, sizeof block) || in.gcount() > 0) text.append(block, static_cast<std::size_t>(in.gcount()));
  if (in.bad()) throw Failure(exit_io, path + ": read error");
  return text;
}

void write_file_atomic(const std::string& path, std::string_view content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::random_device rd;
  const std::string tmp = (dir / ("." + target.filename().string() + ".tmp" + std::to_string(rd()))).string();
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0)
    throw Failure(exit_io, path + ": cannot create a file in " + dir.string() + " (" + std::strerror(errno) + ")");
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const std::string err = std::strerror(errno);
      ::close(fd);
      ::unlink(tmp.c_str());
      throw Failure(exit_io, path + ": write error (" + err + ")");
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw Failure(exit_io, path + ": cannot flush (" + err + ")");
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string err = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw Failure(exit_io, path + ": cannot rename the temporary file into place (" + err + ")");
  }
  // Make the rename itself durable.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

Session load_session(const std::string& path) {
  const std::string text = read_file(path);
  try {
    return parse_session(text);
  } catch (const SessionError& e) {
    throw Failure(exit_bad_input, path + ": " + e.what());
  }
}

ProgressPrinter::ProgressPrinter(std::string prefix)
    : prefix_(std::move(prefix)), start_(std::chrono::steady_clock::now()) {}

void ProgressPrinter::operator()(std::string_view stage, double fraction) {
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - start_).count() < 1.0) return;
  if (last_step_ >= 0 && std::chrono::duration<double>(now - last_print_).count() < 1.0) return;
  const int step = static_cast<int>(std::floor(std::clamp(fraction, 0.0, 1.0) * 10));
  if (stage == last_stage_ && step == last_step_) return;
  last_print_ = now;
  last_stage_ = std::string(stage);
  last_step_ = step;
  fmt::print(stderr, "{}: {} {:3d} %\n", prefix_, stage, step * 10);
  std::fflush(stderr);
}

Progress ProgressPrinter::callback() {
  return [this](std::string_view stage, double fraction) { (*this)(stage, fraction); };
}

RotationLength parse_rotation_length(const std::string& text, std::string_view option, std::string_view length_unit) {
  const auto bad = [&](const std::string& why) {
    return Failure(exit_usage, fmt::format("{} {}: {} (expected ROT_DEG,LENGTH, e.g. 0.1,1mm)", option, text, why));
  };
  const auto comma = text.find(',');
  if (comma == std::string::npos) throw bad("no comma between the rotation and the length");
  auto number = [&](std::string part, const char* what) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(part, &used);
    } catch (const std::exception&) {
      throw bad(fmt::format("the {} is not a number", what));
    }
    if (!std::isfinite(v) || v <= 0) throw bad(fmt::format("the {} must be positive and finite", what));
    return std::pair<double, std::string>{v, part.substr(used)};
  };
  const auto [rot, rot_rest] = number(text.substr(0, comma), "rotation");
  if (!rot_rest.empty()) throw bad("the rotation is in degrees, without a unit");
  auto [len, unit] = number(text.substr(comma + 1), "length");
  if (!unit.empty()) {
    if (unit != "mm" && unit != "m") throw bad(fmt::format("unknown length unit \"{}\" (mm or m)", unit));
    len *= metres_per_unit(unit) / metres_per_unit(length_unit);
  }
  return {rot, len};
}

Vector3<double> parse_vector3(const std::string& text, std::string_view option) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  for (std::string part; std::getline(ss, part, ',');) parts.push_back(part);
  Vector3<double> v;
  bool ok = parts.size() == 3 && text.back() != ',';
  for (std::size_t k = 0; ok && k < 3; ++k) {
    std::size_t used = 0;
    try {
      v[static_cast<Eigen::Index>(k)] = std::stod(parts[k], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    ok = used > 0 && used == parts[k].size() && std::isfinite(v[static_cast<Eigen::Index>(k)]);
  }
  if (!ok) throw Failure(exit_usage, fmt::format("{} {}: expected three numbers x,y,z", option, text));
  return v;
}

GuidanceOptions guidance_options_for(const Session& s, const std::string& fulcrum, const std::string& target_point,
                                     double fulcrum_tolerance_mm) {
  GuidanceOptions g = guidance_defaults(s);
  if (fulcrum == "auto") {
    g.fulcrum_mode = GuidanceOptions::FulcrumMode::automatic;
  } else if (fulcrum == "none") {
    g.fulcrum_mode = GuidanceOptions::FulcrumMode::off;
  } else {
    g.fulcrum_mode = GuidanceOptions::FulcrumMode::given;
    g.fulcrum_point = parse_vector3(fulcrum, "--fulcrum");
  }
  g.fulcrum_tolerance = fulcrum_tolerance_mm * metres_per_unit("mm") / metres_per_unit(s.length_unit);
  if (!target_point.empty()) g.target_point = parse_vector3(target_point, "--target-point");
  return g;
}

void set_frame_extra(SessionFrame& f, std::string_view key, std::string_view value) {
  nlohmann::ordered_json extra =
      f.extra.empty() ? nlohmann::ordered_json::object() : nlohmann::ordered_json::parse(f.extra, nullptr, false);
  if (!extra.is_object()) extra = nlohmann::ordered_json::object();
  extra[std::string(key)] = nlohmann::ordered_json::parse(value);
  f.extra = extra.dump();
}

std::string describe_findings(const QualityReport& q, std::string_view session_path) {
  std::string out;
  const auto fixes = [&](const QualityFinding& f) {
    if (f.fix) out += fmt::format("    fix: {}\n", fix_command(*f.fix, session_path));
    for (const auto& o : f.other_fixes) out += fmt::format("    or:  {}\n", fix_command(o, session_path));
  };
  for (const auto& f : q.findings)
    if (f.alarming) {
      out += fmt::format("  - {}\n", f.text);
      fixes(f);
    }
  for (const auto& f : q.findings)
    if (!f.alarming) {
      out += fmt::format("  note: {}\n", f.text);
      fixes(f);
    }
  return out;
}

Failure cannot_calibrate(const CalibrationError& e, std::string_view session_path, bool json) {
  if (json) fmt::print("{}", calibration_error_to_json(e, session_path));
  return Failure(exit_cannot_calibrate, "cannot calibrate: " + describe_calibration_error(e, session_path));
}

std::string describe_quality(const QualityReport& q, Setup setup, std::string_view unit,
                             std::string_view session_path) {
  std::string out = fmt::format("Verdict: {} (tolerance {:g} deg, {:g} {}", to_string(q.verdict),
                                q.tolerance.rotation_deg, q.tolerance.translation, unit);
  if (q.rotation_3sigma_deg && q.translation_3sigma)
    out += fmt::format("; 3 sigma {:.3g} deg, {:.3g} {}", *q.rotation_3sigma_deg, *q.translation_3sigma, unit);
  out += ")\n";
  out += describe_findings(q, session_path);
  // A misread session's figures describe the misreading, not the robot's motions.
  if (std::any_of(q.findings.begin(), q.findings.end(), [](const QualityFinding& f) { return f.alarming && f.fix; }))
    return out;
  if (q.least_determined) {
    const auto& l = *q.least_determined;
    const char* frame = setup == Setup::eye_in_hand ? "hand" : "base";
    out += fmt::format(
        "Least determined ({} frame): rotation about {} (1 sigma {:.3g} deg), translation along {} "
        "(1 sigma {:.3g} {})\n",
        frame, describe_direction(l.rotation_axis), l.rotation_deg, describe_direction(l.translation_direction),
        l.translation, unit);
  }
  out += fmt::format("Camera rotation axes: within {:.1f} deg of {} (camera frame); median rotation {:.0f} deg\n",
                     q.axis_spread_deg, describe_direction(q.principal_camera_axis), q.median_rotation_deg);
  return out;
}

std::string describe_pose(const Pose& pose, std::string_view unit, std::string_view indent) {
  const Quat q = pose.q.canonical();
  const AxisAngle<double> aa = q.to_axis_angle();
  const Eigen::Vector3d rpy = q.to_euler_rpy() / deg;
  const Eigen::Vector3d tu = q.to_rotation_vector();
  const Eigen::Matrix4d m = pose.to_matrix();
  std::string out;
  out += fmt::format("{}quaternion (w x y z)   {:.9f} {:.9f} {:.9f} {:.9f}\n", indent, q.w, q.x, q.y, q.z);
  out += fmt::format("{}translation [{}]{:<{}} {:.6f} {:.6f} {:.6f}\n", indent, unit, "", 8 - unit.size(), pose.t.x(),
                     pose.t.y(), pose.t.z());
  out += fmt::format("{}axis-angle             axis ({:.6f}, {:.6f}, {:.6f}), angle {:.6f} deg\n", indent, aa.axis.x(),
                     aa.axis.y(), aa.axis.z(), aa.angle / deg);
  out += fmt::format("{}theta-u [rad]          {:.9f} {:.9f} {:.9f}\n", indent, tu.x(), tu.y(), tu.z());
  out +=
      fmt::format("{}Euler rpy [deg]        roll {:.6f}, pitch {:.6f}, yaw {:.6f}  (R = Rz(yaw) Ry(pitch) Rx(roll))\n",
                  indent, rpy.x(), rpy.y(), rpy.z());
  out += fmt::format("{}4x4 matrix\n", indent);
  for (int r = 0; r < 4; ++r)
    out += fmt::format("{}  [{:12.8f} {:12.8f} {:12.8f} {:14.8f}]\n", indent, m(r, 0), m(r, 1), m(r, 2), m(r, 3));
  return out;
}

}  // namespace hec::cli
