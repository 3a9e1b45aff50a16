// DH forward kinematics against poses computed by hand, the config parser's errors, and the
// inverse kinematics against the forward model.
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "hw/kinematics/dh_model.hpp"

using namespace hec::hw;
constexpr double pi = std::numbers::pi;
constexpr double deg = pi / 180;

namespace {
std::string two_link_config(const std::string& extra = "") {
  // A planar arm: prismatic z, two revolute links of 300 and 200 mm, then four null joints.
  return R"({"format":"hec-dh","version":1,"length_unit":"mm","angle_unit":"deg",)" + extra + R"("joints":[
    {"type":"prismatic","a":0,"alpha":0,"d":10,"theta":0,"min":0,"max":400},
    {"type":"revolute","a":300,"alpha":0,"d":0,"theta":0,"min":-180,"max":180},
    {"type":"revolute","a":200,"alpha":0,"d":0,"theta":0,"min":-180,"max":180},
    {"type":"revolute","a":0,"alpha":0,"d":0,"theta":0,"min":-180,"max":180},
    {"type":"revolute","a":0,"alpha":0,"d":0,"theta":0,"min":-180,"max":180},
    {"type":"revolute","a":0,"alpha":0,"d":0,"theta":0,"min":-180,"max":180},
    {"type":"revolute","a":0,"alpha":0,"d":0,"theta":0,"min":-180,"max":180}]})";
}
}  // namespace

TEST_CASE("planar arm: x = a1 cos q1 + a2 cos(q1+q2), z = d + slide") {
  const DhModel m = parse_dh_model(two_link_config(), "test");
  const double q1 = 30 * deg, q2 = 45 * deg;
  const Eigen::Matrix4d T = m.forward({50, q1, q2, 0, 0, 0, 0});
  CHECK(T(0, 3) == doctest::Approx(300 * std::cos(q1) + 200 * std::cos(q1 + q2)));
  CHECK(T(1, 3) == doctest::Approx(300 * std::sin(q1) + 200 * std::sin(q1 + q2)));
  CHECK(T(2, 3) == doctest::Approx(60));
  // Orientation: rotation by q1 + q2 about z.
  CHECK(T(0, 0) == doctest::Approx(std::cos(q1 + q2)));
  CHECK(T(1, 0) == doctest::Approx(std::sin(q1 + q2)));
  CHECK(T(2, 2) == doctest::Approx(1));
  // Joints 4..7 all rotate about the same z axis: they add to the yaw only.
  const Eigen::Matrix4d U = m.forward({50, q1, q2, 10 * deg, 0, 0, 5 * deg});
  CHECK(U(0, 3) == doctest::Approx(T(0, 3)));
  CHECK(U(1, 0) == doctest::Approx(std::sin(q1 + q2 + 15 * deg)));
}

TEST_CASE("base and tool transforms from the file wrap the chain") {
  const DhModel m = parse_dh_model(
      two_link_config(
          R"("base_T_joint0":{"rpy_deg":[0,0,90],"t":[1,2,3]},"flange_T_hand":{"rpy_deg":[0,0,0],"t":[0,0,100]},)"),
      "test");
  const Eigen::Matrix4d T = m.forward({0, 0, 0, 0, 0, 0, 0});
  // Arm along x (500 mm), rotated 90 deg about z -> along y; plus the base offset; tool 100 mm up.
  CHECK(T(0, 3) == doctest::Approx(1));
  CHECK(T(1, 3) == doctest::Approx(502));
  CHECK(T(2, 3) == doctest::Approx(113));
}

