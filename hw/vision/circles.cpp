#include "hw/vision/circles.hpp"

#include <fmt/core.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

import hec;

namespace hec::hw {
namespace {

/// The grid turned by a quarter turn (cols == rows) or half a turn: index (r, c) of the result
/// takes (cols - 1 - c, r) or (rows - 1 - r, cols - 1 - c) of the input. Both keep the handedness.
std::vector<cv::Point2f> turned(const std::vector<cv::Point2f>& p, int cols, int rows, bool quarter) {
  std::vector<cv::Point2f> out(p.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int from = quarter ? (cols - 1 - c) * cols + r : (rows - 1 - r) * cols + (cols - 1 - c);
      out[std::size_t(r * cols + c)] = p[std::size_t(from)];
    }
  return out;
}

/// Rows in reverse order: the mirror image of the numbering.
std::vector<cv::Point2f> mirrored(const std::vector<cv::Point2f>& p, int cols, int rows) {
  std::vector<cv::Point2f> out(p.size());
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) out[std::size_t(r * cols + c)] = p[std::size_t((rows - 1 - r) * cols + c)];
  return out;
}

}  // namespace

std::vector<cv::Point3f> circle_grid_points(const CircleGridSpec& spec) {
  // The session format's numbering (hec::target_points), as OpenCV's points.
  TargetInfo t;
  t.type = "circles";
  t.cols = spec.cols;
  t.rows = spec.rows;
  t.spacing = spec.spacing;
  t.asymmetric = spec.asymmetric;
  return as_cv_points(target_points(t));
}

CornerDetection detect_circle_grid(const cv::Mat& image, const CircleGridSpec& spec) {
  CornerDetection out;
  if (image.empty()) {
    out.reason = "empty image";
    return out;
  }
  const cv::Mat gray = gray8(image);
  std::vector<cv::Point2f> dots;
  const int flags = spec.asymmetric ? cv::CALIB_CB_ASYMMETRIC_GRID : cv::CALIB_CB_SYMMETRIC_GRID;
  if (!cv::findCirclesGrid(gray, cv::Size(spec.cols, spec.rows), dots, flags) ||
      dots.size() != std::size_t(spec.cols * spec.rows)) {
    out.reason = fmt::format("no {} x {} circle grid found", spec.cols, spec.rows);
    return out;
  }
  if (spec.asymmetric) {  // (OpenCV's order of an asymmetric grid is its own frame)
    out.corners = dots;
    return out;
  }
  // Seen from the front: a row's direction turned towards a column's is clockwise in the image
  // (x right, y down), as for circle_grid_points' z into the board.
  const cv::Point2f a = dots[1] - dots[0], b = dots[std::size_t(spec.cols)] - dots[0];
  if (a.x * b.y - a.y * b.x < 0) dots = mirrored(dots, spec.cols, spec.rows);
  if (spec.marked_origin) {
    // The larger dot among the grid's four corners: the blobs' sizes at those dots.
    const cv::Ptr<cv::SimpleBlobDetector> blobs = cv::SimpleBlobDetector::create();
    std::vector<cv::KeyPoint> keys;
    blobs->detect(gray, keys);
    const auto size_at = [&](const cv::Point2f& p) {
      double best = std::numeric_limits<double>::infinity(), size = 0;
      for (const auto& k : keys) {
        const double d = std::hypot(k.pt.x - p.x, k.pt.y - p.y);
        if (d < best) best = d, size = k.size;
      }
      return size;
    };
    const int turns = spec.cols == spec.rows ? 4 : 2;
    std::vector<std::vector<cv::Point2f>> candidates{dots};
    for (int t = 1; t < turns; ++t)
      candidates.push_back(turned(candidates.back(), spec.cols, spec.rows, spec.cols == spec.rows));
    // Each corner dot's size over its neighbour's along the row, so that the perspective, which
    // makes the near corner's dots larger, cancels.
    std::vector<double> sizes;
    for (const auto& c : candidates) sizes.push_back(size_at(c[0]) / std::max(1e-9, size_at(c[1])));
    const auto big = std::max_element(sizes.begin(), sizes.end());
    std::vector<double> others;
    for (auto it = sizes.begin(); it != sizes.end(); ++it)
      if (it != big) others.push_back(*it);
    const double other = *std::max_element(others.begin(), others.end());
    if (!(*big > 1.2 * other)) {
      out.reason = fmt::format(
          "the grid's larger origin dot is not found (corner dots {:.2f} and {:.2f} times their neighbours)", *big,
          other);
      return out;
    }
    dots = candidates[std::size_t(big - sizes.begin())];
  }
  out.corners = dots;
  return out;
}

}  // namespace hec::hw
