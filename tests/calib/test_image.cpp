// The image criterion (hec.image): analytic Jacobians against finite differences, and the
// refinement on simulated corners against the truth, with its uncertainty.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <vector>

#include "support/image_scene.hpp"
#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::endoscope_camera;
using hec::testing::ImageScene;
using hec::testing::make_scene;
using hec::testing::rational_camera;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

TEST_CASE("the projection's Jacobian matches central differences, distortion included (5 and 8 coefficients)") {
  for (const CameraModel& c : {endoscope_camera(), rational_camera()}) {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d p(40 * u(rng), 30 * u(rng), 100 + 30 * u(rng));
      const auto [uv, J] = c.project_with_jacobian(p);
      CHECK((uv - c.project(p)).norm() == 0);
      for (int j = 0; j < 3; ++j) {
        const double h = 1e-4;
        Eigen::Vector3d a = p, b = p;
        a[j] += h;
        b[j] -= h;
        const Eigen::Vector2d numeric = (c.project(a) - c.project(b)) / (2 * h);
        CHECK((J.col(j) - numeric).norm() < 1e-6 * (1 + numeric.norm()));
      }
    }
  }
}

TEST_CASE("the projection's Jacobian by the 9 intrinsics (12 with the rational model) matches central differences") {
  for (const CameraModel& c : {endoscope_camera(), rational_camera()}) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    REQUIRE(c.parameters().size() == (c.rational ? 12 : 9));
    for (int k = 0; k < 200; ++k) {
      const Eigen::Vector3d p(40 * u(rng), 30 * u(rng), 100 + 30 * u(rng));
      const CameraModel::ParametersJacobian J = c.intrinsics_jacobian(p);
      REQUIRE(J.cols() == c.parameters().size());
      for (Eigen::Index j = 0; j < J.cols(); ++j) {
        const double h = j < 4 ? 1e-3 : 1e-6;  // pixels; distortion coefficients
        CameraModel::Parameters a = c.parameters(), b = a;
        a[j] += h;
        b[j] -= h;
        const Eigen::Vector2d numeric =
            (CameraModel::from_parameters(a).project(p) - CameraModel::from_parameters(b).project(p)) / (2 * h);
        CAPTURE(j);
        CHECK((J.col(j) - numeric).norm() < 1e-5 * (1 + numeric.norm()));
      }
    }
    CHECK(CameraModel::from_parameters(c.parameters()).parameters() == c.parameters());
  }
}

TEST_CASE("the residuals' Jacobians by X, Y and the hand pose match central differences, both setups") {
  for (const Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    const ImageScene s = make_scene(4, 11, setup, 0.3);
    for (const auto& f : s.frames) {
      std::vector<Eigen::Vector2d> r, ra, rb;
      std::vector<Eigen::Matrix<double, 2, 12>> J;
      std::vector<Eigen::Matrix<double, 2, 6>> Jh;
      image_residuals(s.X, s.Y, f, s.points, s.camera, setup, r, &J, &Jh);
      // By the hand pose, perturbed on the left in the base frame.
      for (int j = 0; j < 6; ++j) {
        const double h = j < 3 ? 1e-7 : 1e-5;
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        d[j] = h;
        ImageObservation fa = f, fb = f;
        fa.base_T_hand = perturb_left(f.base_T_hand, d);
        fb.base_T_hand = perturb_left(f.base_T_hand, -d);
        image_residuals(s.X, s.Y, fa, s.points, s.camera, setup, ra, nullptr);
        image_residuals(s.X, s.Y, fb, s.points, s.camera, setup, rb, nullptr);
        for (std::size_t k = 0; k < r.size(); ++k) {
          const Eigen::Vector2d numeric = (ra[k] - rb[k]) / (2 * h);
          CAPTURE(j);
          CHECK((Jh[k].col(j) - numeric).norm() < 1e-4 * (1 + numeric.norm()));
        }
      }
      for (int j = 0; j < 12; ++j) {
        const double h = j % 6 < 3 ? 1e-7 : 1e-5;  // radians, millimetres
        Eigen::Matrix<double, 12, 1> d = Eigen::Matrix<double, 12, 1>::Zero();
        d[j] = h;
        image_residuals(perturb_left(s.X, d.head<6>()), perturb_left(s.Y, d.tail<6>()), f, s.points, s.camera, setup,
                        ra, nullptr);
        d[j] = -h;
        image_residuals(perturb_left(s.X, d.head<6>()), perturb_left(s.Y, d.tail<6>()), f, s.points, s.camera, setup,
                        rb, nullptr);
        for (std::size_t k = 0; k < r.size(); ++k) {
          const Eigen::Vector2d numeric = (ra[k] - rb[k]) / (2 * h);
          CAPTURE(j);
          CHECK((J[k].col(j) - numeric).norm() < 1e-4 * (1 + numeric.norm()));
        }
      }
    }
  }
}

