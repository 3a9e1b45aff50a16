// Targets beyond a chessboard on real images. ChArUco boards seen in part: `hec detect` on the
// ROS-Industrial ChArUco set (a fixed camera, the board on the robot's wrist;
// tests/data/ros-industrial-charuco/PROVENANCE.md), the session's corner_ids, and `hec calibrate`
// judged by predicting each frame's corners from its robot pose when it is left out, against
// OpenCV's five methods on the same detections. The ROS-Industrial modified circle grid (a camera
// on the wrist): every frame found, numbered from its larger dot. Kalibr's AprilGrid on a real
// stereo pair (EuRoC): the two cameras' poses of the grid against the published stereo extrinsics.
#include <doctest/doctest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <fmt/core.h>
#include <string>
#include <vector>

#include "hw/vision/aprilgrid.hpp"
#include "hw/vision/charuco.hpp"
#include "support/files.hpp"
#include "support/synthetic.hpp"
#include "bench/opencv_peers.hpp"  // (after the import: it uses hec's types; its includes are above)

namespace fs = std::filesystem;
using namespace hec;

namespace {
const std::string hec_bin = std::string(HEC_BINARY_DIR) + "/bin/hec";

/// `hec detect` of a set in tests/data (once per run), its images' paths relative to
/// HEC_BINARY_DIR/test-hw-NAME.
Session detect(const std::string& name) {
  const fs::path dir = fs::path(HEC_BINARY_DIR) / ("test-hw-" + name);
  fs::create_directories(dir);
  const std::string data = std::string(HEC_SOURCE_DIR) + "/tests/data/ros-industrial-" + name + "/session.json";
  const fs::path out = dir / "detected.json";
  const int rc = std::system(
      fmt::format("'{}' detect '{}' -o '{}' 2> '{}'", hec_bin, data, out.string(), (dir / "detect.log").string())
          .c_str());
  REQUIRE_MESSAGE(rc == 0, hec::testing::slurp(dir / "detect.log"));
  return parse_session(hec::testing::slurp(out));
}

const Session& detected() {
  static const Session s = detect("charuco");
  return s;
}
const Session& circle_grid() {
  static const Session s = detect("circle-grid");
  return s;
}

/// The RMS pixel error of frame k's corners predicted from its robot pose by a calibration that
/// did not see it (X, Y and, when refined, the intrinsics).
double predicted_px(const Session& s, std::size_t k, const CalibrationResult& r) {
  const auto points = target_points(*s.target);
  const SessionFrame& f = s.frames[k];
  const Pose C = predicted_camera_T_target(*f.base_T_hand, r.X, r.Y, s.setup);
  std::vector<cv::Point3d> object;
  for (std::size_t j = 0; j < f.corners.size(); ++j) {
    const Vector3<double> p = C * points[f.corner_ids.empty() ? j : std::size_t(f.corner_ids[j])];
    object.emplace_back(p.x(), p.y(), p.z());
  }
  cv::Matx33d K(s.camera->K.data());
  std::vector<double> dist(s.camera->distortion.begin(), s.camera->distortion.end());
  if (r.image && r.image->intrinsics) {
    const auto& v = *r.image->intrinsics;
    K = cv::Matx33d(v[0], 0, v[2], 0, v[1], v[3], 0, 0, 1);
    dist.assign(v.begin() + 4, v.end());
  }
  std::vector<cv::Point2d> uv;
  cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, uv);
  double sum = 0;
  for (std::size_t j = 0; j < uv.size(); ++j)
    sum += std::pow(uv[j].x - f.corners[j][0], 2) + std::pow(uv[j].y - f.corners[j][1], 2);
  return std::sqrt(sum / double(uv.size()));
}

