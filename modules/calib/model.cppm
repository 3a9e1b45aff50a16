// hec.model: the observation model, what a frame measures given the two unknown transforms, and
// the mean of poses by which the by-product is estimated. Shared by the refinement, the error
// measures and the quality verdict.
module;
#include <Eigen/Core>
#include <span>
export module hec.model;

import hec.linalg;
export import hec.observation;

export namespace hec {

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

}  // namespace hec