TEST_CASE("refinement on simulated corners: near the truth, its sigma matching the error over seeds") {
  for (const Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    double sum_sq = 0;
    int n = 0;
    for (unsigned seed = 1; seed <= 20; ++seed) {
      const ImageScene s = make_scene(15, seed, setup, 0.3);
      // Start 1 degree and 5 mm off.
      Eigen::Matrix<double, 6, 1> dx, dy;
      dx << 0.012, -0.01, 0.008, 3, -4, 2;
      dy << -0.01, 0.012, 0.005, -5, 3, 4;
      const auto r = refine_image(perturb_left(s.X, dx), perturb_left(s.Y, dy), s.frames, s.points, s.camera, setup);
      CAPTURE(seed);
      CHECK(rotation_error_deg(r.X, s.X) < 0.2);
      CHECK(translation_error(r.X, s.X) < 1.0);
      CHECK(r.rms_px == doctest::Approx(0.3 * std::sqrt(2.0)).epsilon(0.15));  // 2D error of 0.3 px per axis
      CHECK(r.corners == 15 * 54);
      REQUIRE(r.X_covariance);
      // Error of X's translation in units of its reported sigma, per axis.
      const Eigen::Vector3d e = r.X.t - s.X.t;
      const Eigen::Matrix3d C = r.X_covariance->bottomRightCorner<3, 3>();
      sum_sq += e.dot(C.inverse() * e) / 3;
      ++n;
    }
    const double rms = std::sqrt(sum_sq / n);
    MESSAGE(to_string(setup) << ": RMS of the translation error over its reported sigma, 20 seeds: " << rms);
    CHECK(rms > 0.6);
    CHECK(rms < 1.5);
  }
}

TEST_CASE("outlying corners are down-weighted by the Huber loss") {
  ImageScene s = make_scene(15, 3, Setup::eye_in_hand, 0.3);
  const auto clean = refine_image(s.X, s.Y, s.frames, s.points, s.camera, s.setup);
  // Five corners of one frame 40 pixels off (a misdetection).
  for (int k = 0; k < 5; ++k) s.frames[2].corners[std::size_t(k)] += Eigen::Vector2d(40, -25);
  const auto spoiled = refine_image(s.X, s.Y, s.frames, s.points, s.camera, s.setup);
  CHECK(rotation_error_deg(spoiled.X, clean.X) < 0.05);
  CHECK(translation_error(spoiled.X, clean.X) < 0.3);
  CHECK(spoiled.frame_rms_px[2] > 5 * spoiled.frame_rms_px[1]);
}

TEST_CASE("refine_intrinsics recovers perturbed intrinsics, within their reported sigma, both setups") {
  for (const Setup setup : {Setup::eye_in_hand, Setup::eye_to_hand}) {
    double camera_sq = 0, x_sq = 0, worst_focal = 0;
    int n = 0;
    for (unsigned seed = 1; seed <= 10; ++seed) {
      const ImageScene s = make_scene(20, seed, setup, 0.3);
      // Start 3 % off in the focal lengths, 8 px in the principal point, the distortion 20 % off.
      CameraModel start = s.camera;
      start.fx *= 1.03;
      start.fy *= 0.97;
      start.cx += 8;
      start.cy -= 6;
      for (double& k : start.distortion) k *= 0.8;
      ImageRefinementOptions o;
      o.refine_intrinsics = true;
      const auto fixed = refine_image(s.X, s.Y, s.frames, s.points, start, setup);
      const auto r = refine_image(s.X, s.Y, s.frames, s.points, start, setup, o);
      CAPTURE(seed);
      CHECK(r.rms_px == doctest::Approx(0.3 * std::sqrt(2.0)).epsilon(0.15));
      CHECK(fixed.rms_px > 3 * r.rms_px);  // the wrong intrinsics held fixed do not fit
      REQUIRE(r.camera_covariance);
      REQUIRE(r.X_covariance);
      // The intrinsics and X, each in units of its reported covariance (chi-square per component).
      const Eigen::VectorXd e = r.camera.parameters() - s.camera.parameters();
      camera_sq += e.dot(r.camera_covariance->inverse() * e) / 9;
      Eigen::Matrix<double, 6, 1> ex;  // r.X = perturb_left(s.X, ex)
      ex << (r.X.q * s.X.q.conjugate()).canonical().to_rotation_vector(), r.X.t - s.X.t;
      x_sq += ex.dot(r.X_covariance->inverse() * ex) / 6;
      worst_focal = std::max({worst_focal, std::abs(e[0]), std::abs(e[1])});
      ++n;
    }
    const double camera_rms = std::sqrt(camera_sq / n), x_rms = std::sqrt(x_sq / n);
    MESSAGE(to_string(setup) << ": intrinsics started 3 % / 8 px / 20 % off, 10 seeds: RMS error over sigma "
                             << camera_rms << " (intrinsics), " << x_rms << " (X); focal lengths within " << worst_focal
                             << " px (started 12 px off)");
    CHECK(camera_rms > 0.5);
    CHECK(camera_rms < 1.6);
    CHECK(x_rms > 0.5);
    CHECK(x_rms < 1.6);
    CHECK(worst_focal < 3.0);
  }
}

