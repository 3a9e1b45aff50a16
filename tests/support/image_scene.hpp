// Simulated corner observations for the image criterion (hec.image): an endoscope-like camera
// with strong distortion, a 9 x 6 board, frames that see all of it.
#pragma once
#include <Eigen/Core>
#include <random>
#include <vector>

#include "support/synthetic.hpp"

namespace hec::testing {

/// An endoscope-like camera with strong distortion.
inline CameraModel endoscope_camera() {
  CameraModel c;
  c.fx = 420;
  c.fy = 410;
  c.cx = 322;
  c.cy = 238;
  c.distortion = {-0.32, 0.11, 0.0012, -0.0008, -0.015};
  return c;
}

/// A wide-angle camera whose lens needs OpenCV's rational model (k4 k5 k6): the radial factor
/// falls to 0.8 at 45 degrees off the axis.
inline CameraModel rational_camera() {
  CameraModel c;
  c.fx = 190;
  c.fy = 189;
  c.cx = 318;
  c.cy = 243;
  c.distortion = {0.9, -0.05, 0.0005, -0.0004, 0.002, 1.2, 0.1, 0.005};
  c.rational = true;
  return c;
}

/// A 9 x 6 board of `square` centred on the target origin.
inline std::vector<Eigen::Vector3d> board(double square) {
  std::vector<Eigen::Vector3d> p;
  for (int k = 0; k < 54; ++k) p.emplace_back((k % 9 - 4) * square, (k / 9 - 2.5) * square, 0);
  return p;
}

/// Frames seeing the board: truth X, Y; the camera 80-120 mm from the board, tilted up to 30
/// degrees; corners projected and disturbed by `pixel_noise` (Gaussian, per coordinate).
struct ImageScene {
  Pose X, Y;
  Setup setup;
  std::vector<ImageObservation> frames;
  std::vector<Pose> true_base_T_hand;
  std::vector<Eigen::Vector3d> points = board(4);
  CameraModel camera = endoscope_camera();
};

/// With robot noise, `frames` hold noisy hand poses (rotation, translation sigma as given);
/// the corners are those of the true ones. The camera is up to `off_centre` mm beside the centre
/// of a board of `square` mm: the defaults keep a small board near the image centre; 20 mm beside
/// an 8 mm board spreads the corners over the image, so that the frames pin down the principal
/// point and the distortion.
inline ImageScene make_scene(int n, unsigned seed, Setup setup, double pixel_noise, double robot_rotation_rad = 0,
                             double robot_translation = 0, double off_centre = 5, double square = 4,
                             const CameraModel& camera = endoscope_camera()) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, pixel_noise);
  std::uniform_real_distribution<double> u(-1, 1);
  ImageScene s;
  s.setup = setup;
  s.points = board(square);
  s.camera = camera;
  s.X = random_pose(rng, 3.0, 60);
  s.Y = random_pose(rng, 3.0, 400);
  while (int(s.frames.size()) < n) {
    // The camera pose in the target frame: looking at the board from 80-120 mm.
    const Vector3<double> tilt(0.5 * u(rng), 0.5 * u(rng), 3.14159 * u(rng));
    const Quat q = Quat::from_rotation_vector(tilt);
    const Pose target_T_camera{q,
                               q.rotate(Vector3<double>(off_centre * u(rng), off_centre * u(rng), -100 - 20 * u(rng)))};
    const Pose C = target_T_camera.inverse();  // camera_T_target
    // The hand pose that puts the camera there: C = X^-1 G Y.
    const Pose G = s.X * C * s.Y.inverse();
    const Pose H = setup == Setup::eye_in_hand ? G.inverse() : G;
    ImageObservation f{int(s.frames.size()), H * small_noise(rng, robot_rotation_rad, robot_translation), {}, {}};
    bool in_view = true;
    for (const auto& P : s.points) {
      const Eigen::Vector3d pc = C.q.rotate(P) + C.t;
      const Eigen::Vector2d uv = s.camera.project(pc);
      in_view = in_view && pc.z() > 0 && uv.x() > 0 && uv.x() < 640 && uv.y() > 0 && uv.y() < 480;
      f.corners.push_back(uv + Eigen::Vector2d(noise(rng), noise(rng)));
    }
    if (in_view) {
      s.frames.push_back(std::move(f));
      s.true_base_T_hand.push_back(H);
    }
  }
  return s;
}

}  // namespace hec::testing
