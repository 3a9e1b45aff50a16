#include "hw/camera/synthetic_camera.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace hec::hw {

Intrinsics default_sim_intrinsics() {
  Intrinsics in;
  in.width = 640;
  in.height = 480;
  in.K = cv::Matx33d(260, 0, 321.5, 0, 260, 242.5, 0, 0, 1);
  in.distortion = {-0.12, 0.02, 0.0005, -0.0003, 0.0};
  return in;
}

BoardTexture charuco_texture(const CharucoSpec& spec, int pixels_per_square) {
  BoardTexture t;
  t.image = draw_charuco(spec, pixels_per_square);
  t.unit_per_pixel = spec.square / pixels_per_square;
  t.margin = spec.square;
  t.y_up = false;
  return t;
}

BoardTexture aprilgrid_texture(const AprilGridSpec& spec, int pixels_per_tag) {
  // A whole number of pixels per bit (10 bits across a 36h11 tag with Kalibr's border), and the
  // gap as near a whole number of pixels as a few sizes allow.
  const int bits = aprilgrid_tag_bits(spec);
  int best = std::max(bits, pixels_per_tag / bits * bits);
  double best_off = 1;
  for (int p = best; p <= 4 * best; p += bits) {
    const double off = std::abs(spec.spacing * p - std::round(spec.spacing * p));
    if (off < best_off - 1e-9) best_off = off, best = p;
    if (off < 1e-6) break;
  }
  BoardTexture t;
  t.image = draw_aprilgrid(spec, best);
  t.unit_per_pixel = spec.tag / best;
  t.x0 = t.y0 =
      -static_cast<double>(std::lround(spec.spacing * best)) * t.unit_per_pixel;  // (the drawing's border of one gap)
  t.margin = spec.tag;
  t.y_up = true;
  return t;
}

BoardTexture circle_grid_texture(const CircleGridSpec& spec, int pixels_per_spacing) {
  const int P = pixels_per_spacing;
  const std::vector<cv::Point3f> dots = circle_grid_points(spec);
  double x_max = 0, y_max = 0;
  for (const auto& d : dots) x_max = std::max(x_max, double(d.x)), y_max = std::max(y_max, double(d.y));
  // One spacing of white beyond the outer dots' centres; texture pixel i spans [i, i + 1), so a
  // dot centred at texture position c is drawn at c - 0.5 in OpenCV's pixel-centre convention.
  const int W = static_cast<int>(std::lround(x_max / spec.spacing + 2)) * P,
            H = static_cast<int>(std::lround(y_max / spec.spacing + 2)) * P;
  cv::Mat image(H, W, CV_8U, cv::Scalar(255));
  constexpr int shift = 4;  // sub-pixel bits of cv::circle
  for (std::size_t k = 0; k < dots.size(); ++k) {
    const double u = (dots[k].x / spec.spacing + 1) * P - 0.5, v = (dots[k].y / spec.spacing + 1) * P - 0.5;
    const double radius = (spec.marked_origin && k == 0 ? 1.6 : 1.0) * 0.25 * P;
    cv::circle(
        image,
        cv::Point(static_cast<int>(std::lround(u * (1 << shift))), static_cast<int>(std::lround(v * (1 << shift)))),
        static_cast<int>(std::lround(radius * (1 << shift))), cv::Scalar(0), cv::FILLED, cv::LINE_AA, shift);
  }
  BoardTexture t;
  t.image = image;
  t.unit_per_pixel = spec.spacing / P;
  t.x0 = t.y0 = -spec.spacing;
  t.margin = spec.spacing;
  t.y_up = false;
  return t;
}

SyntheticCamera::SyntheticCamera(Intrinsics intrinsics, BoardTexture texture, RenderOptions options, std::uint64_t seed)
    : SyntheticCamera(std::move(intrinsics), ChessboardSpec{}, options, seed) {
  texture_ = std::move(texture);
}

SyntheticCamera::SyntheticCamera(Intrinsics intrinsics, ChessboardSpec spec, RenderOptions options, std::uint64_t seed)
    : intrinsics_(std::move(intrinsics)), spec_(spec), options_(options), rng_(seed) {
  const int s = std::max(1, options_.supersampling);
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<std::size_t>(intrinsics_.width * intrinsics_.height * s * s));
  for (int v = 0; v < intrinsics_.height; ++v) {
    for (int u = 0; u < intrinsics_.width; ++u) {
      for (int j = 0; j < s; ++j) {
        for (int i = 0; i < s; ++i) {
          // Pixel centres at integer coordinates (OpenCV's convention).
          pixels.emplace_back(static_cast<float>(u + (i + 0.5) / s - 0.5), static_cast<float>(v + (j + 0.5) / s - 0.5));
        }
      }
    }
  }
  const cv::Mat dist = intrinsics_.distortion.empty() ? cv::Mat() : cv::Mat(intrinsics_.distortion, true);
  cv::undistortPoints(pixels, rays_, cv::Mat(intrinsics_.K), dist, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 20, 1e-10));
}

