// The synthetic camera against its own ground truth: detection + PnP on rendered pixels recover
// the pose that was rendered, and calibrateCamera recovers the intrinsics and distortion.
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <random>
#include <utility>
#include <vector>

#include "hw/camera/synthetic_camera.hpp"
#include "hw/vision/apriltag.hpp"
#include "hw/vision/charuco.hpp"
#include "hw/vision/chessboard.hpp"
#include "hw/vision/circles.hpp"

using namespace hec::hw;

namespace {
Eigen::Matrix4d pose(double rx, double ry, double rz, double x, double y, double z) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() =
      (Eigen::AngleAxisd(rz, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(ry, Eigen::Vector3d::UnitY()) *
       Eigen::AngleAxisd(rx, Eigen::Vector3d::UnitX()))
          .toRotationMatrix();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(x, y, z);
  return T;
}
/// RMS and largest distance [px] of a partial view's corners from the truth's projection of the
/// target points their numbers name, seen from camera_T_target T.
std::pair<double, double> corner_errors(const CharucoDetection& d, const std::vector<cv::Point3f>& points,
                                        const Eigen::Matrix4d& T, const Intrinsics& intrinsics) {
  double worst = 0, sum = 0;
  for (std::size_t j = 0; j < d.ids.size(); ++j) {
    const cv::Point3f& P = points[std::size_t(d.ids[j])];
    const Eigen::Vector4d pc = T * Eigen::Vector4d(P.x, P.y, P.z, 1);
    std::vector<cv::Point2d> uv;
    cv::projectPoints(std::vector<cv::Point3d>{{pc.x(), pc.y(), pc.z()}}, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                      intrinsics.K, intrinsics.distortion, uv);
    const double e = std::hypot(uv[0].x - d.corners[j].x, uv[0].y - d.corners[j].y);
    worst = std::max(worst, e);
    sum += e * e;
  }
  return {std::sqrt(sum / double(d.ids.size())), worst};
}
/// An estimated lens against the true one: focal lengths within 1 %, the principal point within
/// 3 px, k1 within 0.03.
void check_lens_near(const Intrinsics& est, const Intrinsics& truth) {
  CHECK(est.K(0, 0) == doctest::Approx(truth.K(0, 0)).epsilon(0.01));
  CHECK(est.K(1, 1) == doctest::Approx(truth.K(1, 1)).epsilon(0.01));
  CHECK(std::abs(est.K(0, 2) - truth.K(0, 2)) < 3);
  CHECK(std::abs(est.K(1, 2) - truth.K(1, 2)) < 3);
  CHECK(std::abs(est.distortion[0] - truth.distortion[0]) < 0.03);
}
double rot_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return Eigen::AngleAxisd(Eigen::Matrix3d(a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>())).angle() *
         57.29577951308232;
}
}  // namespace

TEST_CASE("rendered board: detection + PnP recover the rendered pose") {
  const ChessboardSpec spec{9, 6, 10.0};  // mm
  SyntheticCamera cam(default_sim_intrinsics(), spec);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> a(-0.35, 0.35);
  int found = 0;
  for (int k = 0; k < 6; ++k) {
    // Board centre roughly on the optical axis, 110-150 mm away.
    const Eigen::Matrix4d T0 = pose(a(rng), a(rng), a(rng) * 2, 0, 0, 130 + 20 * a(rng));
    Eigen::Matrix4d T = T0;
    T.topRightCorner<3, 1>() -= T0.topLeftCorner<3, 3>() * Eigen::Vector3d(40, 25, 0);
    const cv::Mat img = cam.render(T);
    const auto d = detect_chessboard(img, spec);
    REQUIRE_MESSAGE(d.found(), "pose " << k << ": " << d.reason);
    ++found;
    const TargetPose p = solve_target_pose(d.corners, spec, cam.intrinsics());
    REQUIRE(p.camera_T_target);
    Eigen::Matrix4d got = *p.camera_T_target;
    if (rot_deg(got, T) > 90) got = flip_target_frame(got, spec);  // image rule vs. a > 90 deg roll
    CHECK(rot_deg(got, T) < 0.15);
    CHECK((got - T).topRightCorner<3, 1>().norm() < 0.5);  // mm at ~130 mm
    CHECK(p.reprojection_rms_px < 0.3);
  }
  CHECK(found == 6);
}

