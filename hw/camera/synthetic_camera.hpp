// A synthetic camera: renders the chessboard (or a ChArUco board, from OpenCV's drawing of it) as
// a pinhole camera with radial + tangential distortion sees it, with image noise, so that detection, PnP and
// calibration run on pixels.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <vector>

#include "hw/vision/aprilgrid.hpp"
#include "hw/vision/charuco.hpp"
#include "hw/vision/chessboard.hpp"
#include "hw/vision/circles.hpp"

namespace hec::hw {

/// Rendering options.
struct RenderOptions {
  int supersampling = 3;     ///< sub-samples per pixel and axis (anti-aliasing)
  double noise_sigma = 2.0;  ///< Gaussian image noise, grey levels
  double blur_sigma = 0.6;   ///< optical blur, pixels (0 = none)
  std::uint8_t black = 30, white = 220, background = 110;
};

/// A planar target as a picture: `image` (8-bit grey, 0 black to 255 white) covers the target
/// plane from (x0, y0), `unit_per_pixel` target units per pixel, x along its columns and y along
/// its rows (up its rows with `y_up`, as OpenCV draws its boards); a white margin of `margin`
/// target units around it.
struct BoardTexture {
  cv::Mat image;
  double x0 = 0, y0 = 0, unit_per_pixel = 1, margin = 0;
  bool y_up = false;
};

/// A ChArUco board of `spec` as OpenCV draws it (its markers' real bitmaps) in its target frame
/// (hw/vision/charuco.hpp), with a one-square white margin.
BoardTexture charuco_texture(const CharucoSpec& spec, int pixels_per_square = 60);

/// An AprilGrid of `spec` as printed (its tags' real bitmaps, hw/vision/aprilgrid.hpp) in its
/// target frame, with a white margin of one tag. `pixels_per_tag` is rounded to a whole number of
/// pixels per bit and chosen so that the gaps between the tags are whole pixels too.
BoardTexture aprilgrid_texture(const AprilGridSpec& spec, int pixels_per_tag = 80);

/// A circle grid of `spec` (hw/vision/circles.hpp) as dark dots of half the spacing across on a
/// white board (a marked origin's dot 1.6 times as wide), in its target frame, with a white margin
/// of one spacing beyond the outer dots' centres; `pixels_per_spacing` texture pixels between
/// neighbouring dots.
BoardTexture circle_grid_texture(const CircleGridSpec& spec, int pixels_per_spacing = 60);

/// Renders a board of `spec` with a one-square white margin at camera_T_target, or any board
/// given as a texture.
class SyntheticCamera {
 public:
  SyntheticCamera(Intrinsics intrinsics, ChessboardSpec spec, RenderOptions options = {}, std::uint64_t seed = 1);
  SyntheticCamera(Intrinsics intrinsics, BoardTexture texture, RenderOptions options = {}, std::uint64_t seed = 1);
  /// An 8-bit grey image of the board seen from camera_T_target (p_camera = camera_T_target p_target).
  cv::Mat render(const Eigen::Matrix4d& camera_T_target);
  const Intrinsics& intrinsics() const { return intrinsics_; }

 private:
  Intrinsics intrinsics_;
  ChessboardSpec spec_;
  std::optional<BoardTexture> texture_;
  RenderOptions options_;
  std::mt19937_64 rng_;
  std::vector<cv::Point2f> rays_;  ///< undistorted normalised coordinates of every sub-sample
};

/// Plausible wide-angle endoscope intrinsics for simulation: 640 x 480, fx = fy = 260 (about
/// 100 degrees across), distortion k1 = -0.12, k2 = 0.02, p1 = 0.0005, p2 = -0.0003, k3 = 0.
Intrinsics default_sim_intrinsics();

}  // namespace hec::hw
