#include "hw/camera/synthetic_camera.hpp"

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
  const Eigen::Vector3d n = R.col(2);  // board normal in the camera frame
  const double nt = n.dot(t);
  const double sq = spec_.square;
  cv::Mat acc(intrinsics_.height, intrinsics_.width, CV_32F, cv::Scalar(0));
  std::size_t k = 0;
  for (int v = 0; v < intrinsics_.height; ++v) {
    float* row = acc.ptr<float>(v);
    for (int u = 0; u < intrinsics_.width; ++u) {
      float sum = 0;
      for (int j = 0; j < s * s; ++j, ++k) {
        const Eigen::Vector3d d(rays_[k].x, rays_[k].y, 1.0);
        const double nd = n.dot(d);
        double grey = options_.background;
        if (std::abs(nd) > 1e-12 && nt / nd > 0) {
          const Eigen::Vector3d p = R.transpose() * (d * (nt / nd) - t);  // the hit point in the target frame
          const double x = p.x() / sq, y = p.y() / sq;
          // Squares of the board span [-1, cols] x [-1, rows] in square units; white margin of one more square.
          if (x >= -2 && x < spec_.cols + 1 && y >= -2 && y < spec_.rows + 1) {
            grey = options_.white;
            if (x >= -1 && x < spec_.cols && y >= -1 && y < spec_.rows) {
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