TEST_CASE("rendered ChArUco board, whole and larger than the view: its corners found by number, the pose recovered") {
  const CharucoSpec spec{7, 5, 30.0, 22.0, "DICT_5X5_100"};  // mm
  SyntheticCamera cam(default_sim_intrinsics(), charuco_texture(spec));
  const Eigen::Vector3d centre(0.5 * spec.squares_x * spec.square, 0.5 * spec.squares_y * spec.square, 0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> a(-0.35, 0.35);
  int partial = 0;
  for (int k = 0; k < 8; ++k) {
    // Whole boards about 200 mm away; then boards 70 mm away, their centre off the optical axis,
    // so that part of the board is outside the image.
    const bool close = k >= 4;
    const Eigen::Matrix4d T0 = pose(a(rng), a(rng), a(rng) * 2, close ? 40 * a(rng) : 0, close ? 30 * a(rng) : 0,
                                    close ? 75 : 260 + 20 * a(rng));
    Eigen::Matrix4d T = T0;
    T.topRightCorner<3, 1>() -= T0.topLeftCorner<3, 3>() * centre;
    const cv::Mat img = cam.render(T);
    const CharucoDetection d = detect_charuco(img, spec, &cam.intrinsics());
    CAPTURE(k);
    REQUIRE_MESSAGE(d.found(), d.reason);
    const std::size_t all = std::size_t((spec.squares_x - 1) * (spec.squares_y - 1));
    if (close) {
      CHECK(d.ids.size() < all);  // the board is larger than the view
      partial += d.ids.size() < all ? 1 : 0;
    } else {
      CHECK(d.ids.size() == all);
    }
    // Each corner where its number says: the truth's projection of that target point.
    const auto [rms, worst] = corner_errors(d, charuco_points(spec), T, cam.intrinsics());
    MESSAGE("frame " << k << ": " << d.ids.size() << " corners, RMS " << rms << " px, worst " << worst << " px");
    // (OpenCV 4.6's interpolation alone leaves every corner (0.5, 0.5) px off: 0.7 px RMS.)
    CHECK(rms < 0.25);
    CHECK(worst < 0.5);
    const TargetPose p = solve_charuco_pose(d, spec, cam.intrinsics());
    REQUIRE(p.camera_T_target);
    CHECK(rot_deg(*p.camera_T_target, T) < 0.3);  // never flipped: the markers fix the frame
    CHECK((*p.camera_T_target - T).topRightCorner<3, 1>().norm() < 1.0);
  }
  CHECK(partial == 4);
}

TEST_CASE(
    "rendered AprilGrid, whole and larger than the view: its tags' corners found by Kalibr's numbers, the pose "
    "recovered") {
  const AprilGridSpec spec{6, 5, 24.0, 0.3, "tag36h11"};  // mm
  SyntheticCamera cam(default_sim_intrinsics(), aprilgrid_texture(spec));
  const double pitch = (1 + spec.spacing) * spec.tag;
  const Eigen::Vector3d centre(0.5 * ((spec.tags_x - 1) * pitch + spec.tag),
                               0.5 * ((spec.tags_y - 1) * pitch + spec.tag), 0);
  // Kalibr's numbering, independently: tag 7 (column 1, row 1 from the bottom) has its bottom
  // left corner at row 2, column 2 of the corners, number 2 * 12 + 2, at (pitch, pitch).
  const std::vector<cv::Point3f> points = aprilgrid_points(spec);
  REQUIRE(points.size() == 120);
  CHECK(points[26].x == doctest::Approx(pitch));
  CHECK(points[26].y == doctest::Approx(pitch));
  CHECK(points[39].x == doctest::Approx(pitch + spec.tag));  // its top right: row 3, column 3
  CHECK(points[39].y == doctest::Approx(pitch + spec.tag));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> a(-0.35, 0.35);
  int partial = 0;
  for (int k = 0; k < 8; ++k) {
    // Whole grids about 190 mm away; then grids 60 mm away, their centre off the optical axis.
    const bool close = k >= 4;
    // Kalibr's target frame has z out of the printed grid: seen from the front, turned by 180
    // degrees about x.
    const Eigen::Matrix4d T0 = pose(a(rng), a(rng), a(rng) * 2, close ? 40 * a(rng) : 0, close ? 30 * a(rng) : 0,
                                    close ? 60 : 190 + 20 * a(rng)) *
                               pose(3.14159265358979, 0, 0, 0, 0, 0);
    Eigen::Matrix4d T = T0;
    T.topRightCorner<3, 1>() -= T0.topLeftCorner<3, 3>() * centre;
    const cv::Mat img = cam.render(T);
    const CharucoDetection d = detect_aprilgrid(img, spec, &cam.intrinsics());
    CAPTURE(k);
    REQUIRE_MESSAGE(d.found(), d.reason);
    if (close) {
      CHECK(d.ids.size() < points.size());
      partial += d.ids.size() < points.size() ? 1 : 0;
    } else {
      CHECK(d.ids.size() >= points.size() - 20);  // (tags of 4 px per bit: a few may be missed)
    }
    const auto [rms, worst] = corner_errors(d, points, T, cam.intrinsics());
    MESSAGE("frame " << k << ": " << d.ids.size() << " corners, RMS " << rms << " px, worst " << worst << " px");
    // (Kalibr's corner squares make every corner a saddle: 0.05-0.14 px RMS, at most 0.32 px for
    // tags of 3 px per bit seen at a slant.)
    CHECK(rms < 0.25);
    CHECK(worst < 0.6);
    const TargetPose p = solve_aprilgrid_pose(d, spec, cam.intrinsics());
    REQUIRE(p.camera_T_target);
    CHECK(rot_deg(*p.camera_T_target, T) < 0.3);  // never flipped: the tags' ids fix the frame
    CHECK((*p.camera_T_target - T).topRightCorner<3, 1>().norm() < 1.0);
  }
  CHECK(partial == 4);
  // A grid with ids the image does not show: nothing of it found, and why.
  const AprilGridSpec other{6, 5, 24.0, 0.3, "tag25h9"};
  const CharucoDetection none =
      detect_aprilgrid(cam.render(pose(0, 0, 0, 0, 0, 190) * pose(3.14159265358979, 0, 0, 0, 0, 0)), other, nullptr);
  CHECK_FALSE(none.found());
  CHECK(none.reason.find("no tag25h9 tag of the AprilGrid found") != std::string::npos);
}

TEST_CASE("rendered circle grids: dots found in their order, the marked origin first, the pose recovered") {
  for (const CircleGridSpec spec :
       {CircleGridSpec{10, 10, 12.0, false, true}, CircleGridSpec{4, 11, 10.0, true, false}}) {
    CAPTURE(spec.asymmetric);
    SyntheticCamera cam(default_sim_intrinsics(), circle_grid_texture(spec));
    const std::vector<cv::Point3f> points = circle_grid_points(spec);
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : points) centre += Eigen::Vector3d(p.x, p.y, p.z) / double(points.size());
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> a(-0.35, 0.35);
    for (int k = 0; k < 6; ++k) {
      const Eigen::Matrix4d T0 = pose(a(rng), a(rng), a(rng) * 2, 15 * a(rng), 15 * a(rng), 170 + 30 * a(rng));
      Eigen::Matrix4d T = T0;
      T.topRightCorner<3, 1>() -= T0.topLeftCorner<3, 3>() * centre;
      const CornerDetection d = detect_circle_grid(cam.render(T), spec);
      CAPTURE(k);
      REQUIRE_MESSAGE(d.found(), d.reason);
      REQUIRE(d.corners.size() == points.size());
      CharucoDetection numbered;
      for (std::size_t j = 0; j < points.size(); ++j) numbered.ids.push_back(static_cast<int>(j));
      numbered.corners = d.corners;
      const auto [rms, worst] = corner_errors(numbered, points, T, cam.intrinsics());
      MESSAGE("frame " << k << ": " << d.corners.size() << " dots, RMS " << rms << " px, worst " << worst << " px");
      CHECK(rms < 0.3);  // (a dot's centre seen at a slant is not the centre of its image: a few 0.1 px)
      CHECK(worst < 0.6);
      const TargetPose p = solve_planar_pose(points, d.corners, cam.intrinsics(), cv::SOLVEPNP_ITERATIVE);
      REQUIRE(p.camera_T_target);
      CHECK(rot_deg(*p.camera_T_target, T) < 0.5);  // never turned: the marked dot or the layout fixes the frame
      CHECK((*p.camera_T_target - T).topRightCorner<3, 1>().norm() < 1.0);
    }
  }
}

