// `hec calibrate SESSION`: the robust pipeline of Schmidt et al. 2003 and a readable report.
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <numbers>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../support.hpp"

namespace hec::cli {
namespace {

struct CalibrateArgs {
  std::string session_path;
  std::string method = "robust";
  CalibrationOptions options;
  std::size_t pair_count = 0;
  double ransac_rotation = 0, ransac_translation = 0;
  bool json = false, no_refine = false, frames_table = false;
  std::string output;
  std::string tolerance;
  std::string time_offset = "auto";
  double max_offset = 1.0, max_gap = 0;
  std::string criterion = "pose", robot_accuracy = "auto";
  bool refine_intrinsics = false;
  bool no_input_check = false;
};

/// --criterion, --robot-accuracy and --refine-intrinsics as a request (choose_criterion in
/// hec.session decides what the session gives).
CriterionRequest criterion_request(const CalibrateArgs& a, const Session& s) {
  CriterionRequest r;
  if (a.criterion == "pose")
    r.kind = CriterionRequest::Kind::pose;
  else if (a.criterion == "image")
    r.kind = CriterionRequest::Kind::image;
  else if (a.criterion == "auto")
    r.kind = CriterionRequest::Kind::automatic;
  else
    throw Failure(exit_usage, "--criterion: expected auto, pose or image, got \"" + a.criterion + "\"");
  if (r.kind == CriterionRequest::Kind::pose && a.refine_intrinsics)
    throw Failure(exit_usage, "--refine-intrinsics needs the image criterion, not --criterion pose");
  if (a.robot_accuracy == "exact") {
    r.robot_accuracy = PoseAccuracy{0, 0};
  } else if (a.robot_accuracy != "auto") {
    const RotationLength v = parse_rotation_length(a.robot_accuracy, "--robot-accuracy", s.length_unit);
    r.robot_accuracy = PoseAccuracy{v.rotation_deg, v.length};
  }
  r.refine_intrinsics = a.refine_intrinsics;
  return r;
}

/// "auto" or seconds.
std::optional<double> parse_time_offset(const std::string& text) {
  if (text == "auto") return std::nullopt;
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v))
    throw Failure(exit_usage, "--time-offset: expected auto or seconds (e.g. 0.035), got \"" + text + "\"");
  return v;
}

std::string index_list(const std::vector<int>& v) {
  if (v.empty()) return "none";
  return fmt::format("{}", fmt::join(v, ", "));
}

