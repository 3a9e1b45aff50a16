// Chessboard detection + PnP on the real ViSP eye-in-hand images, checked against the data's
// documented hand-eye result: with the documented hand_T_camera, base_T_target must be the same
// in every frame (ViSP reports a mean residual of 0.456 deg / 5.41 mm).
#include <doctest/doctest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fmt/core.h>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "hw/vision/chessboard.hpp"

using namespace hec::hw;

namespace {
const std::string dir = std::string(HEC_SOURCE_DIR) + "/tests/data/visp-franka-eye-in-hand/";

Eigen::Matrix4d pose_from_tu(const double v[6]) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const Eigen::Vector3d tu(v[3], v[4], v[5]);
  T.topLeftCorner<3, 3>() =
      tu.norm() > 0 ? Eigen::AngleAxisd(tu.norm(), tu.normalized()).toRotationMatrix() : Eigen::Matrix3d::Identity();
  T.topRightCorner<3, 1>() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

Eigen::Matrix4d read_visp_pose(const std::string& path) {
  std::ifstream in(path);
  REQUIRE(in);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  const std::regex num(R"(\[\s*([-+0-9.eE]+)\s*\])");
  double v[6];
  int k = 0;
  for (auto it = std::sregex_iterator(s.begin(), s.end(), num); it != std::sregex_iterator() && k < 6; ++it) {
    v[k++] = std::stod((*it)[1].str());
  }
  REQUIRE(k == 6);
  return pose_from_tu(v);
}

Intrinsics visp_intrinsics() {
  Intrinsics in;
  in.width = 640;
  in.height = 480;
  in.K = cv::Matx33d(607.5931396484375, 0, 323.46282958984375, 0, 607.574951171875, 243.25529479980469, 0, 0, 1);
  return in;
}

double rot_deg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle() * 180 / 3.14159265358979323846;
}
}  // namespace

TEST_CASE("ViSP images: corners, PnP, and consistency with the documented hand_T_camera") {
  const ChessboardSpec spec{9, 6, 0.0236};
  const double X_tu[6] = {0.05771519632, -0.03392488515, -0.04227690244, 0.001783530191, 0.009173747947, 1.581782359};
  const Eigen::Matrix4d hand_T_camera = pose_from_tu(X_tu);
  std::vector<std::optional<Eigen::Matrix4d>> cams;
  std::vector<Eigen::Matrix4d> hands;
  for (int n = 1; n <= 8; ++n) {
    const cv::Mat img = cv::imread(dir + fmt::format("franka_image-{}.png", n), cv::IMREAD_GRAYSCALE);
    REQUIRE(!img.empty());
    const CornerDetection d = detect_chessboard(img, spec);
    REQUIRE_MESSAGE(d.found(), "image " << n << ": " << d.reason);
    CHECK(d.corners[8].x > d.corners[0].x);  // canonical order: first row towards +x
    const TargetPose p = solve_target_pose(d.corners, spec, visp_intrinsics());
    REQUIRE(p.camera_T_target);
    CHECK(p.reprojection_rms_px < 1.0);
    cams.push_back(p.camera_T_target);
    hands.push_back(read_visp_pose(dir + fmt::format("franka_pose_rPe_{}.yaml", n)));
  }
  for (std::size_t i = 1; i < cams.size(); ++i) {
    const Eigen::Matrix4d a = hands[0] * hand_T_camera * *cams[0], b = hands[i] * hand_T_camera * *cams[i];
    CHECK(rot_deg(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) > (i == 7 ? 170.0 : 0.0));
    if (i != 7) CHECK(rot_deg(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) < 2.0);
  }
  const auto flips = orient_by_motion(cams, hands, true, spec);
  // Image 8 is seen with the camera turned by more than 90 degrees about its axis: the image-based
  // order is flipped there (base_T_target off by 180 degrees) and the motion check repairs it.
  REQUIRE(flips.size() == 1);
  CHECK(flips[0] == 7);

  std::vector<Eigen::Matrix4d> base_T_target;
  for (std::size_t i = 0; i < cams.size(); ++i) base_T_target.push_back(hands[i] * hand_T_camera * *cams[i]);
  double mean_rot = 0, mean_trans = 0;
  for (std::size_t i = 1; i < base_T_target.size(); ++i) {
    mean_rot += rot_deg(base_T_target[0].topLeftCorner<3, 3>(), base_T_target[i].topLeftCorner<3, 3>());
    mean_trans += (base_T_target[0].topRightCorner<3, 1>() - base_T_target[i].topRightCorner<3, 1>()).norm();
  }
  mean_rot /= 7;
  mean_trans /= 7;
  MESSAGE("base_T_target spread: " << mean_rot << " deg, " << mean_trans * 1000 << " mm");
  CHECK(mean_rot < 1.0);
  CHECK(mean_trans < 0.010);

  // A wrongly flipped frame is repaired by the motion check.
  auto broken = cams;
  broken[3] = flip_target_frame(*broken[3], spec);
  const auto repaired = orient_by_motion(broken, hands, true, spec);
  REQUIRE(repaired.size() == 1);
  CHECK(repaired[0] == 3);
  CHECK((*broken[3] - *cams[3]).norm() < 1e-9);
}

TEST_CASE("the corner order survives a 180-degree rotation of the image") {
  const ChessboardSpec spec{9, 6, 0.0236};
  const cv::Mat img = cv::imread(dir + "franka_image-1.png", cv::IMREAD_GRAYSCALE);
  REQUIRE(!img.empty());
  cv::Mat rot;
  cv::rotate(img, rot, cv::ROTATE_180);
  const auto a = detect_chessboard(img, spec);
  const auto b = detect_chessboard(rot, spec);
  REQUIRE(a.found());
  REQUIRE(b.found());
  // Rotating the image by 180 degrees maps pixel p to (w-1, h-1) - p; with the canonical order the
  // first corner of the rotated image is the image of the *last* corner of the original.
  const cv::Point2f mapped(static_cast<float>(img.cols - 1) - a.corners.back().x,
                           static_cast<float>(img.rows - 1) - a.corners.back().y);
  CHECK(cv::norm(b.corners[0] - mapped) < 0.5);
  CHECK(b.corners[8].x > b.corners[0].x);
}

TEST_CASE("no board: a reason, not a crash") {
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  const auto d = detect_chessboard(blank, {9, 6, 1});
  CHECK_FALSE(d.found());
  CHECK(d.reason.find("9 x 6") != std::string::npos);
  CHECK_FALSE(detect_chessboard(cv::Mat(), {9, 6, 1}).found());
}
