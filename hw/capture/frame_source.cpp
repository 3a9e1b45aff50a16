#include "hw/capture/frame_source.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fmt/core.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

namespace hec::hw {

namespace {
namespace fs = std::filesystem;

class VideoSource final : public FrameSource {
 public:
  VideoSource(cv::VideoCapture cap, std::string name, bool live)
      : cap_(std::move(cap)), name_(std::move(name)), live_(live) {}
  bool trigger() override {
    if (!cap_.grab()) {
      if (live_) throw CaptureError(fmt::format("{}: camera delivered no frame", name_));
      return false;
    }
    return true;
  }
  cv::Mat retrieve() override {
    cv::Mat img;
    if (!cap_.retrieve(img) || img.empty()) throw CaptureError(fmt::format("{}: cannot decode the frame", name_));
    return img;
  }
  bool live() const override { return live_; }

 private:
  cv::VideoCapture cap_;
  std::string name_;
  bool live_;
};

class FolderSource final : public FrameSource {
 public:
  explicit FolderSource(const fs::path& dir) {
    for (const auto& e : fs::directory_iterator(dir)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (e.is_regular_file() &&
          (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff")) {
        files_.push_back(e.path());
      }
    }
    std::sort(files_.begin(), files_.end());
    if (files_.empty())
      throw CaptureError(fmt::format("{}: no images (png, jpg, bmp, tif) in the folder", dir.string()));
  }
  bool trigger() override { return next_ < files_.size() && (++next_, true); }
  cv::Mat retrieve() override {
    const fs::path& p = files_.at(next_ - 1);
    cv::Mat img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
    if (img.empty()) throw CaptureError(fmt::format("{}: cannot read the image", p.string()));
    return img;
  }

 private:
  std::vector<fs::path> files_;
  std::size_t next_ = 0;
};

class SimSource final : public FrameSource {
 public:
  SimSource(SyntheticCamera camera, std::function<Eigen::Matrix4d()> pose)
      : camera_(std::move(camera)), pose_(std::move(pose)) {}
  bool trigger() override {
    exposed_ = pose_();
    return true;
  }
  cv::Mat retrieve() override { return camera_.render(exposed_); }
  std::optional<Intrinsics> intrinsics() const override { return camera_.intrinsics(); }
  bool live() const override { return true; }

 private:
  SyntheticCamera camera_;
  std::function<Eigen::Matrix4d()> pose_;
  Eigen::Matrix4d exposed_ = Eigen::Matrix4d::Identity();
};
}  // namespace

std::unique_ptr<FrameSource> open_frame_source(const std::string& spec) {
  if (spec.empty()) throw CaptureError("empty camera source");
  const bool is_index = std::all_of(spec.begin(), spec.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
  if (is_index) {
    cv::VideoCapture cap(std::stoi(spec), cv::CAP_V4L2);
    if (!cap.isOpened()) throw CaptureError(fmt::format("camera {}: cannot open (V4L2)", spec));
    return std::make_unique<VideoSource>(std::move(cap), "camera " + spec, true);
  }
  std::error_code ec;
  if (fs::is_directory(spec, ec)) return std::make_unique<FolderSource>(spec);
  if (!fs::exists(spec, ec)) throw CaptureError(fmt::format("{}: no such camera, video file or folder", spec));
  const bool device = spec.rfind("/dev/", 0) == 0;
  cv::VideoCapture cap(spec, device ? cv::CAP_V4L2 : cv::CAP_ANY);
  if (!cap.isOpened())
    throw CaptureError(fmt::format("{}: cannot open as {}", spec, device ? "a V4L2 camera" : "a video file"));
  return std::make_unique<VideoSource>(std::move(cap), spec, device);
}

std::unique_ptr<FrameSource> make_sim_source(SyntheticCamera camera, std::function<Eigen::Matrix4d()> camera_T_target) {
  return std::make_unique<SimSource>(std::move(camera), std::move(camera_T_target));
}

}  // namespace hec::hw
