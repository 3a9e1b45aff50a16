// The simulated robot: its joints follow the core simulator's endoscope path, and the camera
// truth it gives puts the target in front of the camera.
#include <doctest/doctest.h>

#include <Eigen/LU>
#include <cmath>
#include <vector>

#include "hw/robot/sim_robot.hpp"

import hec;

using namespace hec::hw;

TEST_CASE("sim robot: reachable path, smooth joints within limits, target in view") {
  SimRobotOptions o;
  o.path_frames = 60;
  SimRobot robot(o);
  MESSAGE("IK residual along the path: " << robot.max_ik_position_error() << " mm, " << robot.max_ik_rotation_error()
                                         << " rad");
  // The AESOP joint ranges (wrist 90 / 180 degrees) do not reach every pose of the simulator's
  // path; the robot follows it closely and the truth is always the forward kinematics.
  CHECK(robot.max_ik_position_error() < 50.0);
  CHECK(robot.max_ik_rotation_error() < 0.1);
  for (int k = 0; k < 60; ++k) {
    const JointValues q = robot.true_joints(k * robot.period());
    CHECK(robot.model().check_limits(q).empty());
    const Eigen::Matrix4d camera_T_target =
        (robot.model().forward(q) * robot.hand_T_camera()).inverse() * robot.base_T_target();
    CHECK(camera_T_target(2, 3) > 50);  // in front of the camera, at endoscope distance
    CHECK(camera_T_target(2, 3) < 250);
  }
  // Same seed, same robot (the recorder's synthetic camera relies on it).
  SimRobot again(o);
  CHECK((again.base_T_target() - robot.base_T_target()).norm() < 1e-9);
  // Measured joints scatter around the truth with the configured noise.
  int off = 0;
  for (int k = 0; k < 60; ++k) {
    const double time = (k + 0.5) * robot.period();  // between path poses: never a spike
    const JointValues t = robot.true_joints(time), m = robot.measured_joints(time);
    off += std::abs(m[0] - t[0]) > 0.1 ? 1 : 0;  // 5 sigma
  }
  CHECK(off == 0);
  // At a spike pose the reading jumps by the spike.
  REQUIRE(!robot.spike_poses().empty());
  const double ts = robot.spike_poses().front() * robot.period();
  CHECK(std::abs(robot.measured_joints(ts)[0] - robot.true_joints(ts)[0]) > 2.5);
}

TEST_CASE("sim robot: the wide-angle camera sees the board centre in most path poses") {
  SimRobotOptions o;
  SimRobot robot(o);
  double worst = 0, sum = 0;
  int in_view = 0;
  for (int k = 0; k < 100; ++k) {
    const JointValues q = robot.true_joints(k * robot.period());
    const Eigen::Matrix4d c = (robot.model().forward(q) * robot.hand_T_camera()).inverse() * robot.base_T_target();
    const Eigen::Vector3d p = c.topRightCorner<3, 1>();
    const double ang = std::atan2(p.head<2>().norm(), p.z()) * 57.3;
    worst = std::max(worst, ang);
    in_view += ang < 40 ? 1 : 0;  // the simulated endoscope optics cover about 50 degrees off axis
    sum += ang;
  }
  MESSAGE("off-axis angle of the board centre: mean " << sum / 100 << " deg, worst " << worst << " deg");
  CHECK(in_view >= 40);
  CHECK(worst < 90);  // always in front of the camera
}

TEST_CASE("sim robot: every path pose passes the endoscope through one trocar point") {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    CAPTURE(seed);
    SimRobotOptions o;
    o.seed = seed;
    SimRobot robot(o);
    std::vector<hec::Pose> poses;
    for (int k = 0; k < 100; ++k)
      poses.push_back(hec::Pose::from_matrix(robot.model().forward(robot.true_joints(k * robot.period()))));
    const auto f = hec::find_fulcrum(poses, 0.05);
    REQUIRE(f);
    CHECK(f->rms_distance < 0.01);
  }
}

TEST_CASE("sim robot: a motion command leaves the path, moves at the joint speed and holds; out of range is refused") {
  SimRobotOptions o;
  o.spike_fraction = 0;
  o.joint_speed_deg = 20;
  o.slide_speed_mm = 20;
  SimRobot robot(o);
  const JointValues start = robot.true_joints(1.0);
  JointValues target = start;
  target[1] += 10 * 3.14159265358979 / 180;  // 10 degrees on joint 2: half a second at 20 deg/s
  CHECK(robot.state(1.0) == RobotState::ready);
  REQUIRE(robot.command(target, 1.0) == RobotError::none);
  CHECK(robot.state(1.2) == RobotState::moving);
  const JointValues mid = robot.true_joints(1.25);
  CHECK(mid[1] == doctest::Approx(start[1] + 0.5 * (target[1] - start[1])).epsilon(1e-9));
  CHECK(robot.state(1.6) == RobotState::ready);
  for (double t : {1.6, 5.0, 50.0})
    for (std::size_t j = 0; j < 7; ++j) CHECK(robot.true_joints(t)[j] == doctest::Approx(target[j]));
  JointValues bad = target;
  bad[0] = 1000;  // beyond the 381 mm slide
  CHECK(robot.command(bad, 6.0) == RobotError::joint_limit);
  CHECK(robot.true_joints(7.0)[0] == doctest::Approx(target[0]));  // the refused command changed nothing
}
