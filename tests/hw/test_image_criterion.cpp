// The image criterion (hec.image) against the pose criterion (hec.calibrate's joint refinement
// on PnP poses) on the same simulated corners: PnP by OpenCV as `hec detect` does it, an
// endoscope camera with strong distortion, with and without noise on the robot's poses; the
// error of X against the truth, RMS over 20 seeds.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>
#include <vector>

#include "hw/vision/chessboard.hpp"
#include "support/image_scene.hpp"
#include "support/synthetic.hpp"

using namespace hec;
using hec::testing::ImageScene;
using hec::testing::make_scene;
using hec::testing::rotation_error_deg;
using hec::testing::translation_error;

namespace {

hw::Intrinsics intrinsics_of(const CameraModel& c) {
  hw::Intrinsics in;
  in.width = 640;
  in.height = 480;
  in.K = cv::Matx33d(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  in.distortion.assign(c.distortion.begin(), c.distortion.end());
  return in;
}

struct Errors {
  double pose_rot = 0, pose_trans = 0, image_rot = 0, image_trans = 0;
  /// The image criterion's error of X over the covariance it reports, squared, per axis (the
  /// Mahalanobis length over 3): rotation and translation.
  double image_rot_ratio_sq = 0, image_trans_ratio_sq = 0;
  RobotAccuracy estimated;  ///< the robot's accuracy as estimate_robot_accuracy finds it
};

struct SceneSession {
  std::vector<Observation> frames;
  ImageCriterion criterion;
};

/// Scene `s` as a session with intrinsics `cam` would give it: the frames' camera poses solved by
/// PnP with `cam`; the image criterion's inputs.
SceneSession session_of(const ImageScene& s, const CameraModel& cam) {
  SceneSession out;
  std::vector<cv::Point3f> object;
  for (const auto& p : s.points) object.emplace_back(float(p.x()), float(p.y()), float(p.z()));
  std::vector<Observation>& frames = out.frames;
  ImageCriterion& ic = out.criterion;
  ic.target_points.assign(s.points.begin(), s.points.end());
  ic.fx = cam.fx, ic.fy = cam.fy, ic.cx = cam.cx, ic.cy = cam.cy;
  ic.distortion = cam.distortion;
  ic.rational_distortion = cam.rational;
  for (const auto& f : s.frames) {
    std::vector<cv::Point2f> corners;
    auto& image_points = ic.corners.emplace_back();
    for (const auto& c : f.corners) {
      corners.emplace_back(float(c.x()), float(c.y()));
      image_points.push_back({c.x(), c.y()});
    }
    const hw::TargetPose p = hw::solve_planar_pose(object, corners, intrinsics_of(cam), cv::SOLVEPNP_ITERATIVE);
    REQUIRE(p.camera_T_target);
    frames.push_back({f.index, f.base_T_hand, Pose::from_matrix(*p.camera_T_target)});
  }
  return out;
}

/// How the hand poses are treated: as exact, with the robot's true accuracy as the corrections'
/// prior, or with the accuracy estimated from the corners.
enum class Corrections { none, known, estimated };

Errors compare(unsigned seed, double robot_rotation_rad, double robot_translation, Corrections corrections) {
  const auto s = make_scene(20, seed, Setup::eye_in_hand, 0.3, robot_rotation_rad, robot_translation);
  const SceneSession session = session_of(s, s.camera);
  const std::vector<Observation>& frames = session.frames;
  ImageCriterion ic = session.criterion;
  const CalibrationResult pose = calibrate(frames, s.setup, hec::testing::mm_options());
  const RobotAccuracy estimated = estimate_robot_accuracy(pose.X, pose.Y, s.frames, s.points, s.camera, s.setup);
  if (corrections == Corrections::known) ic.robot_accuracy = PoseAccuracy{robot_rotation_rad / deg, robot_translation};
  if (corrections == Corrections::none) ic.robot_accuracy = PoseAccuracy{0, 0};
  CalibrationOptions o = hec::testing::mm_options();
  o.image = ic;
  const CalibrationResult image = calibrate(frames, s.setup, o);
  REQUIRE_MESSAGE(image.image, image.image_fallback);
  REQUIRE(image.X_covariance);
  // X = exp(e) X_true: e = (log of the rotation error, translation error), X's parent frame.
  const Eigen::Vector3d er = (image.X.q * s.X.q.conjugate()).to_rotation_vector(), et = image.X.t - s.X.t;
  const Eigen::Matrix<double, 6, 6>& C = *image.X_covariance;
  return {rotation_error_deg(pose.X, s.X),
          translation_error(pose.X, s.X),
          rotation_error_deg(image.X, s.X),
          translation_error(image.X, s.X),
          er.dot(C.topLeftCorner<3, 3>().inverse() * er) / 3,
          et.dot(C.bottomRightCorner<3, 3>().inverse() * et) / 3,
          estimated};
}

/// The image criterion on scene `s` as a session with intrinsics `cam` would give it: the frames'
/// camera poses solved by PnP with `cam`, the robot's accuracy estimated from the corners.
/// The image criterion on scene `s` with intrinsics `cam`, the robot's accuracy estimated.
CalibrationResult image_fit(const ImageScene& s, const CameraModel& cam, bool refine_intrinsics) {
  const SceneSession session = session_of(s, cam);
  CalibrationOptions o = hec::testing::mm_options();
  o.image = session.criterion;
  o.image->refine_intrinsics = refine_intrinsics;
  const CalibrationResult r = calibrate(session.frames, s.setup, o);
  REQUIRE_MESSAGE(r.image, r.image_fallback);
  REQUIRE(r.uncertainty);
  return r;
}

}  // namespace

TEST_CASE("the image criterion's camera is OpenCV's projectPoints, with 5 coefficients and the rational model's 8") {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const CameraModel& c : {hec::testing::endoscope_camera(), hec::testing::rational_camera()}) {
    const hw::Intrinsics in = intrinsics_of(c);
    std::vector<cv::Point3d> points;
    for (int k = 0; k < 500; ++k) points.emplace_back(80 * u(rng), 60 * u(rng), 100 + 20 * u(rng));
    std::vector<cv::Point2d> opencv;
    cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), in.K, in.distortion, opencv);
    double worst = 0;
    for (std::size_t k = 0; k < points.size(); ++k) {
      const Eigen::Vector2d uv = c.project({points[k].x, points[k].y, points[k].z});
      worst = std::max(worst, std::hypot(uv.x() - opencv[k].x, uv.y() - opencv[k].y));
    }
    CAPTURE(c.rational);
    CHECK(worst < 1e-9);
  }
}

