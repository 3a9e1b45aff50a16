// `hec check RESULT SESSION`: is a stored calibration still valid? The camera re-mounted before
// every operation (Schmidt et al. 2003, section 1): a few new frames tested against the stored
// hand_T_camera at a stated false-alarm rate (hec.remount).
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../support.hpp"

namespace hec::cli {
namespace {

struct CheckArgs {
  std::string result_path, session_path, output;
  double alpha = 0.05;
  std::vector<std::string> points;
  bool json = false;
};

std::string list_or_none(const std::vector<int>& v) {
  return v.empty() ? "none" : fmt::format("{}", fmt::join(v, ", "));
}

void print_report(const CheckArgs& a, const CheckResult& r, const StoredCalibration& stored, std::size_t frames) {
  const std::string& u = stored.length_unit;
  const std::string x(x_name(stored.setup));
  fmt::print("Stored calibration {} ({}, {}), checked against {} ({} frames)\n", a.result_path, x,
             to_string(stored.setup), a.session_path, frames);
  if (!stored.derived.empty()) fmt::print("  (an older result: {})\n", stored.derived);
  fmt::print("Frames: {} used; rejected as pose spikes: {}; skipped (no camera pose): {}\n", r.frames_used.size(),
             list_or_none(r.frames_rejected), list_or_none(r.frames_skipped));
  if (r.X_new) {
    fmt::print(
        "Change of {} the new frames show: rotation {:.3g} deg (1 sigma {:.2g}), translation {:.3g} {} (1 sigma "
        "{:.2g})\n",
        x, r.change.rotation_deg, *r.change.rotation_sigma_deg, r.change.translation, u, *r.change.translation_sigma);
    fmt::print("Test: F = {:.3g} with (6, {}) degrees of freedom, p = {:.2g} (alpha {:g}); noise {:.2f}x the stored\n",
               r.statistic, r.degrees_of_freedom, r.p_value, a.alpha, r.noise_ratio.value_or(0));
  } else {
    fmt::print(
        "Test: the frames do not determine {} alone; their residuals with it: chi-square {:.3g} with {} degrees "
        "of freedom, p = {:.2g} (alpha {:g})\n",
        x, r.statistic, r.degrees_of_freedom, r.p_value, a.alpha);
  }
  for (const auto& p : r.points)
    fmt::print("At the working point ({:g}, {:g}, {:g}) {}: stored accuracy {:.2g} {} (1 sigma){}\n",
               p.stored.point.x(), p.stored.point.y(), p.stored.point.z(), u, p.stored.sigma, u,
               p.change_sigma ? fmt::format("; moved {:.2g} {} (1 sigma {:.2g})", p.change, u, *p.change_sigma) : "");
  fmt::print("\n{}\n", check_sentence(r, stored.setup, u));
}

void run(const CheckArgs& a) {
  if (!(a.alpha > 0 && a.alpha < 1))
    throw Failure(exit_usage, fmt::format("--alpha: must lie in (0, 1), got {:g}", a.alpha));
  CheckOptions options;
  options.alpha = a.alpha;
  for (const auto& p : a.points) options.points.push_back(parse_vector3(p, "--point"));
  StoredCalibration stored;
  try {
    stored = parse_stored_calibration(read_file(a.result_path));
  } catch (const SessionError& e) {
    throw Failure(exit_bad_input, a.result_path + ": " + e.what());
  }
  const Session s = load_session(a.session_path);
  CheckResult r;
  try {
    r = check_session(stored, s, options);
  } catch (const CalibrationError& e) {
    throw Failure(exit_cannot_calibrate, "cannot check: " + a.session_path + ": " + e.what());
  }
  const StoredCalibration shown = in_unit(stored, s.length_unit);
  const std::string json = check_to_json(r, shown, options);
  if (!a.output.empty()) write_file_atomic(a.output, json);
  if (a.json)
    fmt::print("{}", json);
  else
    print_report(a, r, shown, s.frames.size());
  if (!r.consistent) throw Failure(exit_inconsistent, check_sentence(r, shown.setup, shown.length_unit));
}

}  // namespace

void add_check_command(CLI::App& app) {
  auto args = std::make_shared<CheckArgs>();
  auto* c = app.add_subcommand("check",
                               "Check a stored calibration against a few new frames: is it still valid? (exit 0 yes, "
                               "6 no: recalibrate)");
  c->add_option("result", args->result_path, "A hec calibrate --json result (hec calibrate -o)")->required();
  c->add_option("session", args->session_path, "Session with the new frames (3 or more)")->required();
  c->add_option("--alpha", args->alpha, "The test's false-alarm rate (default 0.05)");
  c->add_option("--point", args->points, "A working point X,Y,Z in the camera frame (session unit; repeatable)")
      ->type_name("X,Y,Z")
      ->allow_extra_args(false);
  c->add_flag("--json", args->json, "Print the check as JSON (docs/session-format.md)");
  c->add_option("-o,--output", args->output, "Also write the check's JSON to this file");
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