/// Per criterion request, the median over the session's frames of predicted_px when each frame
/// in turn is left out of the whole request (its own held-out choices included).
std::vector<double> nested_held_out_px(const Session& s, const std::vector<CalibrationRequest>& requests) {
  std::vector<std::vector<double>> px(requests.size());
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    if (!s.frames[k].camera_T_target || !s.frames[k].base_T_hand || s.frames[k].corners.empty()) continue;
    Session without = s;
    without.frames.erase(without.frames.begin() + std::ptrdiff_t(k));
    for (std::size_t c = 0; c < requests.size(); ++c)
      px[c].push_back(predicted_px(s, k, calibrate_session(without, requests[c])));
  }
  std::vector<double> out;
  for (auto& v : px) {
    std::sort(v.begin(), v.end());
    out.push_back(v[v.size() / 2]);
  }
  return out;
}

/// The median over frames of the RMS pixel error of a frame's corners predicted from its robot
/// pose by X (and the target's pose, from the other frames) when the frame is left out.
template <class Solve>
double held_out_px(const Session& s, Solve solve) {
  const auto points = target_points(*s.target);
  const auto& K = s.camera->K;
  std::vector<double> px;
  const std::vector<Observation> all = observations(s);
  for (std::size_t k = 0; k < all.size(); ++k) {
    if (!all[k].camera_T_target) continue;
    std::vector<Observation> train;
    for (std::size_t i = 0; i < all.size(); ++i)
      if (i != k && all[i].camera_T_target) train.push_back(all[i]);
    const Pose X = solve(train);
    if (!X.t.allFinite()) return std::numeric_limits<double>::infinity();
    std::vector<Pose> targets;
    for (const auto& f : train) targets.push_back(target_from_frame(f, X, s.setup));
    const Pose Y = mean_pose(targets);
    const Pose C = predicted_camera_T_target(all[k].base_T_hand, X, Y, s.setup);
    const SessionFrame& f = s.frames[k];
    double sum = 0;
    for (std::size_t j = 0; j < f.corners.size(); ++j) {
      const Vector3<double> p = C * points[f.corner_ids.empty() ? j : std::size_t(f.corner_ids[j])];
      const double u = K[0] * p.x() / p.z() + K[2], v = K[4] * p.y() / p.z() + K[5];
      sum += std::pow(u - f.corners[j][0], 2) + std::pow(v - f.corners[j][1], 2);
    }
    px.push_back(std::sqrt(sum / double(f.corners.size())));
  }
  std::sort(px.begin(), px.end());
  return px[px.size() / 2];
}
/// held_out_px of OpenCV's best method on the session; `line` lists every method's.
double best_opencv_px(const Session& s, std::string& line) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& m : bench::cv_methods) {
    const double px = held_out_px(
        s, [&](const std::vector<Observation>& f) { return bench::cv_solve(bench::cv_input(f, s.setup, 1.0), m.id); });
    best = std::min(best, px);
    line += fmt::format(" {} {:.2f}", m.name, px);
  }
  return best;
}
}  // namespace

TEST_CASE("ChArUco: every frame with enough of the board is found, its corners numbered; too few are named") {
  const Session& s = detected();
  REQUIRE(s.frames.size() == 16);
  int found = 0, partial = 0;
  for (const SessionFrame& f : s.frames) {
    CAPTURE(f.index);
    if (!f.camera_T_target) {
      // Frames 2 and 15 show 5 corners (README): no pose from them, and the reason says so.
      CHECK((f.index == 2 || f.index == 15));
      CHECK(f.extra.find("ChArUco corners found") != std::string::npos);  // (none in this set)
      continue;
    }
    ++found;
    REQUIRE(f.corner_ids.size() == f.corners.size());
    CHECK(f.corners.size() >= 12);
    CHECK(std::is_sorted(f.corner_ids.begin(), f.corner_ids.end()));
    partial += f.corners.size() < target_point_count(*s.target) ? 1 : 0;
    // The board in front of the camera, about 1 m away, and its corners fit the pose.
    CHECK(f.camera_T_target->t.z() > 0.3);
    CHECK(f.camera_T_target->t.z() < 3.0);
    CHECK(f.extra.find("\"reprojection_rms_px\"") != std::string::npos);
  }
  MESSAGE("ChArUco: pose in " << found << " of 16 frames, " << partial << " of them partial views");
  // Plain corner interpolation finds 5 corners in frames 2 and 15 (PROVENANCE.md); looking again
  // for the markers the first pass missed, where the board puts them, recovers them.
  CHECK(found == 16);
  // The detected session reads back as written (corner_ids and the board's description).
  const Session again = parse_session(to_json(s));
  CHECK(again.frames[0].corner_ids == s.frames[0].corner_ids);
  CHECK(again.target->dictionary == "DICT_6X6_250");
  CHECK(again.target->marker == doctest::Approx(0.018256));
}

