// Square fiducial markers through OpenCV's aruco module: its dictionaries by name, and AprilTags
// found with the AprilTag library's corner refinement in OpenCV's pixel convention.
#pragma once
#include <opencv2/aruco.hpp>
#include <string_view>
#include <vector>

namespace hec::hw {

/// OpenCV's predefined dictionary of an OpenCV name ("DICT_6X6_250") or of an AprilTag family
/// ("tag36h11": DICT_APRILTAG_36h11); null for any other name.
cv::Ptr<cv::aruco::Dictionary> aruco_dictionary(std::string_view name);

/// The AprilTags of `dictionary` in an 8-bit grey image: four corners each, clockwise from the
/// tag's top left as printed, refined by fitting the tag's edges as lines (the AprilTag
/// library's method: 0.12 px on rendered tags, where cornerSubPix, made for saddles, leaves these
/// L-shaped corners 0.35-0.6 px off), with pixel centres at integers as everywhere in OpenCV.
void detect_apriltag_markers(const cv::Mat& gray, const cv::Ptr<cv::aruco::Dictionary>& dictionary,
                             std::vector<std::vector<cv::Point2f>>& corners, std::vector<int>& ids);

}  // namespace hec::hw
