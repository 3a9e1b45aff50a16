// `hec detect SESSION -o OUT`: camera_T_target (and intrinsics if missing) from the session's
// images: chessboard corners (or one AprilTag's, or the corners of a ChArUco board seen in part),
// calibrateCamera, PnP, chessboard corner order checked against robot motions.
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <fmt/core.h>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "hw_support.hpp"
#include "hw/vision/aprilgrid.hpp"
#include "hw/vision/apriltag.hpp"
#include "hw/vision/charuco.hpp"
#include "hw/vision/circles.hpp"

namespace hec::cli {

namespace fs = std::filesystem;

PatternSpec pattern_of(const Session& s) {
  if (!s.target) throw Failure(exit_bad_input, "session has no \"target\": cannot detect a pattern");
  PatternSpec p;
  if (s.target->type == "apriltag") {
    if (!(s.target->square > 0)) throw Failure(exit_bad_input, "target: the AprilTag size (square) must be positive");
    p.apriltag = true;
    p.tag.size = s.target->square;
    return p;
  }
  if (s.target->type == "circles") {  // (its fields are checked when the session is read)
    p.circles = true;
    const TargetInfo& t = *s.target;
    p.grid = {t.cols, t.rows, t.spacing, t.asymmetric, t.marked_origin};
    p.board = {t.cols, t.rows, t.spacing};
    return p;
  }
  if (s.target->type == "charuco") {  // (its fields are checked when the session is read)
    p.charuco = true;
    p.coded = {s.target->squares_x, s.target->squares_y, s.target->square, s.target->marker, s.target->dictionary};
    return p;
  }
  if (s.target->type == "aprilgrid") {  // (its fields are checked when the session is read)
    p.aprilgrid = true;
    p.tags = {s.target->tags_x, s.target->tags_y, s.target->square, s.target->tag_spacing, s.target->family};
    return p;
  }
  if (s.target->type != "chessboard") {
    throw Failure(exit_bad_input,
                  fmt::format("target type \"{}\" is not supported (\"chessboard\", \"apriltag\", \"charuco\", "
                              "\"aprilgrid\" or \"circles\")",
                              s.target->type));
  }
  if (s.target->cols < 2 || s.target->rows < 2 || !(s.target->square > 0)) {
    throw Failure(exit_bad_input, "target: cols and rows must be at least 2 and square positive");
  }
  p.board = {s.target->cols, s.target->rows, s.target->square};
  return p;
}

hw::Intrinsics intrinsics_of(const CameraInfo& c) {
  hw::Intrinsics in;
  in.width = c.width;
  in.height = c.height;
  in.K = cv::Matx33d(c.K.data());
  in.distortion = c.distortion;
  return in;
}

CameraInfo camera_info_of(const hw::Intrinsics& in) {
  CameraInfo c;
  c.width = in.width;
  c.height = in.height;
  for (int i = 0; i < 9; ++i) c.K[static_cast<std::size_t>(i)] = in.K.val[i];
  c.distortion = in.distortion;
  return c;
}

Pose pose_of(const Eigen::Matrix4d& m) { return Pose::from_matrix(m); }

Eigen::Matrix4d matrix_of(const Pose& p) { return p.to_matrix(); }

std::vector<std::array<double, 2>> corners_of(const std::vector<cv::Point2f>& points) {
  std::vector<std::array<double, 2>> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back({double(p.x), double(p.y)});
  return out;
}

void set_detection_extra(SessionFrame& f, const FrameDetectionInfo& info) {
  nlohmann::ordered_json d = {{"found", info.found}};
  if (info.found) {
    d["reprojection_rms_px"] = info.reprojection_rms_px;
    if (info.flipped_by_motion) d["corner_order_flipped_by_motion"] = true;
  } else {
    d["reason"] = info.reason;
  }
  set_frame_extra(f, "detection", d.dump());
}

PatternDetection detect_pattern(const cv::Mat& image, const PatternSpec& pattern, const hw::Intrinsics* intrinsics) {
  PatternDetection d;
  if (pattern.charuco) {
    d.coded = hw::detect_charuco(image, pattern.coded, intrinsics);
    d.reason = d.coded.reason;
    return d;
  }
  if (pattern.aprilgrid) {
    d.coded = hw::detect_aprilgrid(image, pattern.tags, intrinsics);
    d.reason = d.coded.reason;
    return d;
  }
  d.corners = pattern.apriltag  ? hw::detect_apriltag(image, pattern.tag)
              : pattern.circles ? hw::detect_circle_grid(image, pattern.grid)
                                : hw::detect_chessboard(image, pattern.board);
  d.reason = d.corners.reason;
  return d;
}

hw::TargetPose pose_of_pattern(const PatternDetection& d, const PatternSpec& pattern, const hw::Intrinsics& intr) {
  return pattern.charuco     ? hw::solve_charuco_pose(d.coded, pattern.coded, intr)
         : pattern.aprilgrid ? hw::solve_aprilgrid_pose(d.coded, pattern.tags, intr)
         : pattern.apriltag  ? hw::solve_apriltag_pose(d.corners.corners, pattern.tag, intr)
         : pattern.circles   ? hw::solve_planar_pose(hw::circle_grid_points(pattern.grid), d.corners.corners, intr,
                                                     cv::SOLVEPNP_ITERATIVE)
                             : hw::solve_target_pose(d.corners.corners, pattern.board, intr);
}

void store_points(SessionFrame& f, const PatternDetection& d, bool flipped) {
  if (d.coded.found()) {
    f.corners = corners_of(d.coded.corners);
    f.corner_ids = d.coded.ids;
  } else {
    f.corners = corners_of(flipped ? hw::flipped_corners(d.corners.corners) : d.corners.corners);
    f.corner_ids.clear();
  }
}

std::vector<FrameDetectionInfo> detect_session(Session& s, const fs::path& session_dir, bool recalibrate, bool quiet) {
  const PatternSpec pattern = pattern_of(s);
  const std::size_t n = s.frames.size();
  std::vector<FrameDetectionInfo> info(n);
  std::vector<PatternDetection> found(n);
  const bool have_k = s.camera && s.camera->K[0] > 0 && s.camera->K[4] > 0;
  if ((!have_k || recalibrate) && pattern.apriltag) {
    throw Failure(exit_bad_input,
                  "an AprilTag target needs the session's camera intrinsics (camera.K): a single tag's 4 corners "
                  "cannot calibrate a lens (--calibrate-intrinsics needs a board or a grid)");
  }
  const std::optional<hw::Intrinsics> given = have_k ? std::optional(intrinsics_of(*s.camera)) : std::nullopt;
  cv::Size size(0, 0);
  ProgressPrinter progress("hec detect");
  const auto detect_all = [&](const hw::Intrinsics* intrinsics, const char* stage) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!quiet) progress(stage, static_cast<double>(i) / static_cast<double>(n));
      SessionFrame& f = s.frames[i];
      info[i] = {};
      found[i] = {};
      if (!f.image) {
        info[i].reason = "frame has no image";
        continue;
      }
      const fs::path path = session_dir / *f.image;
      const cv::Mat img = cv::imread(path.string(), cv::IMREAD_GRAYSCALE);
      if (img.empty()) {
        info[i].reason = fmt::format("cannot read image {}", path.string());
        continue;
      }
      if (size.width == 0) size = img.size();
      if (img.size() != size) {
        info[i].reason = fmt::format("image {} is {}x{}, others are {}x{}", path.string(), img.cols, img.rows,
                                     size.width, size.height);
        continue;
      }
      found[i] = detect_pattern(img, pattern, intrinsics);
      if (!found[i].found()) info[i].reason = found[i].reason;
    }
  };
  detect_all(given ? &*given : nullptr, "corners");
  if (!have_k || recalibrate) {
    // calibrateCamera on every view found: a whole board's points, or a coded board's corners by
    // their numbers (any part of it).
    const std::vector<cv::Point3f> points = hw::as_cv_points(target_points(*s.target));  // (by number)
    const auto calibrate = [&](const char* pass) {
      std::vector<std::vector<cv::Point3f>> object_sets;
      std::vector<std::vector<cv::Point2f>> image_sets;
      for (const auto& d : found) {
        if (d.coded.found()) {
          std::vector<cv::Point3f> seen;
          for (const int id : d.coded.ids) seen.push_back(points[std::size_t(id)]);
          object_sets.push_back(std::move(seen));
          image_sets.push_back(d.coded.corners);
        } else if (d.corners.found()) {
          object_sets.push_back(points);
          image_sets.push_back(d.corners.corners);
        }
      }
      if (image_sets.size() < 3) {
        throw Failure(exit_cannot_calibrate,
                      fmt::format("intrinsic calibration needs the pattern in at least 3 images, found in {}",
                                  image_sets.size()));
      }
      hw::Intrinsics in;
      const double rms = hw::calibrate_intrinsics(object_sets, image_sets, size, in);
      s.camera = camera_info_of(in);
      if (!quiet) {
        fmt::print(stderr,
                   "hec detect: intrinsics from {} images{}: fx {:.2f} fy {:.2f} cx {:.2f} cy {:.2f}, rms {:.3f} px\n",
                   image_sets.size(), pass, in.K(0, 0), in.K(1, 1), in.K(0, 2), in.K(1, 2), rms);
      }
      return in;
    };
    const hw::Intrinsics first = calibrate("");
    if (pattern.partial_views()) {
      // A coded board's detector uses the intrinsics (markers matched to the board with them, an
      // AprilGrid found in the undistorted image): found again with the first estimate, and the
      // lens calibrated again on those corners.
      detect_all(&first, "corners with the estimated lens");
      calibrate(" (corners found again with the first estimate)");
    }
  }
  const hw::Intrinsics intr = intrinsics_of(*s.camera);
  std::vector<std::optional<Eigen::Matrix4d>> cams(n);
  std::vector<Eigen::Matrix4d> hands(n);
  const std::vector<Observation> robot = observations(s);  // the hand poses (a robot stream at offset 0)
  for (std::size_t i = 0; i < n; ++i) {
    hands[i] = matrix_of(robot[i].base_T_hand);
    if (!found[i].found()) continue;
    const hw::TargetPose p = pose_of_pattern(found[i], pattern, intr);
    if (!p.camera_T_target) {
      info[i].reason = p.reason;
      continue;
    }
    cams[i] = p.camera_T_target;
    info[i].found = true;
    info[i].reprojection_rms_px = p.reprojection_rms_px;
  }
  // A chessboard's frame (or a symmetric circle grid's) can flip by 180 degrees between images; a
  // tag's or marker's id, a marked origin or an asymmetric layout fixes it.
  if (pattern.ambiguous()) {
    for (std::size_t k : hw::orient_by_motion(cams, hands, s.setup == Setup::eye_in_hand, pattern.board)) {
      info[k].flipped_by_motion = true;
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    s.frames[i].camera_T_target = cams[i] ? std::optional<Pose>(pose_of(*cams[i])) : std::nullopt;
    // The image points in the order of the target frame the pose refers to (flipped with it); a
    // ChArUco view's with the numbers of its corners.
    store_points(s.frames[i], found[i], info[i].flipped_by_motion);
    set_detection_extra(s.frames[i], info[i]);
  }
  if (!quiet) progress("corners", 1.0);
  return info;
}

