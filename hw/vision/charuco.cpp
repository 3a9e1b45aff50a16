#include "hw/vision/charuco.hpp"

#include <fmt/core.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "hw/vision/markers.hpp"

import hec;

namespace hec::hw {
namespace {

cv::Ptr<cv::aruco::CharucoBoard> board_of(const CharucoSpec& spec) {
  const auto dictionary = aruco_dictionary(spec.dictionary);
  if (!dictionary) return nullptr;
  return cv::aruco::CharucoBoard::create(spec.squares_x, spec.squares_y, static_cast<float>(spec.square),
                                         static_cast<float>(spec.marker), dictionary);
}

}  // namespace

cv::Mat draw_charuco(const CharucoSpec& spec, int pixels_per_square) {
  const auto board = board_of(spec);
  if (!board) return {};
  cv::Mat image;
  board->draw(cv::Size(spec.squares_x * pixels_per_square, spec.squares_y * pixels_per_square), image, 0, 1);
  return image;
}

std::vector<cv::Point3f> charuco_points(const CharucoSpec& spec) {
  // The session format's numbering (hec::target_points), as OpenCV's points.
  TargetInfo t;
  t.type = "charuco";
  t.squares_x = spec.squares_x;
  t.squares_y = spec.squares_y;
  t.square = spec.square;
  return as_cv_points(target_points(t));
}

CharucoDetection detect_charuco(const cv::Mat& image, const CharucoSpec& spec, const Intrinsics* intrinsics,
                                int min_corners) {
  CharucoDetection out;
  if (image.empty()) {
    out.reason = "empty image";
    return out;
  }
  const auto board = board_of(spec);
  if (!board) {
    out.reason = fmt::format("\"{}\" is not an OpenCV ArUco dictionary", spec.dictionary);
    return out;
  }
  const cv::Mat gray = gray8(image);
  std::vector<std::vector<cv::Point2f>> markers, rejected;
  std::vector<int> marker_ids;
  const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  cv::aruco::detectMarkers(gray, board->dictionary, markers, marker_ids, params, rejected);
  if (marker_ids.empty()) {
    out.reason = fmt::format("no {} marker of the ChArUco board found", spec.dictionary);
    return out;
  }
  cv::Mat K, dist;
  if (intrinsics) {
    K = cv::Mat(intrinsics->K);
    if (!intrinsics->distortion.empty()) dist = cv::Mat(intrinsics->distortion, true);
  }
  // Markers the first pass missed, looked for where the board says they are.
  cv::aruco::refineDetectedMarkers(gray, board, markers, marker_ids, rejected, K, dist);
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(markers, marker_ids, gray, board, corners, ids, K, dist, 2);
  // OpenCV 4.5.4 to 4.12 shift the refined corners by half a pixel in x and y after their
  // cornerSubPix (opencv/opencv#25539, fixed by #28380): refined again here, in the image
  // coordinates cornerSubPix works in (pixel centres at integers), with a window that stays
  // clear of the markers' corners, as OpenCV sizes it.
  for (std::size_t k = 0; k < corners.size(); ++k) {
    double nearest = 1e9;
    for (const auto& m : markers)
      for (const auto& c : m) nearest = std::min(nearest, double(cv::norm(c - corners[k])));
    const int half = std::clamp(static_cast<int>(0.5 * nearest), 2, 5);
    std::vector<cv::Point2f> one{corners[k]};
    cv::cornerSubPix(gray, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-3));
    if (cv::norm(one[0] - corners[k]) < 2) corners[k] = one[0];  // (a saddle that far off is not this corner)
  }
  if (static_cast<int>(ids.size()) < min_corners) {
    out.reason = fmt::format("{} ChArUco corners found ({} markers), at least {} are needed", ids.size(),
                             marker_ids.size(), min_corners);
    return out;
  }
  const auto all = charuco_points(spec);
  std::vector<cv::Point3f> seen;
  for (const int id : ids) seen.push_back(all[std::size_t(id)]);
  if (!points_span_plane(seen)) {
    out.reason = fmt::format("the {} ChArUco corners found lie on one line", ids.size());
    return out;
  }
  // In the order of the corner numbers (the session's corner_ids need not be, but are then easy
  // to read).
  std::vector<std::size_t> order(ids.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ids[a] < ids[b]; });
  for (const std::size_t k : order) {
    out.ids.push_back(ids[k]);
    out.corners.push_back(corners[k]);
  }
  return out;
}

TargetPose solve_charuco_pose(const CharucoDetection& d, const CharucoSpec& spec, const Intrinsics& intrinsics) {
  return solve_partial_view_pose(d, charuco_points(spec), intrinsics);
}

TargetPose solve_partial_view_pose(const CharucoDetection& d, const std::vector<cv::Point3f>& all,
                                   const Intrinsics& intrinsics) {
  std::vector<cv::Point3f> obj;
  for (const int id : d.ids) obj.push_back(all[std::size_t(id)]);
  if (obj.size() < 4) {
    TargetPose out;
    out.reason = fmt::format("{} corners, at least 4 are needed for a pose", obj.size());
    return out;
  }
  return solve_planar_pose(obj, d.corners, intrinsics, cv::SOLVEPNP_ITERATIVE);
}

}  // namespace hec::hw
