#include "hw/vision/aprilgrid.hpp"

#include <fmt/core.h>
#include <opencv2/aruco.hpp>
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

/// The mean side [px] of a tag's four corners.
double mean_side(const std::vector<cv::Point2f>& q) {
  return 0.25 * (cv::norm(q[0] - q[1]) + cv::norm(q[1] - q[2]) + cv::norm(q[2] - q[3]) + cv::norm(q[3] - q[0]));
}

/// The half-width [px] of the window that refines a tag's corners: within 1.2 bits of the tag's
/// black border (2 bits wide) and 0.6 of the corner square's side, 2 to 10 pixels.
int saddle_window(const std::vector<cv::Point2f>& q, const AprilGridSpec& spec) {
  const double side = mean_side(q);
  return std::clamp(static_cast<int>(std::min(1.2 * side / aprilgrid_tag_bits(spec), 0.6 * spec.spacing * side)), 2,
                    10);
}

/// The grid's tags in an 8-bit grey image, each with its four corners (clockwise from the top
/// left of its code). Kalibr's corner squares touch every tag at its corners, so that a tag and
/// its squares often threshold into one dark region: OpenCV's aruco detector (the tags' border of
/// 2 bits) runs at several adaptive-threshold offsets, the darker ones parting the squares from
/// the tags, and keeps each tag from the first offset that finds it (on EuRoC's real grids, 20 of
/// 36 tags at OpenCV's default offset alone, all 36 over these four). Each corner, a saddle
/// between the tag and its corner square, is then refined in the image itself as a chessboard's
/// (cornerSubPix, with a window inside the tag's border and the corner square).
void find_grid_tags(const cv::Mat& gray, const AprilGridSpec& spec, const cv::Ptr<cv::aruco::Dictionary>& dict,
                    std::vector<std::vector<cv::Point2f>>& markers, std::vector<int>& ids) {
  markers.clear();
  ids.clear();
  std::vector<bool> have(std::size_t(spec.tags_x * spec.tags_y), false);
  for (const double offset : {45.0, 30.0, 15.0, 7.0}) {
    const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
    params->markerBorderBits = 2;
    params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_CONTOUR;  // (the sides fitted as lines)
    params->perspectiveRemoveIgnoredMarginPerCell = 0.25;
    params->adaptiveThreshConstant = offset;
    std::vector<std::vector<cv::Point2f>> found;
    std::vector<int> found_ids;
    cv::aruco::detectMarkers(gray, dict, found, found_ids, params);
    for (std::size_t m = 0; m < found_ids.size(); ++m) {
      const int id = found_ids[m];
      // (An id outside the grid, or seen twice in one image, is kept as found: the caller drops it.)
      if (id >= 0 && std::size_t(id) < have.size()) {
        if (have[std::size_t(id)]) continue;
        if (std::count(found_ids.begin(), found_ids.end(), id) == 1) have[std::size_t(id)] = true;
      }
      markers.push_back(found[m]);
      ids.push_back(id);
    }
  }
  for (auto& q : markers) {
    const int half = saddle_window(q, spec);
    cv::cornerSubPix(gray, q, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.01));
  }
}

}  // namespace

std::vector<cv::Point3f> aprilgrid_points(const AprilGridSpec& spec) {
  TargetInfo t;
  t.type = "aprilgrid";
  t.tags_x = spec.tags_x;
  t.tags_y = spec.tags_y;
  t.square = spec.tag;
  t.tag_spacing = spec.spacing;
  return as_cv_points(target_points(t));
}

int aprilgrid_tag_bits(const AprilGridSpec& spec) {
  // The code's bits across (6, 5 or 4) and Kalibr's black border of 2 bits on either side.
  return (spec.family == "tag16h5" ? 4 : spec.family == "tag25h9" ? 5 : 6) + 2 * 2;
}

cv::Mat draw_aprilgrid(const AprilGridSpec& spec, int pixels_per_tag) {
  const auto dict = aruco_dictionary(spec.family);
  if (!dict) return {};
  const int P = pixels_per_tag, G = static_cast<int>(std::lround(spec.spacing * P));
  const int W = spec.tags_x * P + (spec.tags_x - 1) * G, H = spec.tags_y * P + (spec.tags_y - 1) * G;
  // The grid with a border of one gap, which the outer corner squares fill in part.
  cv::Mat image(H + 2 * G, W + 2 * G, CV_8U, cv::Scalar(255));
  for (int t = 0; t < spec.tags_x * spec.tags_y; ++t) {
    const int c = t % spec.tags_x, r = t / spec.tags_x;  // r counts from the bottom
    cv::Mat tag;
    cv::aruco::drawMarker(dict, t, P, tag, 2);  // Kalibr's border of 2 bits
    cv::rotate(tag, tag, cv::ROTATE_180);       // Kalibr prints each code turned by 180 degrees
    const int x = G + c * (P + G), y = G + H - r * (P + G) - P;
    tag.copyTo(image(cv::Rect(x, y, P, P)));
    // Kalibr's black squares of the gap's side at the tag's four corners, touching them
    // diagonally: every tag corner becomes a saddle, as a chessboard's.
    for (const auto& [dx, dy] : {std::pair{-G, -G}, std::pair{P, -G}, std::pair{P, P}, std::pair{-G, P}})
      image(cv::Rect(x + dx, y + dy, G, G)).setTo(cv::Scalar(0));
  }
  return image;
}