TEST_CASE("ChArUco: hec predicts held-out frames' corners as well as the best OpenCV method on the same detections") {
  const Session& s = detected();
  CalibrationOptions o;
  o.diagnosis.enabled = false;
  const double hec_px = held_out_px(s, [&](const std::vector<Observation>& f) { return calibrate(f, s.setup, o).X; });
  std::string line;
  const double best = best_opencv_px(s, line);
  MESSAGE("ChArUco held-out corners, median RMS px: hec " << hec_px << ";" << line);
  CHECK(hec_px <= 1.05 * best);
  CHECK(hec_px < 10);
  // The image criterion takes the partial views as they are.
  CalibrationOptions image = o;
  std::string why;
  image.image = image_criterion(s, why);
  REQUIRE_MESSAGE(image.image, why);
  const CalibrationResult r = calibrate(observations(s), s.setup, image);
  REQUIRE(r.image);
  MESSAGE("image criterion on the partial views: " << r.image->corners << " corners, RMS " << r.image->rms_px << " px");
  CHECK(r.image->rms_px < 5);
}

TEST_CASE("ChArUco: with half the board hidden in every image, the partial views calibrate nearly as well") {
  const Session& full = detected();
  const fs::path dir = fs::path(HEC_BINARY_DIR) / "test-hw-charuco";  // (the detected session's image paths)
  const hw::CharucoSpec spec{full.target->squares_x, full.target->squares_y, full.target->square, full.target->marker,
                             full.target->dictionary};
  hw::Intrinsics intr;
  intr.width = full.camera->width;
  intr.height = full.camera->height;
  intr.K = cv::Matx33d(full.camera->K.data());
  Session half = full;
  int kept = 0;
  for (SessionFrame& f : half.frames) {
    cv::Mat img = cv::imread((dir / *f.image).string(), cv::IMREAD_GRAYSCALE);
    REQUIRE(!img.empty());
    // Everything right of the board's middle (in the image) painted white.
    double lo = 1e9, hi = -1e9;
    for (const auto& c : f.corners) lo = std::min(lo, c[0]), hi = std::max(hi, c[0]);
    const int cut = int(0.5 * (lo + hi));
    img(cv::Rect(cut, 0, img.cols - cut, img.rows)).setTo(255);
    const hw::CharucoDetection d = hw::detect_charuco(img, spec, &intr);
    f.camera_T_target.reset();
    f.corners.clear();
    f.corner_ids.clear();
    if (!d.found()) {
      CHECK(!d.reason.empty());
      continue;
    }
    CHECK(d.ids.size() < 20);
    const hw::TargetPose p = hw::solve_charuco_pose(d, spec, intr);
    if (!p.camera_T_target) continue;
    f.camera_T_target = Pose::from_matrix(*p.camera_T_target);
    for (const auto& c : d.corners) f.corners.push_back({double(c.x), double(c.y)});
    f.corner_ids = d.ids;
    ++kept;
  }
  CalibrationOptions o;
  o.diagnosis.enabled = false;
  auto solve = [&](const std::vector<Observation>& frames) { return calibrate(frames, half.setup, o).X; };
  const double half_px = held_out_px(half, solve), full_px = held_out_px(full, solve);
  MESSAGE("ChArUco, half the board hidden: " << kept << " of 16 frames posed; held-out corners median " << half_px
                                             << " px (whole board " << full_px << " px)");
  CHECK(kept >= 14);
  CHECK(half_px < 1.5 * full_px);
  // A chessboard detector would have kept none of these frames: the board is never whole.
}

