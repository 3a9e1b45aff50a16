#include "hw/robot/sim_server.hpp"

#include <array>
#include <thread>

#include "hw/robot/robot_link.hpp"

namespace hec::hw {

void serve_sim_robot(SerialPort& master, SimRobot& robot, const std::atomic<bool>& stop,
                     std::chrono::steady_clock::time_point start) {
  AesopCodec codec;
  const auto now = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  while (!stop) {
    std::array<std::uint8_t, 256> buf{};
    std::size_t n = 0;
    try {
      n = master.read_some(buf, std::chrono::milliseconds(50));
    } catch (const SerialError&) {
      // No client has the slave open (hang-up): wait for the next one.
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    codec.feed(std::span(buf.data(), n));
    while (auto ev = codec.poll()) {
      const auto* m = std::get_if<Message>(&*ev);
      if (!m) continue;  // rejected bytes: the client times out and retries
      const double t = now();
      RobotBackend backend;
      backend.joints = [&] { return robot.measured_joints(t); };
      backend.state = [&] { return robot.state(t); };
      backend.truth = [&] { return robot.true_joints(t); };
      backend.world = [&] { return std::optional<WorldValues>(robot.world()); };
      backend.move = [&](const JointValues& q) { return robot.command(q, t); };
      const Message reply = robot_reply(*m, backend);
      try {
        master.write_all(codec.encode(reply));
      } catch (const SerialError&) {
        break;  // client went away mid-reply
      }
    }
  }
}

}  // namespace hec::hw
