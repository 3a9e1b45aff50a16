// Circle grids (OpenCV's findCirclesGrid), including ROS-Industrial's modified circle grid, whose
// one larger dot marks the origin. Poses are 4x4 matrices: p_camera = camera_T_target * p_target.
#pragma once
#include <opencv2/core.hpp>
#include <vector>

#include "hw/vision/chessboard.hpp"

namespace hec::hw {

/// cols x rows dots. Symmetric: dot k at ((k % cols) * spacing, (k / cols) * spacing, 0), x along
/// a row, y along a column, z = x cross y (into the board seen from the camera). Asymmetric
/// (OpenCV's layout): dot k = (i = k / cols, j = k % cols) at ((2 j + i % 2) * spacing,
/// i * spacing, 0). With `marked_origin` (symmetric only) the one larger dot is dot 0, which fixes
/// the frame; without it a symmetric grid keeps a 180-degree ambiguity (cols != rows; undone by
/// the robot's motions, as a chessboard's).
struct CircleGridSpec {
  int cols = 10, rows = 10;
  double spacing = 1;
  bool asymmetric = false;
  bool marked_origin = false;
};

/// The dots in the target frame, by number.
std::vector<cv::Point3f> circle_grid_points(const CircleGridSpec& spec);

/// Finds the grid (dark dots on a light board) and orders its dots as circle_grid_points does:
/// the board seen from its front, and with a marked origin the larger dot first.
CornerDetection detect_circle_grid(const cv::Mat& image, const CircleGridSpec& spec);

}  // namespace hec::hw