TEST_CASE(
    "the rational model: refine_intrinsics recovers a wide-angle lens (12 intrinsics) where 5 coefficients "
    "cannot; focal lengths, principal point and X within their sigma") {
  // The rational model's coefficients are strongly correlated (a ridge along which numerator and
  // denominator trade): what the corners determine is the lens's mapping, so that is compared
  // with the truth's, at the corners' true camera-frame points, together with the linear
  // parameters' and X's errors over their reported covariance.
  double pinhole_sq = 0, x_sq = 0, fit_sq = 0, fit5_sq = 0, lens_sq = 0, lens5_sq = 0;
  std::size_t corners = 0;
  int n = 0;
  for (unsigned seed = 1; seed <= 10; ++seed) {
    // A 180 x 120 mm board up to 60 mm beside the axis at 80-120 mm: corners out to 60 degrees.
    const ImageScene s =
        make_scene(20, seed, Setup::eye_in_hand, 0.3, 0, 0, /*off_centre=*/60, /*square=*/20, rational_camera());
    CameraModel start = s.camera;  // 3 % off in the focal lengths, 8 px in the principal point, distortion 20 %
    start.fx *= 1.03;
    start.fy *= 0.97;
    start.cx += 8;
    start.cy -= 6;
    for (double& k : start.distortion) k *= 0.8;
    CameraModel five = start;  // OpenCV's default model, from no distortion
    five.rational = false;
    five.distortion = {};
    ImageRefinementOptions o;
    o.refine_intrinsics = true;
    const auto r = refine_image(s.X, s.Y, s.frames, s.points, start, Setup::eye_in_hand, o);
    const auto r5 = refine_image(s.X, s.Y, s.frames, s.points, five, Setup::eye_in_hand, o);
    CAPTURE(seed);
    REQUIRE(r.camera.rational);
    CHECK_FALSE(r5.camera.rational);
    REQUIRE(r.camera_covariance);
    REQUIRE(r.camera_covariance->rows() == 12);
    REQUIRE(r.X_covariance);
    const Eigen::Vector4d e = (r.camera.parameters() - s.camera.parameters()).head<4>();
    pinhole_sq += e.dot(r.camera_covariance->topLeftCorner<4, 4>().inverse() * e) / 4;
    Eigen::Matrix<double, 6, 1> ex;
    ex << (r.X.q * s.X.q.conjugate()).canonical().to_rotation_vector(), r.X.t - s.X.t;
    x_sq += ex.dot(r.X_covariance->inverse() * ex) / 6;
    fit_sq += r.rms_px * r.rms_px;
    fit5_sq += r5.rms_px * r5.rms_px;
    // The lens where the corners are: each refined camera against the true one.
    for (std::size_t i = 0; i < s.frames.size(); ++i) {
      const Pose C = s.X.inverse() * s.true_base_T_hand[i].inverse() * s.Y;
      for (const auto& P : s.points) {
        const Eigen::Vector3d pc = C.q.rotate(P) + C.t;
        lens_sq += (r.camera.project(pc) - s.camera.project(pc)).squaredNorm();
        lens5_sq += (r5.camera.project(pc) - s.camera.project(pc)).squaredNorm();
        ++corners;
      }
    }
    ++n;
  }
  const double pinhole_rms = std::sqrt(pinhole_sq / n), x_rms = std::sqrt(x_sq / n), fit = std::sqrt(fit_sq / n),
               fit5 = std::sqrt(fit5_sq / n), lens = std::sqrt(lens_sq / double(corners)),
               lens5 = std::sqrt(lens5_sq / double(corners));
  MESSAGE("wide-angle rational lens, 10 seeds, 0.3 px noise: RMS reprojection "
          << fit << " px (8 coefficients), " << fit5 << " px (5); the lens off the "
          << "truth's by " << lens << " px and " << lens5 << " px; RMS error over sigma " << pinhole_rms
          << " (fx fy cx cy), " << x_rms << " (X)");
  CHECK(fit == doctest::Approx(0.3 * std::sqrt(2.0)).epsilon(0.15));  // the corners' noise
  CHECK(fit5 > 2 * fit);
  CHECK(lens < 0.3);
  CHECK(lens5 > 3 * lens);
  CHECK(pinhole_rms > 0.5);
  CHECK(pinhole_rms < 1.6);
  CHECK(x_rms > 0.5);
  CHECK(x_rms < 1.6);
}
