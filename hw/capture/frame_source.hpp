// Frame sources for the recorder: V4L2 camera (index or /dev/video path), video file, folder of
// images, and the synthetic camera driven by the simulator's ground truth.
#pragma once
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "hw/camera/synthetic_camera.hpp"

namespace hec::hw {

/// A camera that cannot be opened or read; the message names it.
class CaptureError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where images come from.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Exposes the next image (fast; the moment the image shows). False at the end of a file /
  /// folder. Throws CaptureError on failure. The recorder reads the joints right around it.
  virtual bool trigger() = 0;
  /// The image exposed by the last trigger() (decoding / rendering may take time).
  virtual cv::Mat retrieve() = 0;
  /// trigger() + retrieve(); empty at the end.
  std::optional<cv::Mat> grab() {
    if (!trigger()) return std::nullopt;
    return retrieve();
  }
  /// Known intrinsics of the source (the synthetic camera), if any.
  virtual std::optional<Intrinsics> intrinsics() const { return std::nullopt; }
  /// A camera that shows the present (a device, the synthetic camera): triggered again, it
  /// exposes the same scene anew. A file or folder would move on to its next image.
  virtual bool live() const { return false; }
};

/// Opens "N" (camera index), "/dev/videoN", a video file or a folder of images (sorted by name).
/// Throws CaptureError naming `spec`. ("sim" is built with make_sim_source.)
std::unique_ptr<FrameSource> open_frame_source(const std::string& spec);

/// The synthetic camera: renders the board at camera_T_target() at every grab.
std::unique_ptr<FrameSource> make_sim_source(SyntheticCamera camera, std::function<Eigen::Matrix4d()> camera_T_target);

}  // namespace hec::hw
