#include "hw/vision/chessboard.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <fmt/core.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

import hec.session; // hec::target_points: the one definition of the point order

namespace hec::hw {

std::vector<cv::Point3f> as_cv_points(const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point3f> pts;
  for (const auto& p : points)
    pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  return pts;
}

std::vector<cv::Point3f> chessboard_points(const ChessboardSpec& spec) {
  return as_cv_points(target_points(chessboard_target(spec.cols, spec.rows, spec.square)));
}

std::vector<cv::Point2f> flipped_corners(const std::vector<cv::Point2f>& corners) {
  return {corners.rbegin(), corners.rend()};
}

cv::Mat gray8(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  else
    gray = image;
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U);
  return gray;
}

CornerDetection detect_chessboard(const cv::Mat& image, const ChessboardSpec& spec) {
  CornerDetection out;
  if (image.empty()) {
    out.reason = "empty image";
    return out;
  }
  if (spec.cols < 2 || spec.rows < 2) {
    out.reason = fmt::format("chessboard of {} x {} inner corners is too small", spec.cols, spec.rows);
    return out;
  }
  const cv::Mat gray = gray8(image);
  const cv::Size pattern(spec.cols, spec.rows);
  std::vector<cv::Point2f> corners;
  // findChessboardCorners + cornerSubPix: on the real ViSP images its corners give OpenCV's own
  // hand-eye solvers 0.02 deg / 0.1 mm from the documented result (tests/hw). The sector-based
  // detector was less accurate there and takes seconds on images without a board.
  bool ok = cv::findChessboardCorners(
      gray, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (ok) {
    cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  }
  if (!ok || corners.size() != static_cast<std::size_t>(spec.cols * spec.rows)) {
    out.reason = fmt::format("no {} x {} chessboard found", spec.cols, spec.rows);
    return out;
  }
  // Canonical order: the first row runs towards +x in the image (ties: towards +y).
  const cv::Point2f d = corners[static_cast<std::size_t>(spec.cols - 1)] - corners[0];
  if (d.x < 0 || (d.x == 0 && d.y < 0)) corners = flipped_corners(corners);
  out.corners = std::move(corners);
  return out;
}

Eigen::Matrix4d flip_target_frame(const Eigen::Matrix4d& camera_T_target, const ChessboardSpec& spec) {
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  F(0, 0) = -1;
  F(1, 1) = -1;
  F(0, 3) = (spec.cols - 1) * spec.square;
  F(1, 3) = (spec.rows - 1) * spec.square;
  return camera_T_target * F;
}

TargetPose solve_target_pose(const std::vector<cv::Point2f>& corners, const ChessboardSpec& spec,
                             const Intrinsics& intrinsics) {
  const auto obj = chessboard_points(spec);
  if (corners.size() != obj.size()) {
    TargetPose out;
    out.reason = fmt::format("{} corners for a board of {}", corners.size(), obj.size());
    return out;
  }
  return solve_planar_pose(obj, corners, intrinsics, cv::SOLVEPNP_ITERATIVE);
}

TargetPose solve_planar_pose(const std::vector<cv::Point3f>& obj, const std::vector<cv::Point2f>& corners,
                             const Intrinsics& intrinsics, int pnp_method) {
  TargetPose out;
  const cv::Mat K(intrinsics.K);
  const cv::Mat dist = intrinsics.distortion.empty() ? cv::Mat() : cv::Mat(intrinsics.distortion, true);
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(obj, corners, K, dist, rvec, tvec, false, pnp_method)) {
    out.reason = "PnP failed";
    return out;
  }
  cv::solvePnPRefineLM(obj, corners, K, dist, rvec, tvec);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(obj, rvec, tvec, K, dist, proj);
  double sum = 0;
  for (std::size_t i = 0; i < proj.size(); ++i) {
    const cv::Point2f e = proj[i] - corners[i];
    sum += static_cast<double>(e.x * e.x + e.y * e.y);
  }
  out.reprojection_rms_px = std::sqrt(sum / static_cast<double>(proj.size()));
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T(r, c) = R.at<double>(r, c);
    T(r, 3) = tvec.at<double>(r);
  }
  if (!T.allFinite() || T(2, 3) <= 0) {
    out.reason = "PnP gave a pose behind the camera";
    return out;
  }
  out.camera_T_target = T;
  return out;
}

