// hec.metrics: the error measures of Schmidt et al. 2003, Table 1 and Fig. 2. Per frame, the
// camera pose measured from the pattern is compared with the pose predicted from the robot
// through the estimated transforms.
module;
#include <Eigen/Core>
#include <cmath>
#include <numbers>
#include <span>
#include <vector>
export module hec.metrics;

import hec.linalg;
export import hec.observation;

export namespace hec {

/// Per-frame error of the calibrated model.
struct FrameError {
  int index = 0;
  bool rejected = false;             ///< attributed to a pose spike by RANSAC
  double difference_norm = 0;        ///< |q_measured - q_predicted| of camera_T_target (Table 1)
  Vector3<double> euler_deg = Vector3<double>::Zero();  ///< |roll|, |pitch|, |yaw| differences
  double rotation_deg = 0;           ///< angle between measured and predicted
  double translation = 0;            ///< |t_measured - t_predicted|, session unit
  double relative_rotation_deg = 0;  ///< error of the motion from the previous frame (Fig. 2)
  double relative_translation = 0;
};

/// camera_T_target predicted from the robot pose: eye-in-hand X = hand_T_camera,
/// Y = base_T_target: (base_T_hand X)^-1 Y; eye-to-hand X = base_T_camera, Y = hand_T_target:
/// X^-1 base_T_hand Y.
Pose predicted_camera_T_target(const Pose& base_T_hand, const Pose& X, const Pose& Y, Setup setup) {
  return setup == Setup::eye_in_hand ? (base_T_hand * X).inverse() * Y : X.inverse() * base_T_hand * Y;
}

/// The by-product Y seen from one frame: eye-in-hand base_T_hand X camera_T_target,
/// eye-to-hand base_T_hand^-1 X camera_T_target.
Pose target_from_frame(const Observation& f, const Pose& X, Setup setup) {
  return setup == Setup::eye_in_hand ? f.base_T_hand * X * *f.camera_T_target
                                     : f.base_T_hand.inverse() * X * *f.camera_T_target;
}

/// Mean of rigid transforms: rotation as the chordal L2 mean (dominant eigenvector of
/// sum q q^T, sign-free), translation as the arithmetic mean. Precondition: not empty.
Pose mean_pose(std::span<const Pose> poses) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  Vector3<double> t = Vector3<double>::Zero();
  for (const auto& p : poses) {
    const Vector4<double> q = p.q.wxyz();
    M += q * q.transpose();
    t += p.t;
  }
  const auto es = symmetric_eigen(M);
  return {Quat::from_wxyz(es.vectors.col(3)).normalized().canonical(), t / double(poses.size())};
}

/// Per-frame errors for `frames` (all with camera poses), Y given; `rejected[j]` flags frame j.
/// The relative errors compare each frame's motion from the previous one (in list order).
std::vector<FrameError> frame_errors(std::span<const Observation> frames, std::span<const bool> rejected,
                                     const Pose& X, const Pose& Y, Setup setup) {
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