void print_report(const Session& s, const std::string& path, const CalibrationResult& r, const CalibrationOptions& o,
                  bool frames_table) {
  const std::string& u = s.length_unit;
  fmt::print("Session {}: {} frames, {}, lengths in {}\n", path, s.frames.size(), to_string(s.setup), u);
  std::string sel =
      o.pair_count ? fmt::format("{} pairs", *o.pair_count) : fmt::format("{:g} % of the pairs", o.pair_fraction * 100);
  fmt::print("Method {}: camera rotation angles {:g}-{:g} deg, {}, seed {}, refinement {}\n\n", to_string(o.method),
             o.min_angle_deg, o.max_angle_deg, sel, o.seed, o.refine ? "on" : "off");
  const bool in_hand = r.setup == Setup::eye_in_hand;
  fmt::print("{} ({}):\n", x_name(r.setup),
             in_hand ? "camera pose in the hand frame" : "camera pose in the robot base frame");
  fmt::print("{}", describe_pose(r.X, u, "  "));
  fmt::print("\n{} (by-product, {}):\n", y_name(r.setup),
             in_hand ? "target pose in the robot base frame" : "target pose in the hand frame");
  fmt::print("  quaternion (w x y z)   {:.9f} {:.9f} {:.9f} {:.9f}\n", r.Y.q.canonical().w, r.Y.q.canonical().x,
             r.Y.q.canonical().y, r.Y.q.canonical().z);
  fmt::print("  translation [{}]{:<{}} {:.6f} {:.6f} {:.6f}\n\n", u, "", 8 - u.size(), r.Y.t.x(), r.Y.t.y(), r.Y.t.z());
  fmt::print("Frames:   {} used; {} rejected as pose spikes: {}; {} skipped (no camera pose): {}\n",
             r.frames_used.size(), r.frames_rejected.size(), index_list(r.frames_rejected), r.frames_skipped.size(),
             index_list(r.frames_skipped));
  fmt::print(
      "Motions:  {} relative motions, {} in the angle range, {} movement pairs selected, {} motions selected, {} "
      "inliers\n",
      r.motions_total, r.motions_preselected, r.pairs_selected, r.motions_selected, r.motions_inlier);
  if (r.time_offset) {
    const auto& t = *r.time_offset;
    if (t.estimated)
      fmt::print(
          "Time offset: {:.3f} ms{} (the image stamped t shows the robot at t + offset; from the angular speeds "
          "{:.1f} ms, rank correlation {:.3f}, then refined with {})\n",
          t.seconds * 1e3, t.uncertainty ? fmt::format(" +- {:.3f} ms (1 sigma)", *t.uncertainty * 1e3) : "",
          t.coarse_seconds * 1e3, t.correlation_peak, x_name(r.setup));
    else
      fmt::print("Time offset: {:.3f} ms (given)\n", t.seconds * 1e3);
    if (!r.frames_uncovered.empty())
      fmt::print("          {} frames outside the robot stream or in its gaps (skipped): {}\n",
                 r.frames_uncovered.size(), index_list(r.frames_uncovered));
  }
  fmt::print("Condition number {:.4g} (singular values {:.4g})\n", r.condition_number,
             fmt::join(r.singular_values, ", "));
  fmt::print("Residuals (RMS over the inlier motions): rotation {:.4f} deg, translation {:.4f} {}\n",
             r.rotation_rms_deg, r.translation_rms, u);
  if (r.uncertainty)
    fmt::print(
        "Uncertainty of {} (1 sigma, from the {} residuals): rotation {:.4f} deg, translation {:.4f} {} "
        "(x {:.4f}, y {:.4f}, z {:.4f})\n",
        x_name(r.setup), r.image ? "corner" : "frame", r.uncertainty->rotation_deg, r.uncertainty->translation, u,
        r.uncertainty->translation_xyz.x(), r.uncertainty->translation_xyz.y(), r.uncertainty->translation_xyz.z());
  if (s.ground_truth) {
    const Pose& truth = s.ground_truth->X;
    fmt::print("Against the session's ground truth: rotation {:.4f} deg, translation {:.4f} {}, |dq| {:.6f}\n",
               angle_between(r.X.q, truth.q) * 180.0 / std::numbers::pi, (r.X.t - truth.t).norm(), u,
               difference_norm(r.X.q, truth.q));
  }
  if (r.image) {
    const auto& f = *r.image;
    std::vector<int> off;
    for (const auto& e : f.frames)
      if (e.inconsistent) off.push_back(e.index);
    fmt::print(
        "Criterion: image (reprojection of {} corners in {} frames): RMS {:.3f} px, robust scale {:.3f} px; hand "
        "corrections with the robot's accuracy {} {:.4f} deg, {:.4f} {}\n",
        f.corners, f.frames.size(), f.rms_px, f.robust_scale_px,
        f.robot_accuracy_estimated ? "estimated from the corners at" : "given as", f.robot_accuracy.rotation_deg,
        f.robot_accuracy.translation, u);
    if (!off.empty())
      fmt::print("          frames whose corners do not fit (RMS above 3 robust scales): {}\n", index_list(off));
    if (!f.frames_without_corners.empty())
      fmt::print("          frames kept without corners (not in the image fit): {}\n",
                 index_list(f.frames_without_corners));
    if (f.intrinsics) {
      const auto& v = *f.intrinsics;
      fmt::print("Intrinsics refined: fx {:.3f}, fy {:.3f}, cx {:.3f}, cy {:.3f}; distortion {:.6g}", v[0], v[1], v[2],
                 v[3], fmt::join(std::vector<double>(v.begin() + 4, v.end()), " "));
      if (f.intrinsics_sigma)
        fmt::print(" (1 sigma: fx {:.3f}, fy {:.3f}, cx {:.3f}, cy {:.3f})", (*f.intrinsics_sigma)[0],
                   (*f.intrinsics_sigma)[1], (*f.intrinsics_sigma)[2], (*f.intrinsics_sigma)[3]);
      fmt::print("\n");
    }
  } else {
    fmt::print("Criterion: pose (the frames' camera poses){}\n",
               r.image_fallback.empty() ? "" : fmt::format("; {}", r.image_fallback));
  }
  fmt::print("\n{}", describe_quality(r.quality, r.setup, u, path));
  if (frames_table && !r.frame_errors.empty()) {
    fmt::print("\n{:>6} {:>9} {:>10} {:>9} {:>10}\n", "frame", "status", "|dq|", "rot deg", fmt::format("trans {}", u));
    for (const FrameError& e : r.frame_errors)
      fmt::print("{:>6} {:>9} {:>10.6f} {:>9.4f} {:>10.4f}\n", e.index, e.rejected ? "rejected" : "used",
                 e.difference_norm, e.rotation_deg, e.translation);
  }
}

