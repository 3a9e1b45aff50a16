// hec.observation: what the calibration consumes, one record per recorded frame.
module;
#include <optional>
#include <string_view>
export module hec.observation;

export import hec.pose;

export namespace hec {

/// Which transform is unknown.
enum class Setup {
  eye_in_hand,  ///< camera on the hand; unknown hand_T_camera (by-product base_T_target)
  eye_to_hand,  ///< camera fixed, target on the hand; unknown base_T_camera (by-product hand_T_target)
};

constexpr std::string_view to_string(Setup s) { return s == Setup::eye_in_hand ? "eye-in-hand" : "eye-to-hand"; }

/// One frame: the robot's pose and, when the pattern was found, the camera's view of it.
struct Observation {
  int index = 0;                        ///< frame index as recorded (not necessarily 0..n-1)
  Pose base_T_hand;                     ///< from the robot
  std::optional<Pose> camera_T_target;  ///< from the pattern; empty when it was not found
};

}  // namespace hec