TEST_CASE(
    "a wide-angle lens with the rational model: PnP, the image criterion and --refine-intrinsics take its 8 "
    "coefficients") {
  const ImageScene s = make_scene(20, 7, Setup::eye_in_hand, 0.3, 0, 0, /*off_centre=*/60, /*square=*/20,
                                  hec::testing::rational_camera());
  CameraModel start = s.camera;
  start.fx *= 1.02;
  for (double& k : start.distortion) k *= 0.9;
  const CalibrationResult fixed = image_fit(s, s.camera, false), refined = image_fit(s, start, true);
  REQUIRE(refined.image->intrinsics);
  REQUIRE(refined.image->intrinsics_sigma);
  CHECK(refined.image->intrinsics->size() == 12);
  CHECK(refined.image->intrinsics_sigma->size() == 12);
  const CameraModel got = CameraModel::from_parameters(Eigen::Map<const Eigen::VectorXd>(
      refined.image->intrinsics->data(), Eigen::Index(refined.image->intrinsics->size())));
  MESSAGE("true lens: X off by " << rotation_error_deg(fixed.X, s.X) << " deg / " << translation_error(fixed.X, s.X)
                                 << " mm, " << fixed.image->rms_px
                                 << " px; refined from 2 % / 10 % off: " << rotation_error_deg(refined.X, s.X)
                                 << " deg / " << translation_error(refined.X, s.X) << " mm, " << refined.image->rms_px
                                 << " px, fx " << got.fx << " (truth " << s.camera.fx << ")");
  CHECK(got.rational);
  CHECK(std::abs(got.fx - s.camera.fx) < 3 * (*refined.image->intrinsics_sigma)[0] + 0.05);
  for (const CalibrationResult* r : {&fixed, &refined}) {
    CHECK(r->image->rms_px < 0.5);
    CHECK(rotation_error_deg(r->X, s.X) < 0.15);
    CHECK(translation_error(r->X, s.X) < 0.3);
  }
}

