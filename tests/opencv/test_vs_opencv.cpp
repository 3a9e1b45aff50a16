// hec against every method of OpenCV's calibrateHandEye on the same data, at the noise of
// OpenCV's own hand-eye test (camera 0.002 rad / 5 mm, robot 0.001 rad / 1 mm).
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <string>
#include <vector>

#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

namespace {
Pose opencv_calibrate(const std::vector<Observation>& frames, cv::HandEyeCalibrationMethod method) {
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  for (const auto& f : frames) {
    // cv::Mat shares its buffer: a fresh Mat for every matrix handed over.
    cv::Mat Rh, th, Rc, tc;
    cv::eigen2cv(Eigen::Matrix3d(f.base_T_hand.rotation_matrix()), Rh);
    cv::eigen2cv(Eigen::Vector3d(f.base_T_hand.t), th);
    cv::eigen2cv(Eigen::Matrix3d(f.camera_T_target->rotation_matrix()), Rc);
    cv::eigen2cv(Eigen::Vector3d(f.camera_T_target->t), tc);
    R_g2b.push_back(Rh);
    t_g2b.push_back(th);
    R_t2c.push_back(Rc);
    t_t2c.push_back(tc);
  }
  cv::Mat R, t;
  cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R, t, method);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  return {Quat::from_matrix(Re), te};
}
/// OpenCV's five hand-eye methods, by name.
std::vector<std::pair<std::string, cv::HandEyeCalibrationMethod>> opencv_methods() {
  return {{"Tsai", cv::CALIB_HAND_EYE_TSAI},
          {"Park", cv::CALIB_HAND_EYE_PARK},
          {"Horaud", cv::CALIB_HAND_EYE_HORAUD},
          {"Andreff", cv::CALIB_HAND_EYE_ANDREFF},
          {"Daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
}
}  // namespace

TEST_CASE("at OpenCV's test noise hec is at least as accurate as the best OpenCV method") {
  const auto methods = opencv_methods();
  std::vector<double> cv_rot(methods.size(), 0), cv_t(methods.size(), 0);
  double hec_rot = 0, hec_t = 0;
  for (unsigned seed = 1; seed <= 60; ++seed) {
    // Metres; OpenCV's test noise; robot rotations within 46 degrees of the start (OpenCV's
    // methods lose accuracy for relative rotations near 180 degrees).
    const auto s = hec::testing::make_synthetic(20, 100 + seed, Setup::eye_in_hand, 0.002, 0.005, 0.001, 0.001, 0.8);
    const auto r = calibrate(s.frames, Setup::eye_in_hand, {});
    hec_rot += rotation_error_deg(r.X, s.X);
    hec_t += translation_error(r.X, s.X);
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const Pose X = opencv_calibrate(s.frames, methods[m].second);
      cv_rot[m] += rotation_error_deg(X, s.X);
      cv_t[m] += translation_error(X, s.X);
    }
  }
  const double best_rot = *std::min_element(cv_rot.begin(), cv_rot.end());
  const double best_t = *std::min_element(cv_t.begin(), cv_t.end());
  for (std::size_t m = 0; m < methods.size(); ++m)
    MESSAGE(methods[m].first, ": sum of rotation errors ", cv_rot[m], " deg, translation ", cv_t[m], " m");
  MESSAGE("hec: ", hec_rot, " deg, ", hec_t, " m");
  CHECK(hec_rot <= best_rot);
  CHECK(hec_t <= best_t);
}

TEST_CASE("noise-free data: hec and OpenCV agree on the truth") {
  const auto s = hec::testing::make_synthetic(10, 7, Setup::eye_in_hand, 0, 0, 0, 0, 0.8);
  const auto r = calibrate(s.frames, Setup::eye_in_hand, {});
  const Pose park = opencv_calibrate(s.frames, cv::CALIB_HAND_EYE_PARK);
  CHECK(rotation_error_deg(r.X, s.X) < 1e-6);
  CHECK(rotation_error_deg(park, s.X) < 1e-4);
  CHECK(translation_error(park, r.X) < 1e-5);
}

TEST_CASE(
    "clean endoscope sessions with the camera's depth noise 4x its lateral noise: hec at most the best OpenCV "
    "method in rotation and translation" *
    doctest::test_suite("study")) {
  // 55 frames, no spikes; PnP's depth the least certain (hec.refine's camera_translation_whitening).
  // RMS over 120 seeds the test suite has not used elsewhere (hec's gain in rotation is a few per
  // cent: fewer seeds would leave it to their draw).
  const auto methods = opencv_methods();
  std::vector<double> cv_rot(methods.size(), 0), cv_t(methods.size(), 0);
  double hec_rot = 0, hec_t = 0;
  for (std::uint64_t seed = 7001; seed <= 7120; ++seed) {
    SimulationOptions o;
    o.frames = 55;
    o.seed = seed;
    o.camera_depth_noise_factor = 4;
    const auto s = simulate(o);
    const auto r = calibrate(s.frames, s.setup, hec::testing::mm_options());
    hec_rot += std::pow(rotation_error_deg(r.X, s.truth_X()), 2);
    hec_t += std::pow(translation_error(r.X, s.truth_X()), 2);
    for (std::size_t m = 0; m < methods.size(); ++m) {
      const Pose X = opencv_calibrate(s.frames, methods[m].second);
      cv_rot[m] += std::pow(rotation_error_deg(X, s.truth_X()), 2);
      cv_t[m] += std::pow(translation_error(X, s.truth_X()), 2);
    }
  }
  const double best_rot = *std::min_element(cv_rot.begin(), cv_rot.end());
  const double best_t = *std::min_element(cv_t.begin(), cv_t.end());
  MESSAGE("hec / best OpenCV (RMS): rotation ", std::sqrt(hec_rot / best_rot), ", translation ",
          std::sqrt(hec_t / best_t));
  CHECK(hec_rot <= best_rot);
  CHECK(hec_t <= best_t);
}