TEST_CASE("circle grid: the modified grid is found in every frame and numbered from its larger dot") {
  const Session& s = circle_grid();
  REQUIRE(s.frames.size() == 15);
  int found = 0;
  for (const SessionFrame& f : s.frames) {
    CAPTURE(f.index);
    if (!f.camera_T_target) continue;
    ++found;
    CHECK(f.corners.size() == 100);
    CHECK(f.corner_ids.empty());
    CHECK(f.camera_T_target->t.z() > 0.2);
  }
  CHECK(found == 15);
  // One numbering in every frame: the target's pose in the base, seen through the calibrated X
  // from each frame, agrees to a few degrees (a quarter turn of the numbering would put a frame
  // 90 degrees off; the set's scatter is up to 5 degrees).
  CalibrationOptions o;
  o.diagnosis.enabled = false;
  const std::vector<Observation> frames = observations(s);
  const CalibrationResult r = calibrate(frames, s.setup, o);
  double worst = 0;
  for (const auto& f : frames)
    worst = std::max(worst, angle_between(target_from_frame(f, r.X, s.setup).q, r.Y.q) / deg);
  // Held-out frames' dots from their robot poses: hec against OpenCV's methods on the same
  // detections (a noisy set: nominal intrinsics, small images, 10 of 15 frames pure translations).
  const double hec_px = held_out_px(s, [&](const std::vector<Observation>& f) { return calibrate(f, s.setup, o).X; });
  std::string line;
  const double best = best_opencv_px(s, line);
  MESSAGE("circle grid held-out dots, median RMS px: hec " << hec_px << ";" << line);
  CHECK(hec_px <= 1.05 * best);
  MESSAGE("circle grid: " << found << " of 15 frames; the target's pose in the base within " << worst
                          << " deg of the mean; X one sigma " << r.uncertainty->rotation_deg << " deg, "
                          << r.uncertainty->translation * 1000 << " mm; verdict " << to_string(r.quality.verdict));
  CHECK(worst < 10);
}

TEST_CASE(
    "real sets of 15 frames and more: the image criterion predicts frames it never saw at least as well as the pose "
    "criterion, auto as well as the better" *
    doctest::test_suite("study")) {
  // (Some thousand image-criterion calibrations: left out under the sanitizers with the other
  // accuracy studies; test_image_cli runs the held-out check's code there.)
  // Each frame is left out of the whole request (the criterion's own held-out choices are made
  // on the others), then predicted from its robot pose. Hand corrections fitted per frame, at
  // the robot accuracy estimated from the corners, absorb here what is systematic (nominal
  // intrinsics, an unmodelled lens): the held-out check takes the hand poses as exact instead.
  CalibrationRequest pose, image, estimated, automatic;
  for (CalibrationRequest* r : {&pose, &image, &estimated, &automatic}) r->options.diagnosis.enabled = false;
  image.criterion.kind = estimated.criterion.kind = CriterionRequest::Kind::image;
  estimated.criterion.hand_corrections_by_held_out_frames = false;  // (--robot-accuracy estimated)
  automatic.criterion.kind = CriterionRequest::Kind::automatic;
  for (const std::string name : {"charuco", "circle-grid"}) {
    const Session& s = name == "charuco" ? detected() : circle_grid();
    CAPTURE(name);
    REQUIRE(s.frames.size() >= 15);
    const std::vector<double> px = nested_held_out_px(s, {pose, image, estimated, automatic});
    MESSAGE(name << ": frames left out, their corners predicted to (median px): pose " << px[0] << ", image " << px[1]
                 << " (with the hand corrections always kept " << px[2] << "), auto " << px[3]);
    CHECK(px[1] <= px[0]);
    CHECK(px[3] <= std::min(px[0], px[1]) * 1.02);
    // The check matters: kept corrections predict worse than the pose criterion on both sets.
    CHECK(px[2] > px[1]);
  }
  // The choice is reported: the whole session's held-out medians and what was chosen.
  const CalibrationResult r = calibrate_session(circle_grid(), image);
  REQUIRE(r.image);
  REQUIRE(r.image->hand_choice);
  CHECK(r.image->hand_choice->exact);
  CHECK(r.image->hand_choice->exact_px < r.image->hand_choice->corrections_px);
  CHECK(r.image->robot_accuracy.rotation_deg == 0);
  CHECK(r.image->hand_choice->frames == 15);
}

