// The simulated robot's camera head re-mounted (`hec sim-robot` and `hec record --simulate`).
// Include LAST (imports hec modules through support.hpp).
#pragma once
#include <string>

#include "hw/robot/sim_robot.hpp"
#include "../support.hpp"

namespace hec::cli {

/// --remount ROT_DEG,LENGTH of the simulated robot (sim-robot, record --simulate): its camera head
/// re-mounted by that much (SimRobotOptions::remount_deg, remount_mm; LENGTH in mm).
inline void apply_remount(const std::string& text, hw::SimRobotOptions& o) {
  if (text.empty()) return;
  const RotationLength r = parse_rotation_length(text, "--remount", "mm");
  o.remount_deg = r.rotation_deg;
  o.remount_mm = r.length;
}

}  // namespace hec::cli
