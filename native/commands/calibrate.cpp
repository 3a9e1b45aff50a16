// `hec calibrate SESSION`: the robust pipeline of Schmidt et al. 2003 and a readable report.
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <numbers>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../request_options.hpp"

namespace hec::cli {
namespace {

struct CalibrateArgs {
  std::string session_path;
  RequestArguments request;  // every field of the calibration request (hec.session)
  bool json = false, frames_table = false;
  std::string output;
};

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
    const bool exact_hand = f.robot_accuracy.rotation_deg == 0 && f.robot_accuracy.translation == 0;
    fmt::print(
        "Criterion: image (reprojection of {} corners in {} frames): RMS {:.3f} px, robust scale {:.3f} px; {}\n",
        f.corners, f.frames.size(), f.rms_px, f.robust_scale_px,
        exact_hand ? std::string("hand poses taken as exact")
                   : fmt::format("hand corrections with the robot's accuracy {} {:.4f} deg, {:.4f} {}",
                                 f.robot_accuracy_estimated ? "estimated from the corners at" : "given as",
                                 f.robot_accuracy.rotation_deg, f.robot_accuracy.translation, u));
    if (f.hand_choice) {
      const auto& h = *f.hand_choice;
      fmt::print(
          "          {}: the session's frames left out are predicted to {:.3f} px with exact hand poses and {:.3f} px "
          "with hand corrections (median over {} frames in {} calibrations), exact better in {} of them (sign test "
          "p = {:.2g}; exact replaces the corrections below 0.05)\n",
          h.exact ? "hand corrections dropped" : "hand corrections kept", h.exact_px, h.corrections_px, h.frames,
          h.folds, h.exact_better, h.p_value);
    }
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
  if (r.criterion_choice) {
    const auto& c = *r.criterion_choice;
    fmt::print(
        "Criterion auto: {}; the session's frames left out are predicted to {:.3f} px by the image criterion and "
        "{:.3f} px by the pose criterion (median over {} frames in {} calibrations), the pose criterion better in {} "
        "of them (sign test p = {:.2g}; it replaces the image criterion below 0.05)\n",
        c.image ? "image" : "pose", c.image_px, c.pose_px, c.frames, c.folds, c.pose_better, c.p_value);
  }
  fmt::print("\n{}", describe_quality(r.quality, r.setup, u, path));
  if (frames_table && !r.frame_errors.empty()) {
    fmt::print("\n{:>6} {:>9} {:>10} {:>9} {:>10}\n", "frame", "status", "|dq|", "rot deg", fmt::format("trans {}", u));
    for (const FrameError& e : r.frame_errors)
      fmt::print("{:>6} {:>9} {:>10.6f} {:>9.4f} {:>10.4f}\n", e.index, e.rejected ? "rejected" : "used",
                 e.difference_norm, e.rotation_deg, e.translation);
  }
}

void run(const CalibrateArgs& a) {
  const CalibrationRequest request = request_from_arguments(a.request, a.session_path);
  const Session s = load_session(a.session_path);
  ProgressPrinter progress;
  CalibrationResult r;
  try {
    r = calibrate_session(s, request, progress.callback());
  } catch (const RequestError& e) {
    throw request_failure(e, a.session_path);
  } catch (const CalibrationError& e) {
    throw cannot_calibrate(e, a.session_path, a.json);
  }
  const std::string json = result_to_json(r, s, request);
  if (!a.output.empty()) write_file_atomic(a.output, json);
  if (a.json)
    fmt::print("{}", json);
  else
    print_report(s, a.session_path, r, resolved_options(s, request), a.frames_table);
}

}  // namespace

void add_calibrate_command(CLI::App& app) {
  auto args = std::make_shared<CalibrateArgs>();
  auto* c = app.add_subcommand("calibrate",
                               "Calibrate a session: robust pipeline (pre-selection, best pairs, RANSAC, refinement)");
  c->add_option("session", args->session_path, "Session file (hec-session JSON)")->required();
  add_request_options(c, args->request);
  add_prior_options(c, args->request);
  c->add_flag("--json", args->json, "Print the result as JSON (docs/session-format.md) instead of the report");
  c->add_flag("--frames", args->frames_table, "Add the per-frame error table to the report");
  c->add_option("-o,--output", args->output, "Also write the result JSON to this file");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
