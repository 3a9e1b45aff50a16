// `hec algebra-demo`: the quaternion conventions on a small example.
#include <fmt/core.h>
#include <Eigen/Core>
#include <numbers>

#include "commands.hpp"
#include "../support.hpp"

namespace hec::cli {

void add_algebra_demo_command(CLI::App& app) {
  auto* c = app.add_subcommand("algebra-demo", "Show the quaternion conventions on a small example");
  c->callback([] {
    const Quat q = Quat::from_axis_angle({0, 0, 1}, std::numbers::pi / 2);
    const Eigen::Vector3d y = q.rotate({1, 0, 0});
    fmt::print("90 deg about z: q = ({:.6f}, {:.6f}, {:.6f}, {:.6f}) maps x to ({:.3f}, {:.3f}, {:.3f})\n", q.w, q.x,
               q.y, q.z, y.x(), y.y(), y.z());
    const auto h = DualQuat::from_rotation_translation(q, {0, 0, 2});
    const auto s = h.to_screw();
    fmt::print("with 2 along z, as a screw: angle {:.4f} rad, pitch {:.4f}, axis ({:.1f}, {:.1f}, {:.1f})\n", s.angle,
               s.pitch, s.direction.x(), s.direction.y(), s.direction.z());
  });
}

}  // namespace hec::cli