namespace {

struct DetectArgs {
  std::string input, output;
  bool recalibrate = false;
};

void run(const DetectArgs& a) {
  Session s = load_session(a.input);
  const fs::path in_dir = fs::absolute(a.input).parent_path();
  const fs::path out_dir = fs::absolute(a.output).parent_path();
  const auto info = detect_session(s, in_dir, a.recalibrate);
  // Image paths stay valid next to the output file.
  for (auto& f : s.frames) {
    if (f.image && in_dir != out_dir) f.image = fs::relative(in_dir / *f.image, out_dir).generic_string();
  }
  write_file_atomic(a.output, to_json(s));
  std::size_t found = 0;
  for (std::size_t i = 0; i < info.size(); ++i) {
    if (info[i].found) {
      ++found;
    } else {
      fmt::print(stderr, "hec detect: frame {}: {}\n", s.frames[i].index, info[i].reason);
    }
    if (info[i].flipped_by_motion) {
      fmt::print(stderr, "hec detect: frame {}: corner order turned by 180 degrees to match the robot motion\n",
                 s.frames[i].index);
    }
  }
  fmt::print(stderr, "hec detect: wrote {} (pattern found in {} of {} frames)\n", a.output, found, info.size());
}

}  // namespace

void add_detect_command(CLI::App& app) {
  auto args = std::make_shared<DetectArgs>();
  auto* c = app.add_subcommand(
      "detect",
      "Find the chessboard, AprilTag, ChArUco board or circle grid in the session's images: camera_T_target (and "
      "intrinsics)");
  c->add_option("session", args->input, "Session file with images")->required();
  c->add_option("-o,--output", args->output, "Session file to write")->required();
  c->add_flag("--calibrate-intrinsics", args->recalibrate, "Estimate the intrinsics even if the session has them");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
