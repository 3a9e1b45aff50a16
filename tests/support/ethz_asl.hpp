// The ethz-asl example sets in tests/data/ethz-asl (BSD 3-Clause, PROVENANCE.md): for each, the
// hand stream and the camera stream that `hec import csv HAND CAMERA` takes. Used by the tool
// test and by the benchmark's stream study.
#pragma once

namespace hec::testing {

struct EthzAslSet {
  const char* name;
  const char* hand;    ///< relative to tests/data/ethz-asl
  const char* camera;  ///< relative to tests/data/ethz-asl
};

inline constexpr EthzAslSet ethz_asl_sets[] = {
    {"robot_arm_sim", "robot_arm_sim/robot_arm_sim_hand.csv", "robot_arm_sim/robot_arm_sim_camera.csv"},
    {"robot_arm_real", "robot_arm_real/robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv",
     "robot_arm_real/robot_arm_complete_bag_color_and_ir_target_ir.csv"},
    {"prime_sense_1", "prime_sense_1/2017-04-09-18-13-10_vicon_prime_sense.csv",
     "prime_sense_1/2017-04-09-18-13-10_W_camera_rgb_image_raw.csv"},
};

}  // namespace hec::testing
