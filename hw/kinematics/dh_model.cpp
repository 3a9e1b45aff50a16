#include "hw/kinematics/dh_model.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <fmt/core.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

import hec.quat; // hec::deg

#ifndef HEC_HW_DEFAULT_DH
#define HEC_HW_DEFAULT_DH "hw/config/aesop3000_dh.json"
#endif

namespace hec::hw {

namespace {

Eigen::Matrix4d rot_z(double t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = std::cos(t);
  m(0, 1) = -std::sin(t);
  m(1, 0) = std::sin(t);
  m(1, 1) = std::cos(t);
  return m;
}
Eigen::Matrix4d rot_x(double t) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(1, 1) = std::cos(t);
  m(1, 2) = -std::sin(t);
  m(2, 1) = std::sin(t);
  m(2, 2) = std::cos(t);
  return m;
}
Eigen::Matrix4d trans(double x, double y, double z) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 3) = x;
  m(1, 3) = y;
  m(2, 3) = z;
  return m;
}

/// Rotation vector of R (log map), robust near 0 and pi.
Eigen::Vector3d log_rotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

double number(const nlohmann::json& j, const char* key, std::string_view where) {
  if (!j.contains(key)) throw ConfigError(fmt::format("{}: missing field '{}'", where, key));
  const auto& v = j.at(key);
  if (!v.is_number()) throw ConfigError(fmt::format("{}: field '{}' must be a number", where, key));
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw ConfigError(fmt::format("{}: field '{}' is not finite", where, key));
  return x;
}

