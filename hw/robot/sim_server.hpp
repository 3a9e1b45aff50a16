// The protocol server of the simulated robot on a pseudo-terminal master.
#pragma once
#include <atomic>
#include <chrono>

#include "hw/robot/sim_robot.hpp"
#include "hw/serial/serial_port.hpp"

namespace hec::hw {

/// Answers requests on `master` from `robot` until `stop` is set. Time runs from `start`.
/// Never throws on bad bytes (they are dropped); a closed client side is waited out.
void serve_sim_robot(SerialPort& master, SimRobot& robot, const std::atomic<bool>& stop,
                     std::chrono::steady_clock::time_point start);

}  // namespace hec::hw