cv::Mat SyntheticCamera::render(const Eigen::Matrix4d& camera_T_target) {
  const int s = std::max(1, options_.supersampling);
  const Eigen::Matrix3d R = camera_T_target.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = camera_T_target.topRightCorner<3, 1>();
  // The ray d = (dx, dy, 1) meets the board plane n . p = n . t at depth nt / nd; its hit point in
  // the target frame is R^T (d nt / nd - t). Written out in scalars: this loop runs for every
  // sub-pixel, and under the sanitizers Eigen's small-matrix expressions are not inlined.
  const Eigen::Vector3d n = R.col(2);  // board normal in the camera frame
  const double nt = n.dot(t);
  // Target x and y: in squares for the chessboard, in texture pixels for a texture.
  const double inv_sq = texture_ ? 1.0 / texture_->unit_per_pixel : 1.0 / spec_.square;
  const Eigen::Vector3d r0 = R.col(0) * inv_sq, r1 = R.col(1) * inv_sq;
  const double r0t = r0.dot(t), r1t = r1.dot(t);
  const double nx = n.x(), ny = n.y(), nz = n.z();
  const double r0x = r0.x(), r0y = r0.y(), r0z = r0.z(), r1x = r1.x(), r1y = r1.y(), r1z = r1.z();
  const double cols = spec_.cols, rows = spec_.rows;
  // The texture's grey at target (x, y) in texture pixels from (x0, y0), the margin white; the
  // background outside.
  const auto textured = [this](double x, double y) -> double {
    const BoardTexture& tx = *texture_;
    const double w = tx.image.cols, h = tx.image.rows, m = tx.margin / tx.unit_per_pixel;
    x -= tx.x0 / tx.unit_per_pixel;
    y -= tx.y0 / tx.unit_per_pixel;
    if (tx.y_up) y = h - y;
    if (!(x >= -m && x < w + m && y >= -m && y < h + m)) return options_.background;
    if (!(x >= 0 && x < w && y >= 0 && y < h)) return options_.white;
    const double level = tx.image.at<std::uint8_t>(static_cast<int>(y), static_cast<int>(x)) / 255.0;
    return options_.black + level * (options_.white - options_.black);
  };
  cv::Mat acc(intrinsics_.height, intrinsics_.width, CV_32F, cv::Scalar(0));
  std::size_t k = 0;
  for (int v = 0; v < intrinsics_.height; ++v) {
    float* row = acc.ptr<float>(v);
    for (int u = 0; u < intrinsics_.width; ++u) {
      float sum = 0;
      for (int j = 0; j < s * s; ++j, ++k) {
        const double dx = rays_[k].x, dy = rays_[k].y;
        const double nd = nx * dx + ny * dy + nz;
        double grey = options_.background;
        if (std::abs(nd) > 1e-12 && nt / nd > 0) {
          const double depth = nt / nd;
          const double x = depth * (r0x * dx + r0y * dy + r0z) - r0t;
          const double y = depth * (r1x * dx + r1y * dy + r1z) - r1t;
          if (texture_) {
            sum += static_cast<float>(textured(x, y));
            continue;
          }
          // Squares of the board span [-1, cols] x [-1, rows] in square units; white margin of one more square.
          if (x >= -2 && x < cols + 1 && y >= -2 && y < rows + 1) {
            grey = options_.white;
            if (x >= -1 && x < cols && y >= -1 && y < rows) {
              const auto ix = static_cast<long>(std::floor(x)), iy = static_cast<long>(std::floor(y));
              grey = ((ix + iy) % 2 == 0) ? options_.black : options_.white;
            }
          }
        }
        sum += static_cast<float>(grey);
      }
      row[u] = sum / static_cast<float>(s * s);
    }
  }
  if (options_.blur_sigma > 0) cv::GaussianBlur(acc, acc, cv::Size(0, 0), options_.blur_sigma);
  if (options_.noise_sigma > 0) {
    std::normal_distribution<float> noise(0.0f, static_cast<float>(options_.noise_sigma));
    for (int v = 0; v < acc.rows; ++v) {
      float* row = acc.ptr<float>(v);
      for (int u = 0; u < acc.cols; ++u) row[u] += noise(rng_);
    }
  }
  cv::Mat out;
  acc.convertTo(out, CV_8U);  // saturates to [0, 255]
  return out;
}

}  // namespace hec::hw
