// The image points a session stores per frame ("corners", docs/session-format.md), checked
// against the frame's camera_T_target: the target's points, placed as the format defines them,
// projected with the session's intrinsics (OpenCV's model), land on the stored points.
#pragma once
#include <Eigen/Geometry>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <optional>
#include <string>
#include <vector>

namespace hec::testing {

/// Point k of the session's target in the target frame: chessboard row by row from the first
/// inner corner (x along a row), AprilTag corners top-left, top-right, bottom-right, bottom-left
/// about the tag centre (x right, y up); AprilGrid as Kalibr numbers its tags' corners: rows of
/// 2 tags_x corners from the bottom, tag t's bottom left at row 2 (t / tags_x), column 2 (t % tags_x);
/// circle grids' dots row by row.
inline std::vector<cv::Point3d> target_points(const nlohmann::json& target) {
  std::vector<cv::Point3d> out;
  if (target["type"] == "aprilgrid") {
    const int tx = target["tags_x"].get<int>(), ty = target["tags_y"].get<int>();
    const double tag = target["tag"].get<double>(), gap = target["spacing"].get<double>() * tag;
    out.resize(std::size_t(4 * tx * ty));
    for (int t = 0; t < tx * ty; ++t) {
      const double x = (t % tx) * (tag + gap), y = (t / tx) * (tag + gap);
      const int b = (t / tx) * 4 * tx + (t % tx) * 2;  // bottom left, bottom right, top right, top left
      out[std::size_t(b)] = {x, y, 0};
      out[std::size_t(b + 1)] = {x + tag, y, 0};
      out[std::size_t(b + 2 * tx + 1)] = {x + tag, y + tag, 0};
      out[std::size_t(b + 2 * tx)] = {x, y + tag, 0};
    }
    return out;
  }
  if (target["type"] == "circles") {
    // Dot k = (row i = k / cols, column j = k % cols): symmetric at (j, i) spacings, asymmetric
    // (OpenCV's layout) at (2 j + i % 2, i).
    const int cols = target["cols"].get<int>(), rows = target["rows"].get<int>();
    const double d = target["spacing"].get<double>();
    const bool asymmetric = target.value("asymmetric", false);
    for (int k = 0; k < cols * rows; ++k) {
      const int i = k / cols, j = k % cols;
      out.push_back({(asymmetric ? 2 * j + i % 2 : j) * d, i * d, 0});
    }
    return out;
  }
  const double s = target["square"].get<double>();
  if (target["type"] == "apriltag")
    return {{-s / 2, s / 2, 0}, {s / 2, s / 2, 0}, {s / 2, -s / 2, 0}, {-s / 2, -s / 2, 0}};
  const int cols = target["cols"].get<int>(), rows = target["rows"].get<int>();
  for (int k = 0; k < cols * rows; ++k) out.push_back({(k % cols) * s, (k / cols) * s, 0});
  return out;
}

/// RMS distance [px] between a frame's stored corners and the target's points projected through
/// its camera_T_target; empty when the frame has no pose or no corners.
inline std::optional<double> corner_reprojection_rms(const nlohmann::json& session, const nlohmann::json& frame) {
  if (!frame.contains("corners") || frame["camera_T_target"].is_null()) return std::nullopt;
  const auto& q = frame["camera_T_target"]["q"];
  const auto& t = frame["camera_T_target"]["t"];
  const Eigen::Matrix3d R =
      Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>())
          .normalized()
          .toRotationMatrix();
  cv::Mat rm, rvec;
  cv::eigen2cv(R, rm);
  cv::Rodrigues(rm, rvec);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
  const auto& K = session["camera"]["K"];
  cv::Mat Km(3, 3, CV_64F);
  for (int i = 0; i < 9; ++i) Km.at<double>(i / 3, i % 3) = K[std::size_t(i)].get<double>();
  const std::vector<double> dist = session["camera"]["distortion"].get<std::vector<double>>();
  std::vector<cv::Point3d> points = target_points(session["target"]);
  if (frame.contains("corner_ids")) {  // a partial view: corner k is target point corner_ids[k]
    std::vector<cv::Point3d> seen;
    for (const auto& id : frame["corner_ids"]) seen.push_back(points.at(id.get<std::size_t>()));
    points = seen;
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(points, rvec, tvec, Km, dist, projected);
  const auto& corners = frame["corners"];
  if (corners.size() != projected.size()) return 1e9;
  double sum = 0;
  for (std::size_t k = 0; k < projected.size(); ++k) {
    const double du = corners[k][0].get<double>() - projected[k].x, dv = corners[k][1].get<double>() - projected[k].y;
    sum += du * du + dv * dv;
  }
  return std::sqrt(sum / double(projected.size()));
}

}  // namespace hec::testing