TEST_CASE("rendered single AprilTag: its corners where the tag's are, no half-pixel offset, the pose recovered") {
  // One tag of 36h11 (id 0) as the AprilTag library prints it (a black border of one bit), 80
  // px across, its centre at the target frame's origin, y up the tag.
  const AprilTagSpec tag{24.0, 0};
  BoardTexture texture;
  cv::aruco::drawMarker(cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11), 0, 80, texture.image, 1);
  texture.unit_per_pixel = tag.size / 80;
  texture.x0 = texture.y0 = -tag.size / 2;
  texture.margin = tag.size / 2;
  texture.y_up = true;
  SyntheticCamera cam(default_sim_intrinsics(), texture);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> a(-0.35, 0.35);
  const std::vector<cv::Point3f> points = apriltag_points(tag);
  Eigen::Vector2d mean_offset = Eigen::Vector2d::Zero();
  double sum_sq = 0;
  int corners = 0;
  for (int k = 0; k < 8; ++k) {
    // Seen from the front (the tag's z towards the camera), 90-130 mm away, a little off-axis.
    const Eigen::Matrix4d camera_T_tag = pose(a(rng), a(rng), a(rng) * 2, 20 * a(rng), 20 * a(rng), 110 + 40 * a(rng)) *
                                         pose(3.14159265358979, 0, 0, 0, 0, 0);
    const CornerDetection d = detect_apriltag(cam.render(camera_T_tag), tag);
    CAPTURE(k);
    REQUIRE_MESSAGE(d.found(), d.reason);
    REQUIRE(d.corners.size() == 4);
    CharucoDetection as_partial;
    as_partial.ids = {0, 1, 2, 3};
    as_partial.corners = d.corners;
    const auto [rms, worst] = corner_errors(as_partial, points, camera_T_tag, cam.intrinsics());
    CHECK(worst < 0.6);
    sum_sq += rms * rms * 4;
    for (int j = 0; j < 4; ++j) {
      const cv::Point3f& P = points[std::size_t(j)];
      const Eigen::Vector4d pc = camera_T_tag * Eigen::Vector4d(P.x, P.y, P.z, 1);
      std::vector<cv::Point2d> uv;
      cv::projectPoints(std::vector<cv::Point3d>{{pc.x(), pc.y(), pc.z()}}, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                        cam.intrinsics().K, cam.intrinsics().distortion, uv);
      mean_offset += Eigen::Vector2d(d.corners[std::size_t(j)].x - uv[0].x, d.corners[std::size_t(j)].y - uv[0].y);
      ++corners;
    }
    const TargetPose p = solve_apriltag_pose(d.corners, tag, cam.intrinsics());
    REQUIRE(p.camera_T_target);
    CHECK(rot_deg(*p.camera_T_target, camera_T_tag) < 2.0);  // (four corners: the tilt is poorly fixed)
    CHECK((*p.camera_T_target - camera_T_tag).topRightCorner<3, 1>().norm() < 2.0);
  }
  mean_offset /= corners;
  const double rms = std::sqrt(sum_sq / corners);
  MESSAGE("single tag: corners " << rms << " px RMS, mean offset (" << mean_offset.x() << ", " << mean_offset.y()
                                 << ") px");
  // A systematic offset (the AprilTag library's pixel centres at half-integers) would show here.
  CHECK(mean_offset.norm() < 0.15);
  CHECK(rms < 0.3);
}

