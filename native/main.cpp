// hec: command-line entry point.

#include <CLI/CLI.hpp>
#include <fmt/core.h>
#include <Eigen/Core>
#include <numbers>
import hec;


namespace {
int run_algebra_demo() {
  const hec::Quat q = hec::Quat::from_axis_angle({0, 0, 1}, std::numbers::pi / 2);
  const Eigen::Vector3d y = q.rotate({1, 0, 0});
  fmt::print("90 deg about z: q = ({:.6f}, {:.6f}, {:.6f}, {:.6f}) maps x to ({:.3f}, {:.3f}, {:.3f})\n",
             q.w, q.x, q.y, q.z, y.x(), y.y(), y.z());
  const auto h = hec::DualQuat::from_rotation_translation(q, {0, 0, 2});
  const auto s = h.to_screw();
  fmt::print("with 2 along z, as a screw: angle {:.4f} rad, pitch {:.4f}, axis ({:.1f}, {:.1f}, {:.1f})\n",
             s.angle, s.pitch, s.direction.x(), s.direction.y(), s.direction.z());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hec: robust hand-eye calibration with dual quaternions"};
  app.require_subcommand(1);
  auto* demo = app.add_subcommand("algebra-demo", "Show the quaternion conventions on a small example");
  CLI11_PARSE(app, argc, argv);
  if (demo->parsed()) return run_algebra_demo();
  return 0;
}