double calibrate_intrinsics(const std::vector<std::vector<cv::Point2f>>& corner_sets, const ChessboardSpec& spec,
                            cv::Size image_size, Intrinsics& out) {
  return calibrate_intrinsics(std::vector<std::vector<cv::Point3f>>(corner_sets.size(), chessboard_points(spec)),
                              corner_sets, image_size, out);
}

double calibrate_intrinsics(const std::vector<std::vector<cv::Point3f>>& object_sets,
                            const std::vector<std::vector<cv::Point2f>>& image_sets, cv::Size image_size,
                            Intrinsics& out) {
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  const double rms = cv::calibrateCamera(object_sets, image_sets, image_size, K, dist, rvecs, tvecs, 0,
                                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  out.width = image_size.width;
  out.height = image_size.height;
  out.K = cv::Matx33d(K);
  out.distortion.assign(dist.begin<double>(), dist.end<double>());
  return rms;
}

/// Whether the points span a plane rather than a line: the smaller spread over the larger
/// above 1 % (a row of corners alone leaves the board's tilt about it open).
bool points_span_plane(const std::vector<cv::Point3f>& p) {
  double mx = 0, my = 0;
  for (const auto& q : p) mx += q.x, my += q.y;
  mx /= double(p.size());
  my /= double(p.size());
  double sxx = 0, syy = 0, sxy = 0;
  for (const auto& q : p) {
    sxx += (q.x - mx) * (q.x - mx);
    syy += (q.y - my) * (q.y - my);
    sxy += (q.x - mx) * (q.y - my);
  }
  const double tr = sxx + syy, det = sxx * syy - sxy * sxy;
  const double disc = std::sqrt(std::max(0.0, tr * tr / 4 - det));
  const double lo = tr / 2 - disc, hi = tr / 2 + disc;
  return hi > 0 && lo / hi > 1e-4;
}

namespace {
double angle_of(const Eigen::Matrix4d& T) {
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  return Eigen::AngleAxisd(R).angle();
}
Eigen::Matrix4d inv(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d Rt = T.topLeftCorner<3, 3>().transpose();
  I.topLeftCorner<3, 3>() = Rt;
  I.topRightCorner<3, 1>() = -(Rt * T.topRightCorner<3, 1>());
  return I;
}
}  // namespace

std::vector<std::size_t> orient_by_motion(std::vector<std::optional<Eigen::Matrix4d>>& camera_T_target,
                                          const std::vector<Eigen::Matrix4d>& base_T_hand, bool eye_in_hand,
                                          const ChessboardSpec& spec) {
  std::vector<std::size_t> flipped;
  const std::size_t n = std::min(camera_T_target.size(), base_T_hand.size());
  std::size_t ref = n;
  for (std::size_t i = 0; i < n; ++i) {
    if (camera_T_target[i]) {
      ref = i;
      break;
    }
  }
  if (ref == n) return flipped;
  const Eigen::Matrix4d& C0 = *camera_T_target[ref];
  const auto camera_angle = [&](const Eigen::Matrix4d& Ck) {
    // eye-in-hand: A = camera_0_T_camera_k = C0 Ck^-1; eye-to-hand: target motion C0^-1 Ck.
    return angle_of(eye_in_hand ? Eigen::Matrix4d(C0 * inv(Ck)) : Eigen::Matrix4d(inv(C0) * Ck));
  };
  for (std::size_t k = 0; k < n; ++k) {
    if (k == ref || !camera_T_target[k]) continue;
    const double robot = angle_of(inv(base_T_hand[ref]) * base_T_hand[k]);
    const Eigen::Matrix4d alt = flip_target_frame(*camera_T_target[k], spec);
    const double keep = std::abs(camera_angle(*camera_T_target[k]) - robot);
    const double flip = std::abs(camera_angle(alt) - robot);
    // Only override the image-based order on clear evidence (noise is far below 10 degrees).
    if (flip + 0.17 < keep) {
      camera_T_target[k] = alt;
      flipped.push_back(k);
    }
  }
  return flipped;
}

}  // namespace hec::hw
