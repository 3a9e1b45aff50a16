// OpenCV's cv::calibrateHandEye as the benchmark's peer: its five methods, the inputs of a session
// (translations in metres, the unit of OpenCV's own tests) and X back in the session's unit.
// Include after `import hec;`.
#pragma once
#include <Eigen/Core>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

namespace hec::bench {

struct CvMethod {
  const char* name;
  cv::HandEyeCalibrationMethod id;
};
inline const std::vector<CvMethod> cv_methods = {{"Tsai", cv::CALIB_HAND_EYE_TSAI},
                                                 {"Park", cv::CALIB_HAND_EYE_PARK},
                                                 {"Horaud", cv::CALIB_HAND_EYE_HORAUD},
                                                 {"Andreff", cv::CALIB_HAND_EYE_ANDREFF},
                                                 {"Daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};

/// OpenCV's inputs for one session, translations in metres (the unit of OpenCV's own tests).
/// eye-to-hand passes hand_T_base as "gripper2base" and gets base_T_camera back (OpenCV docs).
struct CvInput {
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  double to_metres = 1;
};

inline CvInput cv_input(const std::vector<Observation>& frames, Setup setup, double metres_per_unit) {
  CvInput in;
  in.to_metres = metres_per_unit;
  for (const auto& f : frames) {
    if (!f.camera_T_target) continue;
    const Pose H = setup == Setup::eye_in_hand ? f.base_T_hand : f.base_T_hand.inverse();
    // cv::Mat shares its buffer: a fresh Mat for every matrix handed over.
    cv::Mat Rh, th, Rc, tc;
    cv::eigen2cv(Eigen::Matrix3d(H.rotation_matrix()), Rh);
    cv::eigen2cv(Eigen::Vector3d(H.t * metres_per_unit), th);
    cv::eigen2cv(Eigen::Matrix3d(f.camera_T_target->rotation_matrix()), Rc);
    cv::eigen2cv(Eigen::Vector3d(f.camera_T_target->t * metres_per_unit), tc);
    in.R_g2b.push_back(Rh);
    in.t_g2b.push_back(th);
    in.R_t2c.push_back(Rc);
    in.t_t2c.push_back(tc);
  }
  return in;
}

/// X in the session's unit; NaN pose when OpenCV fails or returns non-finite numbers.
inline Pose cv_solve(const CvInput& in, cv::HandEyeCalibrationMethod method) {
  constexpr double nan_v = std::numeric_limits<double>::quiet_NaN();
  const Pose bad{Quat{nan_v, nan_v, nan_v, nan_v}, Eigen::Vector3d::Constant(nan_v)};
  try {
    cv::Mat R, t;
    cv::calibrateHandEye(in.R_g2b, in.t_g2b, in.R_t2c, in.t_t2c, R, t, method);
    Eigen::Matrix3d Re;
    Eigen::Vector3d te;
    cv::cv2eigen(R, Re);
    cv::cv2eigen(t, te);
    if (!Re.allFinite() || !te.allFinite()) return bad;
    const Quat q = Quat::from_matrix(Re);
    if (!(q.norm() > 0.5)) return bad;  // not a rotation (e.g. all zeros when a method gives up)
    return {q.normalized(), Eigen::Vector3d(te / in.to_metres)};
  } catch (const cv::Exception&) {
    return bad;
  }
}

}  // namespace hec::bench