CharucoDetection detect_aprilgrid(const cv::Mat& image, const AprilGridSpec& spec, const Intrinsics* intrinsics,
                                  int min_corners) {
  CharucoDetection out;
  if (image.empty()) {
    out.reason = "empty image";
    return out;
  }
  const auto dict = aruco_dictionary(spec.family);
  if (!dict) {
    out.reason = fmt::format("\"{}\" is not an AprilTag family hec detects", spec.family);
    return out;
  }
  cv::Mat gray = gray8(image);
  const bool undistort =
      intrinsics && !intrinsics->distortion.empty() &&
      std::any_of(intrinsics->distortion.begin(), intrinsics->distortion.end(), [](double k) { return k != 0; });
  // With intrinsics: the same camera without its distortion, at the same focal lengths, on a
  // canvas a quarter larger each way, so that a barrel-distorted image's edges stay in it; what
  // lies outside the image taken is a grey that makes no edges.
  cv::Matx33d straight_K = intrinsics ? intrinsics->K : cv::Matx33d::eye();
  if (undistort) {
    const int pad_x = gray.cols / 4, pad_y = gray.rows / 4;
    straight_K(0, 2) += pad_x;
    straight_K(1, 2) += pad_y;
    cv::Mat map_x, map_y, straight;
    cv::initUndistortRectifyMap(cv::Mat(intrinsics->K), cv::Mat(intrinsics->distortion, true), cv::Mat(),
                                cv::Mat(straight_K), cv::Size(gray.cols + 2 * pad_x, gray.rows + 2 * pad_y), CV_32FC1,
                                map_x, map_y);
    cv::remap(gray, straight, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(128));
    gray = straight;
  }
  std::vector<std::vector<cv::Point2f>> markers;
  std::vector<int> marker_ids;
  find_grid_tags(gray, spec, dict, markers, marker_ids);
  const int tags = spec.tags_x * spec.tags_y, per_row = 2 * spec.tags_x;
  std::vector<int> seen_count(std::size_t(tags), 0);
  for (const int id : marker_ids)
    if (id >= 0 && id < tags) ++seen_count[std::size_t(id)];
  // A tag whose white surround (a quarter of its side) reaches past the image it was found in has
  // corners the saddle refinement cannot fit: left out.
  std::vector<bool> clear(markers.size());
  for (std::size_t m = 0; m < markers.size(); ++m) {
    const auto& q = markers[m];
    const double margin = std::max(2.0, 0.25 * mean_side(q));
    clear[m] = std::all_of(q.begin(), q.end(), [&](const cv::Point2f& c) {
      return c.x >= margin && c.y >= margin && c.x <= gray.cols - 1 - margin && c.y <= gray.rows - 1 - margin;
    });
  }
  if (undistort) {
    // Back into the image as taken: each corner's ray through the undistorted camera, projected
    // with the distortion.
    std::vector<cv::Point3d> rays;
    const cv::Matx33d& K = straight_K;
    for (const auto& m : markers)
      for (const auto& p : m) rays.emplace_back((p.x - K(0, 2)) / K(0, 0), (p.y - K(1, 2)) / K(1, 1), 1.0);
    std::vector<cv::Point2d> pixels;
    if (!rays.empty())
      cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), intrinsics->K, intrinsics->distortion, pixels);
    for (std::size_t m = 0, k = 0; m < markers.size(); ++m)
      for (auto& c : markers[m]) c = cv::Point2f(static_cast<float>(pixels[k].x), static_cast<float>(pixels[k].y)), ++k;
  }
  std::vector<std::pair<int, cv::Point2f>> found;
  int tags_found = 0;
  for (std::size_t m = 0; m < marker_ids.size(); ++m) {
    const int id = marker_ids[m];
    if (id < 0 || id >= tags || seen_count[std::size_t(id)] != 1) continue;  // not this grid's, or seen twice
    if (!clear[m]) continue;
    // ... and so is one whose corners' refinement windows are not all in the image taken.
    const auto& q = markers[m];
    const double edge = saddle_window(q, spec) + 1;
    const bool inside = std::all_of(q.begin(), q.end(), [&](const cv::Point2f& c) {
      return c.x >= edge && c.y >= edge && c.x <= image.cols - 1 - edge && c.y <= image.rows - 1 - edge;
    });
    if (!inside) continue;
    ++tags_found;
    // OpenCV's corners run clockwise from the top left of the tag's code; Kalibr prints each code
    // turned by 180 degrees, so they are the printed tag's bottom right, bottom left, top left and
    // top right. Kalibr's of tag t are its bottom left b, b + 1, and above them b + 2 tags_x,
    // b + 2 tags_x + 1.
    const int b = (id / spec.tags_x) * 2 * per_row + (id % spec.tags_x) * 2;
    const int number[4] = {b + 1, b, b + per_row, b + per_row + 1};
    for (int k = 0; k < 4; ++k) found.emplace_back(number[k], q[std::size_t(k)]);
  }
  if (static_cast<int>(found.size()) < min_corners) {
    out.reason = marker_ids.empty() ? fmt::format("no {} tag of the AprilGrid found", spec.family)
                                    : fmt::format("{} AprilGrid corners found ({} of its tags), at least {} are needed",
                                                  found.size(), tags_found, min_corners);
    return out;
  }
  std::sort(found.begin(), found.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  const auto all = aprilgrid_points(spec);
  std::vector<cv::Point3f> seen;
  for (const auto& [id, pixel] : found) seen.push_back(all[std::size_t(id)]);
  if (!points_span_plane(seen)) {
    out.reason = fmt::format("the {} AprilGrid corners found lie on one line", found.size());
    return out;
  }
  for (const auto& [id, pixel] : found) {
    out.ids.push_back(id);
    out.corners.push_back(pixel);
  }
  return out;
}

TargetPose solve_aprilgrid_pose(const CharucoDetection& d, const AprilGridSpec& spec, const Intrinsics& intrinsics) {
  return solve_partial_view_pose(d, aprilgrid_points(spec), intrinsics);
}

}  // namespace hec::hw
