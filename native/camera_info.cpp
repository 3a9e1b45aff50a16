// Camera intrinsics from the files other tools write: ROS camera_info YAML (ROS 1
// camera_calibration_parsers, or a ROS 2 sensor_msgs/CameraInfo message) and OpenCV FileStorage
// (YAML or XML). yaml-cpp reads the YAML, pugixml the XML.
#include <fmt/core.h>
#include <pugixml.hpp>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "importers.hpp"

namespace hec::cli {
namespace {

[[noreturn]] void bad(const std::string& where, const std::string& what) {
  throw Failure(exit_bad_input, where + ": " + what);
}

/// A file's contents as hec needs them, whatever the format.
struct Fields {
  std::optional<double> width, height;
  std::vector<double> K, distortion;
  std::string distortion_model;
};

/// The field names tools use for the same thing.
const std::vector<std::string> matrix_names{"camera_matrix", "cameraMatrix", "Camera_Matrix", "K", "k",
                                            "intrinsic",     "intrinsics"};
const std::vector<std::string> distortion_names{
    "distortion_coefficients", "dist_coeffs", "distCoeffs", "Distortion_Coefficients", "D", "d", "distortion"};

double number_of(const YAML::Node& n, const std::string& where) {
  try {
    const double v = n.as<double>();
    if (!std::isfinite(v)) bad(where, "not a finite number");
    return v;
  } catch (const YAML::Exception&) {
    bad(where, "expected a number");
  }
}

/// A list of numbers: `[..]`, or an OpenCV matrix / ROS 1 matrix node with `data: [..]`.
std::vector<double> numbers_of(const YAML::Node& n, const std::string& where) {
  const YAML::Node list = n.IsMap() && n["data"] ? n["data"] : n;
  if (!list.IsSequence()) bad(where, "expected a list of numbers (or a matrix with data:)");
  if (list.size() > 64) bad(where, fmt::format("{} numbers: too many for intrinsics", list.size()));
  std::vector<double> out;
  for (std::size_t i = 0; i < list.size(); ++i) out.push_back(number_of(list[i], fmt::format("{}[{}]", where, i)));
  return out;
}

/// yaml-cpp parses nested flows and blocks by recursion: a file nested deeper than any
/// intrinsics file is refused before it is parsed (a stack overflow is no error message).
void check_nesting(const std::string& text, const std::string& path) {
  int depth = 0;
  std::size_t indent = 0;
  bool line_start = true;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      line_start = true;
      indent = 0;
      continue;
    }
    if (line_start && (c == ' ' || c == '-')) {
      if (++indent > 200) bad(path, "nested or indented deeper than an intrinsics file is");
      continue;
    }
    line_start = false;
    if (c == '[' || c == '{') {
      if (++depth > 16) bad(path, "nested deeper than an intrinsics file is");
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

Fields read_yaml(const std::string& text, const std::string& path) {
  if (text.size() > (1u << 20)) bad(path, "larger than 1 MB: not an intrinsics file");
  check_nesting(text, path);
  // OpenCV writes a "%YAML:1.0" directive, which is not YAML's spelling ("%YAML 1.0").
  std::string body = text;
  if (body.rfind("%YAML:", 0) == 0)
    body = body.substr(body.find('\n') == std::string::npos ? body.size() : body.find('\n'));
  YAML::Node doc;
  try {
    doc = YAML::Load(body);
  } catch (const YAML::Exception& e) {
    bad(path, fmt::format("not YAML: line {}, column {}: {}", e.mark.line + 1, e.mark.column + 1, e.msg));
  }
  if (!doc.IsMap()) bad(path, "expected a mapping of fields (camera_matrix, distortion_coefficients, ...)");
  Fields f;
  const auto first = [&](const std::vector<std::string>& names) -> std::optional<std::pair<std::string, YAML::Node>> {
    for (const auto& n : names)
      if (const YAML::Node v = doc[n]) return std::pair{n, v};
    return std::nullopt;
  };
  if (const auto m = first(matrix_names)) f.K = numbers_of(m->second, path + ": " + m->first);
  if (const auto d = first(distortion_names)) f.distortion = numbers_of(d->second, path + ": " + d->first);
  if (const auto w = first({"image_width", "width"})) f.width = number_of(w->second, path + ": " + w->first);
  if (const auto h = first({"image_height", "height"})) f.height = number_of(h->second, path + ": " + h->first);
  if (const auto sz = first({"image_size", "imageSize"})) {
    const auto v = numbers_of(sz->second, path + ": " + sz->first);
    if (v.size() != 2) bad(path + ": " + sz->first, "expected [width, height]");
    f.width = v[0];
    f.height = v[1];
  }
  if (const YAML::Node m = doc["distortion_model"]) {
    try {
      f.distortion_model = m.as<std::string>();
    } catch (const YAML::Exception&) {
      bad(path + ": distortion_model", "expected a name");
    }
  }
  return f;
}

std::vector<double> xml_numbers(const pugi::xml_node& n, const std::string& where) {
  const pugi::xml_node data = n.child("data") ? n.child("data") : n;
  std::vector<double> out;
  std::string text = data.text().as_string();
  std::size_t pos = 0;
  while (true) {
    pos = text.find_first_not_of(" \t\r\n", pos);
    if (pos == std::string::npos) break;
    const std::size_t end = text.find_first_of(" \t\r\n", pos);
    const std::string token = text.substr(pos, end == std::string::npos ? std::string::npos : end - pos);
    char* stop = nullptr;
    const double v = std::strtod(token.c_str(), &stop);
    if (stop != token.c_str() + token.size() || !std::isfinite(v))
      bad(where, "not a number: \"" + token.substr(0, 40) + "\"");
    if (out.size() == 64) bad(where, "too many numbers for intrinsics");
    out.push_back(v);
    pos = end;
  }
  return out;
}

Fields read_xml(const std::string& text, const std::string& path) {
  if (text.size() > (1u << 20)) bad(path, "larger than 1 MB: not an intrinsics file");
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_buffer(text.data(), text.size());
  if (!r) bad(path, fmt::format("not XML: {} at byte {}", r.description(), r.offset));
  const pugi::xml_node root = doc.child("opencv_storage");
  if (!root) bad(path, "no <opencv_storage> (not an OpenCV FileStorage file)");
  Fields f;
  for (const auto& n : matrix_names)
    if (const pugi::xml_node m = root.child(n.c_str())) {
      f.K = xml_numbers(m, path + ": <" + n + ">");
      break;
    }
  for (const auto& n : distortion_names)
    if (const pugi::xml_node d = root.child(n.c_str())) {
      f.distortion = xml_numbers(d, path + ": <" + n + ">");
      break;
    }
  for (const char* n : {"image_width", "width"})
    if (const pugi::xml_node w = root.child(n)) f.width = xml_numbers(w, path + ": <" + n + ">").at(0);
  for (const char* n : {"image_height", "height"})
    if (const pugi::xml_node h = root.child(n)) f.height = xml_numbers(h, path + ": <" + n + ">").at(0);
  for (const char* n : {"image_size", "imageSize"})
    if (const pugi::xml_node sz = root.child(n)) {
      const auto v = xml_numbers(sz, path + ": <" + n + ">");
      if (v.size() != 2) bad(path + ": <" + std::string(n) + ">", "expected width and height");
      f.width = v[0];
      f.height = v[1];
    }
  return f;
}

}  // namespace

CameraInfo read_camera_info(const std::string& path) {
  const std::string text = read_file(path);
  const std::size_t start = text.find_first_not_of(" \t\r\n\xef\xbb\xbf");
  const bool xml = start != std::string::npos && text[start] == '<';
  const Fields f = xml ? read_xml(text, path) : read_yaml(text, path);
  if (f.K.empty()) bad(path, "no camera matrix (camera_matrix, cameraMatrix, K or k)");
  if (f.K.size() != 9) bad(path, fmt::format("the camera matrix has {} numbers, expected 9 (3 x 3)", f.K.size()));
  if (!(f.K[0] > 0 && f.K[4] > 0)) bad(path, "the camera matrix's focal lengths (K[0], K[4]) must be positive");
  if (std::abs(f.K[6]) > 1e-9 || std::abs(f.K[7]) > 1e-9 || std::abs(f.K[8] - 1) > 1e-9)
    bad(path, "the camera matrix's last row is not 0 0 1");
  if (!f.distortion_model.empty() && f.distortion_model != "plumb_bob" && f.distortion_model != "rational_polynomial")
    bad(path, "distortion_model " + f.distortion_model +
                  " is not supported (hec uses OpenCV's pinhole model: plumb_bob or rational_polynomial)");
  const std::size_t nd = f.distortion.size();
  if (nd != 0 && nd != 4 && nd != 5 && nd != 8 && nd != 12 && nd != 14)
    bad(path, fmt::format("{} distortion coefficients: OpenCV's model has 4, 5, 8, 12 or 14", nd));
  if (!f.width || !f.height) bad(path, "no image size (image_width and image_height, width and height, or image_size)");
  const auto whole = [](double v) { return v >= 1 && v <= 100000 && v == std::floor(v); };
  if (!whole(*f.width) || !whole(*f.height)) bad(path, "the image size must be whole numbers of pixels (1 to 100000)");
  CameraInfo c;
  c.width = static_cast<int>(*f.width);
  c.height = static_cast<int>(*f.height);
  for (std::size_t i = 0; i < 9; ++i) c.K[i] = f.K[i];
  c.distortion = f.distortion;
  // Trailing groups of zero coefficients change nothing and are dropped, down to one of OpenCV's
  // counts: zero tilt (14 -> 12), thin prism (12 -> 8), k4 k5 k6 (8 -> 5). A rational_polynomial
  // camera whose k4 k5 k6 are all zero is the default model (--refine-intrinsics then fits nine
  // intrinsics); with any of them set it keeps its eight.
  const auto zero_from = [&](std::size_t k) {
    return std::all_of(c.distortion.begin() + std::ptrdiff_t(k), c.distortion.end(), [](double v) { return v == 0; });
  };
  for (const auto [from, to] : {std::pair<std::size_t, std::size_t>{14, 12}, {12, 8}, {8, 5}})
    if (c.distortion.size() == from && zero_from(to)) c.distortion.resize(to);
  return c;
}

}  // namespace hec::cli