TEST_CASE(
    "--refine-intrinsics from intrinsics 2 % off: the robot's accuracy as with the true ones, X's sigma honest, "
    "its error near the true intrinsics' (RMS over 20 seeds)" *
    doctest::test_suite("study")) {
  // Views spread over the image (the camera up to 20 mm beside an 8 mm board), so that the frames
  // pin down the principal point and the distortion; the robot 0.02 deg / 0.1 mm per frame.
  const double robot_rotation = 0.02 * deg, robot_translation = 0.1;
  std::vector<double> err_true[2], err_refined[2], sigma_refined[2], accuracy_true[2], accuracy_refined[2];
  for (unsigned seed = 301; seed <= 320; ++seed) {
    const ImageScene s = make_scene(20, seed, Setup::eye_in_hand, 0.3, robot_rotation, robot_translation,
                                    /*off_centre=*/20, /*square=*/8);
    CameraModel wrong = s.camera;
    wrong.fx *= 1.02;
    wrong.fy *= 1.02;
    wrong.distortion[0] += 0.02;
    const CalibrationResult truth_fit = image_fit(s, s.camera, false), refined = image_fit(s, wrong, true);
    REQUIRE(refined.image->intrinsics);
    err_true[0].push_back(rotation_error_deg(truth_fit.X, s.X));
    err_true[1].push_back(translation_error(truth_fit.X, s.X));
    err_refined[0].push_back(rotation_error_deg(refined.X, s.X));
    err_refined[1].push_back(translation_error(refined.X, s.X));
    sigma_refined[0].push_back(refined.uncertainty->rotation_deg);
    sigma_refined[1].push_back(refined.uncertainty->translation);
    accuracy_true[0].push_back(truth_fit.image->robot_accuracy.rotation_deg);
    accuracy_true[1].push_back(truth_fit.image->robot_accuracy.translation);
    accuracy_refined[0].push_back(refined.image->robot_accuracy.rotation_deg);
    accuracy_refined[1].push_back(refined.image->robot_accuracy.translation);
  }
  const auto rms = [](const std::vector<double>& v) {
    double sq = 0;
    for (const double x : v) sq += x * x;
    return std::sqrt(sq / double(v.size()));
  };
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  const std::string names[] = {"rotation [deg]", "translation [mm]"};
  for (int k = 0; k < 2; ++k) {
    const double z = rms(err_refined[k]) / rms(sigma_refined[k]), ratio = rms(err_refined[k]) / rms(err_true[k]),
                 acc_true = median(accuracy_true[k]), acc_refined = median(accuracy_refined[k]);
    MESSAGE(names[k] << ": RMS error " << rms(err_true[k]) << " with the true intrinsics, " << rms(err_refined[k])
                     << " refined from wrong ones (" << ratio << "x), refined RMS error / RMS sigma " << z
                     << "; the robot's accuracy estimated (median) " << acc_true << " with the true intrinsics, "
                     << acc_refined << " refined");
    // The intrinsics' error is not taken for the robot's (estimated from the wrong intrinsics, it
    // was 4-10x the robot's true accuracy).
    const double robot = k == 0 ? robot_rotation / deg : robot_translation;
    CHECK(acc_refined < 2.5 * robot);
    CHECK(acc_refined > 0.4 * robot);
    // X's sigma carries what the intrinsics leave open, no more.
    CHECK(z > 0.7);
    CHECK(z < 1.4);
    // Nine more unknowns cost accuracy (the principal point trades with X's rotation), but not much.
    CHECK(ratio < (k == 0 ? 2.5 : 2.0));
  }
}

TEST_CASE("the image criterion's error of X is at most 0.8x the pose criterion's (RMS over 20 seeds)" *
          doctest::test_suite("study")) {
  // Without noise on the robot's poses; and with it (0.02 deg, 0.1 mm per frame) when every
  // frame's hand pose gets a correction with the robot's accuracy as its prior. Taking noisy
  // hand poses as exact is worse than the pose criterion: printed, not required.
  struct Case {
    double rot, trans;
    Corrections corrections;
    bool required;
  };
  const std::string names[] = {"none", "known accuracy", "estimated accuracy"};
  for (const Case& c :
       {Case{0, 0, Corrections::none, true}, Case{0, 0, Corrections::estimated, true},
        Case{0.02 * deg, 0.1, Corrections::known, true}, Case{0.02 * deg, 0.1, Corrections::estimated, true},
        Case{0.02 * deg, 0.1, Corrections::none, false}}) {
    double pr = 0, pt = 0, ir = 0, it = 0, zr = 0, zt = 0;
    std::vector<double> est_r, est_t;
    for (unsigned seed = 1; seed <= 20; ++seed) {
      const Errors e = compare(seed, c.rot, c.trans, c.corrections);
      zr += e.image_rot_ratio_sq;
      zt += e.image_trans_ratio_sq;
      est_r.push_back(e.estimated.rotation_sigma / deg);
      est_t.push_back(e.estimated.translation_sigma);
      pr += e.pose_rot * e.pose_rot;
      pt += e.pose_trans * e.pose_trans;
      ir += e.image_rot * e.image_rot;
      it += e.image_trans * e.image_trans;
    }
    pr = std::sqrt(pr / 20), pt = std::sqrt(pt / 20), ir = std::sqrt(ir / 20), it = std::sqrt(it / 20);
    std::sort(est_r.begin(), est_r.end());
    std::sort(est_t.begin(), est_t.end());
    MESSAGE("robot noise " << c.rot / deg << " deg / " << c.trans << " mm (estimated: median " << est_r[10] << " deg / "
                           << est_t[10] << " mm), hand corrections: " << names[int(c.corrections)]
                           << ": pose criterion " << pr << " deg / " << pt << " mm, image criterion " << ir << " deg / "
                           << it << " mm (ratios " << ir / pr << ", " << it / pt
                           << "); RMS of the error over its reported sigma: rotation " << std::sqrt(zr / 20)
                           << ", translation " << std::sqrt(zt / 20));
    if (c.required) {
      CHECK(ir <= 0.8 * pr);
      CHECK(it <= 0.8 * pt);
      // The reported uncertainty means what it says (as the pose criterion's accuracy test asks).
      for (const double z : {zr, zt}) {
        CHECK(std::sqrt(z / 20) > 0.5);
        CHECK(std::sqrt(z / 20) < 1.5);
      }
    }
    // The estimated accuracy: near the truth with robot noise, near zero without. (A 0.02-degree
    // rotation of the hand moves the camera far less than the corners can show: its estimate
    // leans low, 0.009 deg, and still gives the required accuracy above.)
    if (c.rot > 0) {
      CHECK(est_r[10] > 0.2 * c.rot / deg);
      CHECK(est_r[10] < 2.0 * c.rot / deg);
      CHECK(est_t[10] > 0.5 * c.trans);
      CHECK(est_t[10] < 2.0 * c.trans);
    } else {
      CHECK(est_r[10] < 0.005);
      CHECK(est_t[10] < 0.03);
    }
  }
}

