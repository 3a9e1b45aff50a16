// hec.metrics: the error measures of Schmidt et al. 2003, Table 1 and Fig. 2. Per frame, the
// camera pose measured from the pattern is compared with the pose predicted from the robot
// through the estimated transforms (hec.model).
module;
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <span>
#include <vector>
export module hec.metrics;

export import hec.model;

export namespace hec {

/// Per-frame error of the calibrated model.
struct FrameError {
  int index = 0;
  bool rejected = false;                                ///< attributed to a pose spike by RANSAC
  double difference_norm = 0;                           ///< |q_measured - q_predicted| of camera_T_target (Table 1)
  Vector3<double> euler_deg = Vector3<double>::Zero();  ///< |roll|, |pitch|, |yaw| differences
  double rotation_deg = 0;                              ///< angle between measured and predicted
  double translation = 0;                               ///< |t_measured - t_predicted|, session unit
  double relative_rotation_deg = 0;                     ///< error of the motion from the previous frame (Fig. 2)
  double relative_translation = 0;
};

/// Per-frame errors for `frames` (all with camera poses), Y given; `rejected[j]` flags frame j.
/// The relative errors compare each frame's motion from the previous one (in list order).
std::vector<FrameError> frame_errors(std::span<const Observation> frames, std::span<const bool> rejected, const Pose& X,
                                     const Pose& Y, Setup setup) {
  std::vector<FrameError> out;
  for (std::size_t j = 0; j < frames.size(); ++j) {
    const auto& f = frames[j];
    FrameError e;
    e.index = f.index;
    e.rejected = rejected[j];
    const Pose pred = predicted_camera_T_target(f.base_T_hand, X, Y, setup);
    const Pose& meas = *f.camera_T_target;
    e.difference_norm = difference_norm(meas.q.normalized(), pred.q);
    e.euler_deg = euler_difference_deg(meas.q, pred.q);
    e.rotation_deg = angle_between(meas.q, pred.q) / deg;
    e.translation = (meas.t - pred.t).norm();
    if (j > 0) {
      // Fig. 2: the camera motion from the previous frame, measured vs predicted.
      const Pose& prev = *frames[j - 1].camera_T_target;
      const Pose prev_pred = predicted_camera_T_target(frames[j - 1].base_T_hand, X, Y, setup);
      const Pose m_meas = prev * meas.inverse();
      const Pose m_pred = prev_pred * pred.inverse();
      e.relative_rotation_deg = angle_between(m_meas.q, m_pred.q) / deg;
      e.relative_translation = (m_meas.t - m_pred.t).norm();
    }
    out.push_back(e);
  }
  return out;
}

}  // namespace hec