TEST_CASE("default AESOP 3000 model at hand-computed joint positions") {
  const DhModel m = default_aesop_model();
  REQUIRE(m.joints.size() == 7);
  CHECK(m.joints[0].prismatic);
  CHECK(m.joints[0].max == doctest::Approx(381));
  CHECK(m.joints[1].a == doctest::Approx(390));
  CHECK(m.joints[2].a == doctest::Approx(90));
  CHECK(m.joints[4].d == doctest::Approx(295));
  CHECK(m.joints[5].a == doctest::Approx(16.5));
  CHECK((m.joints[1].max - m.joints[1].min) / deg == doctest::Approx(315));
  CHECK((m.joints[2].max - m.joints[2].min) / deg == doctest::Approx(282));
  CHECK((m.joints[3].max - m.joints[3].min) / deg == doctest::Approx(90));
  CHECK((m.joints[4].max - m.joints[4].min) / deg == doctest::Approx(270));
  CHECK((m.joints[5].max - m.joints[5].min) / deg == doctest::Approx(180));

  // All joints zero, slide at 100 mm. By hand: after j1..j3 the frame sits at (390 + 90, 0, 100)
  // with its z axis turned by alpha3 = -90 deg about x, i.e. z3 = +y0, y3 = -z0. j4 (alpha +90)
  // turns it back: z4 = z0. j5 moves d5 = 295 along z4 = +z0 and turns z5 = +y0 (alpha -90);
  // j6 moves a6 = 16.5 along x5 = x0 and turns back z6 = z0 (alpha +90).
  const Eigen::Matrix4d T = m.forward({100, 0, 0, 0, 0, 0, 0});
  CHECK(T(0, 3) == doctest::Approx(390 + 90 + 16.5));
  CHECK(T(1, 3) == doctest::Approx(0).epsilon(1e-9));
  CHECK(T(2, 3) == doctest::Approx(100 + 295));
  CHECK((T.topLeftCorner<3, 3>() - Eigen::Matrix3d::Identity()).norm() == doctest::Approx(0).epsilon(1e-9));

  // Shoulder at 90 deg: the whole arm turns about the vertical axis: x -> y.
  const Eigen::Matrix4d S = m.forward({100, 90 * deg, 0, 0, 0, 0, 0});
  CHECK(S(0, 3) == doctest::Approx(0).epsilon(1e-9));
  CHECK(S(1, 3) == doctest::Approx(496.5));
  CHECK(S(2, 3) == doctest::Approx(395));

  // Elbow at 90 deg: the 90 mm link stays along x, the rest (16.5 mm) turns to +y.
  const Eigen::Matrix4d E = m.forward({0, 0, 90 * deg, 0, 0, 0, 0});
  CHECK(E(0, 3) == doctest::Approx(390));
  CHECK(E(1, 3) == doctest::Approx(90 + 16.5));
  CHECK(E(2, 3) == doctest::Approx(295));

  // Endoscope roll (j7) only rotates the hand about its own z axis, position unchanged.
  const Eigen::Matrix4d R = m.forward({100, 0, 0, 0, 0, 0, 40 * deg});
  CHECK((R.topRightCorner<3, 1>() - T.topRightCorner<3, 1>()).norm() == doctest::Approx(0).epsilon(1e-9));
  CHECK(R(0, 0) == doctest::Approx(std::cos(40 * deg)));
  CHECK(R(1, 0) == doctest::Approx(std::sin(40 * deg)));
}

TEST_CASE("joint limits") {
  const DhModel m = default_aesop_model();
  CHECK(m.check_limits({100, 0, 0, 0, 0, 0, 0}).empty());
  const std::string e = m.check_limits({400, 0, 0, 0, 0, 0, 0});
  CHECK(e.find("joint 1") != std::string::npos);
  CHECK(m.check_limits({100, 0, 0, 50 * deg, 0, 0, 0}).find("joint 4") != std::string::npos);
  CHECK(!m.check_limits({std::nan(""), 0, 0, 0, 0, 0, 0}).empty());
}

TEST_CASE("inverse kinematics recovers reachable poses from a nearby start") {
  const DhModel m = default_aesop_model();
  std::mt19937 rng(5);
  for (int k = 0; k < 20; ++k) {
    JointValues q{};
    for (std::size_t i = 0; i < 7; ++i) {
      const double lo = m.joints[i].min, hi = m.joints[i].max;
      q[i] = std::uniform_real_distribution<double>(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo))(rng);
    }
    JointValues start = q;
    for (std::size_t i = 0; i < 7; ++i) start[i] += (i == 0 ? 5.0 : 0.05);
    const IkResult r = m.inverse(m.forward(q), start);
    CHECK(r.converged);
    const Eigen::Matrix4d T = m.forward(r.q);
    CHECK((T - m.forward(q)).topRightCorner<3, 1>().norm() < 1e-3);
    CHECK(m.check_limits(r.q).empty());
  }
}

TEST_CASE("DH configuration errors name the field") {
  const auto err = [](const std::string& text) {
    try {
      (void)parse_dh_model(text, "cfg.json");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  CHECK(err("{").find("not valid JSON") != std::string::npos);
  CHECK(err(R"({"format":"x"})").find("format") != std::string::npos);
  std::string c = two_link_config();
  CHECK(err(std::string(c).replace(c.find("\"a\":300"), 7, "\"a\":\"x\"")).find("joints[1]: field 'a'") !=
        std::string::npos);
  CHECK(err(std::string(c).replace(c.find("prismatic"), 9, "sliding")).find("joints[0]: field 'type'") !=
        std::string::npos);
  CHECK(err(std::string(c).replace(c.find("\"max\":400"), 9, "\"max\":-1")).find("min") != std::string::npos);
  CHECK_THROWS_AS((void)load_dh_model("/nonexistent/dh.json"), ConfigError);
}