TEST_CASE("--criterion auto predicts new frames as well as the better of the two criteria (RMS over 20 seeds)" *
          doctest::test_suite("study")) {
  // 20 frames to calibrate on, 10 new ones to predict (their corners from their hand poses). With
  // the robot 0.02 deg / 0.1 mm per frame the two criteria predict new frames about equally well;
  // with intrinsics 2 % off and --refine-intrinsics the image criterion far better.
  for (const bool wrong_intrinsics : {false, true}) {
    double sq[3] = {0, 0, 0};  // pose, image, auto: squared RMS corner error of the new frames
    int image_chosen = 0;
    for (unsigned seed = 401; seed <= 420; ++seed) {
      ImageScene s = make_scene(30, seed, Setup::eye_in_hand, 0.3, 0.02 * deg, 0.1, /*off_centre=*/20, /*square=*/8);
      CameraModel cam = s.camera;
      if (wrong_intrinsics) {
        cam.fx *= 1.02;
        cam.fy *= 1.02;
        cam.distortion[0] += 0.02;
      }
      const SceneSession all = session_of(s, cam);
      SceneSession train = all;
      train.frames.resize(20);
      train.criterion.corners.resize(20);
      train.criterion.refine_intrinsics = wrong_intrinsics;
      CalibrationOptions pose_options = hec::testing::mm_options(), image_options = pose_options;
      image_options.image = train.criterion;
      const auto choice = choose_criterion_by_held_out_frames(train.frames, s.setup, image_options);
      REQUIRE(choice);
      CHECK(choice->frames == 20);
      CHECK(choice->folds == 10);
      const CalibrationResult fits[2] = {calibrate(train.frames, s.setup, pose_options),
                                         calibrate(train.frames, s.setup, image_options)};
      REQUIRE(fits[1].image);
      image_chosen += choice->image;
      for (int c = 0; c < 3; ++c) {
        const CalibrationResult& r = fits[c == 2 ? int(choice->image) : c];
        CameraModel used = cam;  // the prediction's intrinsics: as the session has them, or refined
        if (r.image && r.image->intrinsics)
          used = CameraModel::from_parameters(Eigen::Map<const Eigen::VectorXd>(
              r.image->intrinsics->data(), Eigen::Index(r.image->intrinsics->size())));
        for (std::size_t i = 20; i < 30; ++i) {
          std::vector<Eigen::Vector2d> res;
          image_residuals(r.X, r.Y, s.frames[i].base_T_hand, s.frames[i].corners, s.points, used, s.setup, res,
                          nullptr);
          double frame_sq = 0;
          for (const auto& e : res) frame_sq += e.squaredNorm();
          sq[c] += frame_sq / double(res.size()) / 200;  // 20 seeds x 10 frames
        }
      }
    }
    const double pose_px = std::sqrt(sq[0]), image_px = std::sqrt(sq[1]), auto_px = std::sqrt(sq[2]);
    MESSAGE(std::string(wrong_intrinsics ? "intrinsics 2 % off, refined" : "true intrinsics")
            << ": new frames predicted to " << pose_px << " px (pose), " << image_px << " px (image), " << auto_px
            << " px (auto; image chosen in " << image_chosen << " of 20)");
    CHECK(auto_px <= 1.02 * std::min(pose_px, image_px));
    if (wrong_intrinsics) CHECK(image_chosen == 20);
  }
}