TEST_CASE("calibrateCamera on rendered boards recovers intrinsics and distortion" * doctest::test_suite("study")) {
  const ChessboardSpec spec{9, 6, 10.0};
  const Intrinsics truth = default_sim_intrinsics();
  SyntheticCamera cam(truth, spec, RenderOptions{}, 5);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> a(-0.5, 0.5);
  std::vector<std::vector<cv::Point2f>> sets;
  for (int k = 0; k < 12; ++k) {
    const Eigen::Matrix4d R0 = pose(a(rng), a(rng), a(rng), 0, 0, 0);
    Eigen::Matrix4d T = R0;
    T.topRightCorner<3, 1>() = Eigen::Vector3d(60 * a(rng), 40 * a(rng), 120 + 40 * a(rng)) -
                               R0.topLeftCorner<3, 3>() * Eigen::Vector3d(40, 25, 0);
    const auto d = detect_chessboard(cam.render(T), spec);
    if (d.found()) sets.push_back(d.corners);
  }
  REQUIRE(sets.size() >= 8);
  Intrinsics est;
  const double rms = calibrate_intrinsics(sets, spec, {640, 480}, est);
  CHECK(rms < 0.3);
  check_lens_near(est, truth);
}

TEST_CASE("calibrateCamera from coded boards seen only in part recovers intrinsics and distortion" *
          doctest::test_suite("study")) {
  // Boards larger than the view, every image a partial view, corners found as `hec detect` finds
  // them without intrinsics (then again with the first estimate), each image's corners with the
  // board points their numbers name.
  const Intrinsics truth = default_sim_intrinsics();
  const CharucoSpec board{12, 9, 20.0, 15.0, "DICT_5X5_250"};  // 240 x 180 mm
  const AprilGridSpec grid{7, 6, 24.0, 0.3, "tag36h11"};       // 212 x 181 mm
  for (const bool coded_grid : {false, true}) {
    CAPTURE(coded_grid);
    SyntheticCamera cam(truth, coded_grid ? aprilgrid_texture(grid) : charuco_texture(board), RenderOptions{}, 9);
    const std::vector<cv::Point3f> points = coded_grid ? aprilgrid_points(grid) : charuco_points(board);
    const Eigen::Vector3d centre = coded_grid ? Eigen::Vector3d(106, 90, 0) : Eigen::Vector3d(120, 90, 0);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> a(-0.5, 0.5);
    std::vector<cv::Mat> images;
    for (int k = 0; k < 14; ++k) {
      // 110-150 mm away: the 640 x 480 view spans about half the board.
      const Eigen::Matrix4d R0 = pose(0.9 * a(rng), 0.9 * a(rng), 2 * a(rng), 0, 0, 0) *
                                 (coded_grid ? pose(3.14159265358979, 0, 0, 0, 0, 0) : Eigen::Matrix4d::Identity());
      Eigen::Matrix4d T = R0;
      T.topRightCorner<3, 1>() =
          Eigen::Vector3d(50 * a(rng), 40 * a(rng), 130 + 40 * a(rng)) - R0.topLeftCorner<3, 3>() * centre;
      images.push_back(cam.render(T));
    }
    const auto calibrate = [&](const Intrinsics* lens, Intrinsics& out, int& partial) {
      std::vector<std::vector<cv::Point3f>> object_sets;
      std::vector<std::vector<cv::Point2f>> image_sets;
      partial = 0;
      for (const cv::Mat& img : images) {
        const CharucoDetection d = coded_grid ? detect_aprilgrid(img, grid, lens) : detect_charuco(img, board, lens);
        if (!d.found()) continue;
        partial += d.ids.size() < points.size() ? 1 : 0;
        std::vector<cv::Point3f> seen;
        for (const int id : d.ids) seen.push_back(points[std::size_t(id)]);
        object_sets.push_back(seen);
        image_sets.push_back(d.corners);
      }
      REQUIRE(image_sets.size() >= 10);
      return calibrate_intrinsics(object_sets, image_sets, {640, 480}, out);
    };
    Intrinsics first, est;
    int partial = 0;
    calibrate(nullptr, first, partial);
    const double rms = calibrate(&first, est, partial);
    MESSAGE(std::string(coded_grid ? "AprilGrid" : "ChArUco")
            << ": " << partial << " partial views; fx " << est.K(0, 0) << " fy " << est.K(1, 1) << " cx " << est.K(0, 2)
            << " cy " << est.K(1, 2) << " k1 " << est.distortion[0] << ", rms " << rms << " px");
    CHECK(partial >= 10);
    CHECK(rms < 0.4);
    check_lens_near(est, truth);
  }
}