void run(const CalibrateArgs& a_in) {
  CalibrateArgs a = a_in;
  const auto method = method_from_string(a.method);
  if (!method)
    throw Failure(exit_usage,
                  "--method: unknown method \"" + a.method + "\" (robust, best-pairs, all-pairs, temporal)");
  a.options.method = *method;
  if (a.options.min_angle_deg >= a.options.max_angle_deg)
    throw Failure(exit_usage, fmt::format("--min-angle {:g} must be below --max-angle {:g}", a.options.min_angle_deg,
                                          a.options.max_angle_deg));
  if (a.pair_count > 0) a.options.pair_count = a.pair_count;
  if (a.ransac_rotation > 0) a.options.ransac_rotation_threshold_deg = a.ransac_rotation;
  if (a.ransac_translation > 0) a.options.ransac_translation_threshold = a.ransac_translation;
  a.options.refine = !a.no_refine;
  a.options.diagnosis.enabled = !a.no_input_check;

  const Session s = load_session(a.session_path);
  a.options.tolerance = default_tolerance(s.length_unit);
  if (!a.tolerance.empty()) {
    const auto t = parse_rotation_length(a.tolerance, "--tolerance", s.length_unit);
    a.options.tolerance = {t.rotation_deg, t.length, s.length_unit};
  }
  const std::optional<double> offset = parse_time_offset(a.time_offset);
  ProgressPrinter progress;
  if (offset && s.robot_stream.empty())
    throw Failure(exit_usage,
                  "--time-offset: " + a.session_path + " has no robot_stream (its frames hold their own hand poses)");
  StreamOptions so;
  so.time_offset = offset;
  so.max_offset = a.max_offset;
  if (a.max_gap > 0) so.max_gap = a.max_gap;
  std::string criterion_note;
  const CriterionRequest request = criterion_request(a, s);
  a.options.image =
      choose_criterion(s, request, criterion_note,
                       a.refine_intrinsics && a.criterion != "image" ? "--refine-intrinsics" : "--criterion image");
  CalibrationResult r;
  try {
    r = calibrate_session(s, a.options, so, progress.callback());
  } catch (const CalibrationError& e) {
    throw cannot_calibrate(e, a.session_path, a.json);
  }
  if (!criterion_note.empty()) r.image_fallback = criterion_note;
  const std::string json = result_to_json(r, s.length_unit, a.options, a.session_path);
  if (!a.output.empty()) write_file_atomic(a.output, json);
  if (a.json)
    fmt::print("{}", json);
  else
    print_report(s, a.session_path, r, a.options, a.frames_table);
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  auto* c = app.add_subcommand("calibrate",
                               "Calibrate a session: robust pipeline (pre-selection, best pairs, RANSAC, refinement)");
  c->add_option("session", args->session_path, "Session file (hec-session JSON)")->required();
  c->add_option("--method", args->method, "robust | best-pairs | all-pairs | temporal")->capture_default_str();
  c->add_option("--min-angle", args->options.min_angle_deg, "Pre-selection: smallest camera rotation angle [deg]")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  c->add_option("--max-angle", args->options.max_angle_deg, "Pre-selection: largest camera rotation angle [deg]")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  c->add_option("--pair-fraction", args->options.pair_fraction,
                "Fraction of movement pairs kept by best-pairs selection")
      ->check(CLI::Range(1e-9, 1.0))
      ->capture_default_str();
  c->add_option("--pair-count", args->pair_count, "Number of movement pairs kept (wins over --pair-fraction)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000000}));
  c->add_option("--ransac-rotation", args->ransac_rotation, "RANSAC rotation threshold [deg] (default: from the data)")
      ->check(CLI::PositiveNumber);
  c->add_option("--ransac-translation", args->ransac_translation,
                "RANSAC translation threshold [session unit] (default: from the data)")
      ->check(CLI::PositiveNumber);
  c->add_option("--ransac-confidence", args->options.ransac_confidence, "RANSAC confidence")
      ->check(CLI::Range(1e-6, 0.999999))
      ->capture_default_str();
  c->add_option("--seed", args->options.seed, "RANSAC random seed")->capture_default_str();
  c->add_option("--tolerance", args->tolerance,
                "Verdict tolerance ROT_DEG,LENGTH: good when 3 sigma is within it; LENGTH in the session's unit or "
                "with mm/m (default 0.1,1mm)");
  c->add_option("--time-offset", args->time_offset,
                "Robot stream: auto (estimate it) or SECONDS: the image stamped t was taken at robot time t + offset")
      ->capture_default_str();
  c->add_option("--max-offset", args->max_offset, "Robot stream: search the offset within +-SECONDS")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  c->add_option("--max-gap", args->max_gap,
                "Robot stream: largest gap to interpolate across [s] (default 5 stream periods)")
      ->check(CLI::PositiveNumber);
  c->add_option("--criterion", args->criterion,
                "What the refinement fits: pose (the frames' camera poses), image (the reprojection of every "
                "corner, from the pose result; needs corners, target and intrinsics), or auto (image when the "
                "session has them)")
      ->capture_default_str();
  c->add_option("--robot-accuracy", args->robot_accuracy,
                "Image criterion: the robot's pose accuracy ROT_DEG,LENGTH (1 sigma per axis), exact, or auto "
                "(estimated from the corners)")
      ->capture_default_str();
  c->add_flag("--refine-intrinsics", args->refine_intrinsics,
              "Image criterion: also refine focal lengths, principal point and distortion");
  c->add_flag("--no-refine", args->no_refine, "Skip the non-linear refinement");
  c->add_flag("--no-input-check", args->no_input_check,
              "Skip the input doctor (the check of the session's conventions, units and pairing before the solve)");
  c->add_flag("--json", args->json, "Print the result as JSON (docs/session-format.md) instead of the report");
  c->add_flag("--frames", args->frames_table, "Add the per-frame error table to the report");
  c->add_option("-o,--output", args->output, "Also write the result JSON to this file");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
