#include "hw/vision/markers.hpp"

#include <algorithm>
#include <string>

import hec.session;

namespace hec::hw {

cv::Ptr<cv::aruco::Dictionary> aruco_dictionary(std::string_view name) {
  const auto families = apriltag_family_names();
  const std::string opencv_name = std::find(families.begin(), families.end(), name) != families.end()
                                      ? "DICT_APRILTAG_" + std::string(name.substr(3))  // "tag36h11" -> "36h11"
                                      : std::string(name);
  const auto names = aruco_dictionary_names();
  const auto it = std::find(names.begin(), names.end(), opencv_name);
  if (it == names.end()) return nullptr;
  // (aruco_dictionary_names() is in the order of OpenCV's enum, whose values are 0..20.)
  return cv::aruco::getPredefinedDictionary(cv::aruco::PREDEFINED_DICTIONARY_NAME(it - names.begin()));
}

void detect_apriltag_markers(const cv::Mat& gray, const cv::Ptr<cv::aruco::Dictionary>& dictionary,
                             std::vector<std::vector<cv::Point2f>>& corners, std::vector<int>& ids) {
  const cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_APRILTAG;
  cv::aruco::detectMarkers(gray, dictionary, corners, ids, params);
  // The AprilTag library puts pixel centres at half-integers (its maintainers' answer in
  // AprilRobotics/apriltag#121), OpenCV at integers: on rendered tags its corners are 0.45 px off
  // along each axis on average (tests/hw/test_synthetic_camera.cpp).
  for (auto& marker : corners)
    for (auto& c : marker) c -= cv::Point2f(0.5f, 0.5f);
}

}  // namespace hec::hw
