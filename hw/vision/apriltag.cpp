#include "hw/vision/apriltag.hpp"

#include <fmt/core.h>
#include <opencv2/calib3d.hpp>

#include "hw/vision/markers.hpp"

namespace hec::hw {

std::vector<cv::Point3f> apriltag_points(const AprilTagSpec& spec) {
  const auto h = static_cast<float>(spec.size / 2);
  return {{-h, h, 0.0f}, {h, h, 0.0f}, {h, -h, 0.0f}, {-h, -h, 0.0f}};
}

CornerDetection detect_apriltag(const cv::Mat& image, const AprilTagSpec& spec) {
  CornerDetection out;
  if (image.empty()) {
    out.reason = "empty image";
    return out;
  }
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  detect_apriltag_markers(gray8(image), aruco_dictionary("tag36h11"), corners, ids);
  if (ids.empty()) {
    out.reason = "no AprilTag 36h11 found";
    return out;
  }
  std::size_t pick = ids.size();
  if (spec.id >= 0) {
    for (std::size_t i = 0; i < ids.size(); ++i)
      if (ids[i] == spec.id) pick = i;
    if (pick == ids.size()) {
      out.reason = fmt::format("AprilTag id {} not found ({} other tags)", spec.id, ids.size());
      return out;
    }
  } else if (ids.size() == 1) {
    pick = 0;
  } else {
    out.reason = fmt::format("{} AprilTags found; the target does not say which id to use", ids.size());
    return out;
  }
  out.corners = corners[pick];
  return out;
}

TargetPose solve_apriltag_pose(const std::vector<cv::Point2f>& corners, const AprilTagSpec& spec,
                               const Intrinsics& intrinsics) {
  if (corners.size() != 4) {
    TargetPose out;
    out.reason = fmt::format("{} corners for a tag (4 expected)", corners.size());
    return out;
  }
  return solve_planar_pose(apriltag_points(spec), corners, intrinsics, cv::SOLVEPNP_IPPE_SQUARE);
}

}  // namespace hec::hw