Eigen::Matrix4d pose_field(const nlohmann::json& j, std::string_view where) {
  // {"rpy_deg": [r, p, y], "t": [x, y, z]} with R = Rz(y) Ry(p) Rx(r).
  if (!j.is_object()) throw ConfigError(fmt::format("{}: must be an object with rpy_deg and t", where));
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (const char* key : {"rpy_deg", "t"}) {
    if (!j.contains(key) || !j.at(key).is_array() || j.at(key).size() != 3) {
      throw ConfigError(fmt::format("{}: field '{}' must be an array of 3 numbers", where, key));
    }
    for (const auto& x : j.at(key)) {
      if (!x.is_number() || !std::isfinite(x.get<double>())) {
        throw ConfigError(fmt::format("{}: field '{}' holds a non-number", where, key));
      }
    }
  }
  const auto& r = j.at("rpy_deg");
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(r[2].get<double>() * deg, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(r[1].get<double>() * deg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(r[0].get<double>() * deg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  m.topLeftCorner<3, 3>() = R;
  for (int i = 0; i < 3; ++i) m(i, 3) = j.at("t")[static_cast<std::size_t>(i)].get<double>();
  return m;
}
}  // namespace

Eigen::Matrix4d DhModel::link(std::size_t i, double q) const {
  const DhJoint& j = joints.at(i);
  const double theta = j.theta + (j.prismatic ? 0.0 : q);
  const double d = j.d + (j.prismatic ? q : 0.0);
  return rot_z(theta) * trans(0, 0, d) * trans(j.a, 0, 0) * rot_x(j.alpha);
}

Eigen::Matrix4d DhModel::forward(const JointValues& q) const {
  Eigen::Matrix4d m = base_T_joint0;
  for (std::size_t i = 0; i < joints.size(); ++i) m = m * link(i, q[i]);
  return m * flange_T_hand;
}

std::string DhModel::check_limits(const JointValues& q) const {
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (!std::isfinite(q[i]) || q[i] < joints[i].min - 1e-9 || q[i] > joints[i].max + 1e-9) {
      const double s = joints[i].prismatic ? 1.0 : 1.0 / deg;
      return fmt::format("joint {} ({}) = {:.3f} outside [{:.3f}, {:.3f}] {}", i + 1, joints[i].name, q[i] * s,
                         joints[i].min * s, joints[i].max * s, joints[i].prismatic ? "mm" : "deg");
    }
  }
  return {};
}

JointValues DhModel::clamp(const JointValues& q) const {
  JointValues out = q;
  for (std::size_t i = 0; i < joints.size(); ++i) out[i] = std::clamp(q[i], joints[i].min, joints[i].max);
  return out;
}

IkResult DhModel::inverse(const Eigen::Matrix4d& target, const JointValues& start, int max_iterations) const {
  constexpr double rot_weight = 100.0;  // mm per radian: balances position and orientation rows
  const auto error = [&](const JointValues& q) {
    const Eigen::Matrix4d T = forward(q);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = target.topRightCorner<3, 1>() - T.topRightCorner<3, 1>();
    e.tail<3>() = log_rotation(target.topLeftCorner<3, 3>() * T.topLeftCorner<3, 3>().transpose()) * rot_weight;
    return e;
  };
  IkResult r;
  r.q = clamp(start);
  Eigen::Matrix<double, 6, 1> e = error(r.q);
  double lambda = 1.0;
  for (r.iterations = 0; r.iterations < max_iterations; ++r.iterations) {
    if (e.head<3>().norm() < 1e-6 && e.tail<3>().norm() / rot_weight < 1e-9) break;
    Eigen::Matrix<double, 6, 7> J;
    for (std::size_t i = 0; i < 7; ++i) {
      JointValues qp = r.q;
      const double h = 1e-6;
      qp[i] += h;
      J.col(static_cast<Eigen::Index>(i)) = (e - error(qp)) / h;  // d(forward)/dq = -d(error)/dq
    }
    const Eigen::Matrix<double, 6, 6> JJt =
        J * J.transpose() + Eigen::Matrix<double, 6, 6>::Identity() * (lambda * lambda);
    const Eigen::Matrix<double, 7, 1> dq = J.transpose() * JJt.inverse() * e;
    JointValues qn = r.q;
    for (std::size_t i = 0; i < 7; ++i) qn[i] += dq[static_cast<Eigen::Index>(i)];
    qn = clamp(qn);
    const Eigen::Matrix<double, 6, 1> en = error(qn);
    if (en.norm() < e.norm()) {
      r.q = qn;
      e = en;
      lambda = std::max(lambda * 0.5, 1e-4);
    } else {
      lambda *= 4.0;
      if (lambda > 1e6) break;
    }
  }
  r.position_error = e.head<3>().norm();
  r.rotation_error = e.tail<3>().norm() / rot_weight;
  r.converged = r.position_error < 1e-3 && r.rotation_error < 1e-6;
  return r;
}

DhModel parse_dh_model(std::string_view json_text, std::string_view source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw ConfigError(fmt::format("{}: not valid JSON at byte {}", source, e.byte));
  }
  if (!j.is_object()) throw ConfigError(fmt::format("{}: top level must be an object", source));
  if (j.value("format", std::string()) != "hec-dh") {
    throw ConfigError(fmt::format("{}: field 'format' must be \"hec-dh\"", source));
  }
  if (!j.contains("version") || !j.at("version").is_number_integer() || j.at("version").get<int>() != 1) {
    throw ConfigError(fmt::format("{}: field 'version' must be 1", source));
  }
  const std::string lu = j.value("length_unit", std::string("mm"));
  const std::string au = j.value("angle_unit", std::string("deg"));
  if (lu != "mm" && lu != "m")
    throw ConfigError(fmt::format("{}: field 'length_unit' must be \"mm\" or \"m\"", source));
  if (au != "deg" && au != "rad")
    throw ConfigError(fmt::format("{}: field 'angle_unit' must be \"deg\" or \"rad\"", source));
  const double ls = lu == "m" ? 1000.0 : 1.0;
  const double as = au == "deg" ? deg : 1.0;
  DhModel m;
  m.robot = j.contains("robot") && j.at("robot").is_string() ? j.at("robot").get<std::string>() : "robot";
  if (!j.contains("joints") || !j.at("joints").is_array() || j.at("joints").size() != 7) {
    throw ConfigError(fmt::format("{}: field 'joints' must be an array of 7 joints", source));
  }
  for (std::size_t i = 0; i < 7; ++i) {
    const auto& jj = j.at("joints")[i];
    const std::string where = fmt::format("{}: joints[{}]", source, i);
    if (!jj.is_object()) throw ConfigError(fmt::format("{}: must be an object", where));
    DhJoint d;
    d.name =
        jj.contains("name") && jj.at("name").is_string() ? jj.at("name").get<std::string>() : fmt::format("j{}", i + 1);
    const std::string type = jj.contains("type") && jj.at("type").is_string() ? jj.at("type").get<std::string>() : "";
    if (type != "prismatic" && type != "revolute") {
      throw ConfigError(fmt::format("{}: field 'type' must be \"prismatic\" or \"revolute\"", where));
    }
    d.prismatic = type == "prismatic";
    d.a = number(jj, "a", where) * ls;
    d.alpha = number(jj, "alpha", where) * as;
    d.d = number(jj, "d", where) * ls;
    d.theta = number(jj, "theta", where) * as;
    const double qs = d.prismatic ? ls : as;
    d.min = number(jj, "min", where) * qs;
    d.max = number(jj, "max", where) * qs;
    if (!(d.min <= d.max)) throw ConfigError(fmt::format("{}: 'min' is larger than 'max'", where));
    m.joints.push_back(d);
  }
  const auto scale_t = [&](Eigen::Matrix4d t) {
    t.topRightCorner<3, 1>() *= ls;
    return t;
  };
  if (j.contains("base_T_joint0"))
    m.base_T_joint0 = scale_t(pose_field(j.at("base_T_joint0"), fmt::format("{}: base_T_joint0", source)));
  if (j.contains("flange_T_hand"))
    m.flange_T_hand = scale_t(pose_field(j.at("flange_T_hand"), fmt::format("{}: flange_T_hand", source)));
  return m;
}

DhModel load_dh_model(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("{}: cannot open the DH configuration", path));
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_dh_model(ss.str(), path);
}

std::string default_dh_config_path() { return HEC_HW_DEFAULT_DH; }

DhModel default_aesop_model() { return load_dh_model(default_dh_config_path()); }

}  // namespace hec::hw
