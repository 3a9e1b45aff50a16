// `hec evaluate SESSION RESULT_OR_TRUTH`: per-frame errors of a calibration (Schmidt et al. 2003,
// Table 1: difference-quaternion norm, Euler angles, translation) and the Fig. 2 series
// (error of the relative motion from the previous frame).
#include <fmt/core.h>
#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../support.hpp"

namespace hec::cli {
namespace {

struct EvaluateArgs {
  std::string session_path, reference_path, csv;
};

/// Predicted camera_T_target of a frame from X and Y.
Pose predict(Setup setup, const Pose& X, const Pose& Y, const Pose& base_T_hand) {
  return setup == Setup::eye_in_hand ? X.inverse() * base_T_hand.inverse() * Y : X.inverse() * base_T_hand * Y;
}

/// Y from X, averaged over the frames (quaternions sign-aligned to the first, then normalised).
std::optional<Pose> estimate_Y(const std::vector<Observation>& frames, Setup setup, const Pose& X) {
  Quat sum = Quat::zero();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::optional<Quat> first;
  int n = 0;
  for (const auto& f : frames) {
    if (!f.camera_T_target) continue;
    const Pose Yi = setup == Setup::eye_in_hand ? f.base_T_hand * X * *f.camera_T_target
                                                : f.base_T_hand.inverse() * X * *f.camera_T_target;
    if (!first) first = Yi.q;
    sum = sum + (first->dot(Yi.q) < 0 ? -Yi.q : Yi.q);
    t += Yi.t;
    ++n;
  }
  if (n == 0) return std::nullopt;
  return Pose{sum.normalized(), t / n};
}

struct Row {
  int index = 0;
  bool has_camera = false;
  double dq = 0, roll = 0, pitch = 0, yaw = 0, rot = 0, trans = 0;
  std::optional<double> rel_rot, rel_trans;
};

void run(const EvaluateArgs& a) {
  const Session s = load_session(a.session_path);
  const std::string ref_text = read_file(a.reference_path);
  Pose X;
  std::optional<Pose> Y;
  std::string ref_unit;
  std::string source;
  double time_offset = 0;  // robot stream: the result's (or the simulation's) offset
  try {
    if (ref_text.find("\"hec-session\"") != std::string::npos) {
      const Session truth = parse_session(ref_text);
      if (!truth.ground_truth)
        throw Failure(exit_bad_input, a.reference_path + ": ground_truth: missing (a session used as truth needs it)");
      if (truth.setup != s.setup)
        throw Failure(exit_bad_input, a.reference_path + ": setup: differs from the session's");
      X = truth.ground_truth->X;
      Y = truth.ground_truth->Y;
      time_offset = truth.ground_truth->time_offset.value_or(0);
      ref_unit = truth.length_unit;
      source = "ground truth";
    } else {
      const ResultTransforms r = parse_result(ref_text);
      if (r.setup != s.setup) throw Failure(exit_bad_input, a.reference_path + ": setup: differs from the session's");
      X = r.X;
      Y = r.Y;
      time_offset = r.time_offset.value_or(0);
      ref_unit = r.length_unit;
      source = "calibration result";
    }
  } catch (const SessionError& e) {
    throw Failure(exit_bad_input, a.reference_path + ": " + e.what());
  }
  const double k = metres_per_unit(ref_unit) / metres_per_unit(s.length_unit);
  X = X.scaled(k);
  if (Y) Y = Y->scaled(k);
  const std::vector<Observation> frames = observations(s, time_offset);
  if (!Y) Y = estimate_Y(frames, s.setup, X);
  if (!Y) throw Failure(exit_cannot_calibrate, a.session_path + ": no frame has a camera pose");

  std::vector<Row> rows;
  std::optional<Pose> prev_meas, prev_pred;
  for (const auto& f : frames) {
    Row r;
    r.index = f.index;
    r.has_camera = f.camera_T_target.has_value();
    if (f.camera_T_target) {
      const Pose& meas = *f.camera_T_target;
      const Pose pred = predict(s.setup, X, *Y, f.base_T_hand);
      r.dq = difference_norm(meas.q, pred.q);
      const Eigen::Vector3d e = euler_difference_deg(meas.q, pred.q);
      r.roll = e.x();
      r.pitch = e.y();
      r.yaw = e.z();
      r.rot = angle_between(meas.q, pred.q) / deg;
      r.trans = (meas.t - pred.t).norm();
      if (prev_meas) {
        // Motion of the camera from the previous frame: camera_prev_T_camera.
        const Pose bm = *prev_meas * meas.inverse(), bp = *prev_pred * pred.inverse();
        r.rel_rot = angle_between(bm.q, bp.q) / deg;
        r.rel_trans = (bm.t - bp.t).norm();
      }
      prev_meas = meas;
      prev_pred = pred;
    }
    rows.push_back(r);
  }

  const std::string& u = s.length_unit;
  std::string csv = fmt::format(
      "index,has_camera_pose,difference_norm,roll_deg,pitch_deg,yaw_deg,rotation_deg,translation_{0},"
      "relative_rotation_deg,relative_translation_{0}\n",
      u);
  for (const Row& r : rows) {
    if (!r.has_camera) {
      csv += fmt::format("{},0,,,,,,,,\n", r.index);
      continue;
    }
    csv += fmt::format("{},1,{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{},{}\n", r.index, r.dq, r.roll, r.pitch,
                       r.yaw, r.rot, r.trans, r.rel_rot ? fmt::format("{:.17g}", *r.rel_rot) : "",
                       r.rel_trans ? fmt::format("{:.17g}", *r.rel_trans) : "");
  }
  if (a.csv == "-") {
    fmt::print("{}", csv);
    return;
  }
  if (!a.csv.empty()) write_file_atomic(a.csv, csv);

  fmt::print("Per-frame errors of {} against the {} in {} (lengths in {})\n", a.session_path, source, a.reference_path,
             u);
  fmt::print("measured camera_T_target vs the one predicted from {} and {}\n\n", x_name(s.setup), y_name(s.setup));
  fmt::print("{:>6} {:>10} {:>8} {:>8} {:>8} {:>9} {:>10} {:>10} {:>10}\n", "frame", "|dq|", "roll", "pitch", "yaw",
             "rot deg", fmt::format("trans {}", u), "rel rot", fmt::format("rel {}", u));
  double sum_dq = 0, sum_roll = 0, sum_pitch = 0, sum_yaw = 0, sum_t = 0, sum_rr = 0, sum_rt = 0;
  int n = 0, nr = 0;
  for (const Row& r : rows) {
    if (!r.has_camera) {
      fmt::print("{:>6} {:>10}\n", r.index, "(no camera pose)");
      continue;
    }
    fmt::print("{:>6} {:>10.6f} {:>8.4f} {:>8.4f} {:>8.4f} {:>9.4f} {:>10.4f} {:>10} {:>10}\n", r.index, r.dq, r.roll,
               r.pitch, r.yaw, r.rot, r.trans, r.rel_rot ? fmt::format("{:.4f}", *r.rel_rot) : "-",
               r.rel_trans ? fmt::format("{:.4f}", *r.rel_trans) : "-");
    sum_dq += r.dq, sum_roll += r.roll, sum_pitch += r.pitch, sum_yaw += r.yaw, sum_t += r.trans, ++n;
    if (r.rel_rot) sum_rr += *r.rel_rot, sum_rt += *r.rel_trans, ++nr;
  }
  if (n > 0) {
    fmt::print(
        "\nmean over {} frames (Table 1): |dq| {:.5f}, Euler |roll| {:.4f} |pitch| {:.4f} |yaw| {:.4f} deg, "
        "translation {:.4f} {}\n",
        n, sum_dq / n, sum_roll / n, sum_pitch / n, sum_yaw / n, sum_t / n, u);
  }
  if (nr > 0)
    fmt::print("mean relative-motion error (Fig. 2): rotation {:.4f} deg, translation {:.4f} {}\n", sum_rr / nr,
               sum_rt / nr, u);
}

}  // namespace

void add_evaluate_command(CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  auto* c =
      app.add_subcommand("evaluate", "Per-frame errors (Table 1) and relative-motion errors (Fig. 2) of a calibration");
  c->add_option("session", args->session_path, "Session file")->required();
  c->add_option("result_or_truth", args->reference_path,
                "Result of `hec calibrate --json`, or a session whose ground_truth is used")
      ->required();
  c->add_option("--csv", args->csv, "Also write the table as CSV to this file ('-': print only the CSV)");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