TEST_CASE(
    "AprilGrid on real images: Kalibr's numbering and orientation agree with EuRoC's published stereo extrinsics") {
  // One instant of EuRoC's stereo pair (tests/data/euroc-aprilgrid/PROVENANCE.md). If the corner
  // numbering or a tag's corner order were wrong, PnP would leave pixels of residual, and the two
  // cameras' poses of the grid would not compose into the 11 cm baseline the data set publishes.
  const std::string dir = std::string(HEC_SOURCE_DIR) + "/tests/data/euroc-aprilgrid/";
  const hw::AprilGridSpec grid{6, 6, 0.088, 0.3, "tag36h11"};
  const auto camera = [](double fx, double fy, double cx, double cy, std::vector<double> distortion) {
    hw::Intrinsics in;
    in.width = 752;
    in.height = 480;
    in.K = cv::Matx33d(fx, 0, cx, 0, fy, cy, 0, 0, 1);
    in.distortion = std::move(distortion);
    return in;
  };
  const hw::Intrinsics cam0 =
      camera(458.654, 457.296, 367.215, 248.375, {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05});
  const hw::Intrinsics cam1 =
      camera(457.587, 456.134, 379.999, 255.238, {-0.28368365, 0.07451284, -0.00010473, -3.555e-05});
  Eigen::Matrix4d cam_T_grid[2];
  for (int c = 0; c < 2; ++c) {
    CAPTURE(c);
    const cv::Mat image = cv::imread(dir + fmt::format("cam{}_1403709395937837056.png", c), cv::IMREAD_GRAYSCALE);
    REQUIRE_FALSE(image.empty());
    const hw::CharucoDetection d = hw::detect_aprilgrid(image, grid, c == 0 ? &cam0 : &cam1);
    REQUIRE_MESSAGE(d.found(), d.reason);
    const hw::TargetPose p = hw::solve_aprilgrid_pose(d, grid, c == 0 ? cam0 : cam1);
    REQUIRE(p.camera_T_target);
    MESSAGE("cam" << c << ": " << d.ids.size() << " of 144 corners, PnP residual " << p.reprojection_rms_px
                  << " px RMS, grid " << p.camera_T_target->topRightCorner<3, 1>().norm() << " m away");
    CHECK(d.ids.size() == 144);          // every tag (all 36 in both images)
    CHECK(p.reprojection_rms_px < 0.3);  // (0.17 and 0.16 px)
    cam_T_grid[c] = *p.camera_T_target;
  }
  // cam0_T_cam1 = cam0_T_grid grid_T_cam1, against the published one.
  const Eigen::Matrix4d measured = cam_T_grid[0] * cam_T_grid[1].inverse();
  Eigen::Matrix3d published_R;
  published_R << 0.999997256478, -0.002317135723, -0.000343393121, 0.002312067192, 0.999898048507, -0.014090668453,
      0.000376008102, 0.014089835847, 0.999900662638;
  const Eigen::Vector3d published_t(0.110074137800, -0.000156612054, 0.000889382785);
  const double rotation_deg =
      Eigen::AngleAxisd(Eigen::Matrix3d(measured.topLeftCorner<3, 3>().transpose() * published_R)).angle() * 180 /
      3.14159265358979323846;
  const double translation_mm = (measured.topRightCorner<3, 1>() - published_t).norm() * 1000;
  MESSAGE("cam0_T_cam1 from the grid's two poses: " << rotation_deg << " deg, " << translation_mm
                                                    << " mm from the published extrinsics");
  CHECK(rotation_deg < 0.5);
  CHECK(translation_mm < 5.0);
}
