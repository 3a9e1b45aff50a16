// `hec next-pose SESSION`: the robot pose to record next (hec.guidance), as a pose, a predicted
// uncertainty and an instruction an operator can follow.
#include <fmt/core.h>
#include <memory>
#include <optional>
#include <string>

#include "commands.hpp"
#include "../request_options.hpp"

namespace hec::cli {
namespace {

struct NextPoseArgs {
  std::string session_path;
  RequestArguments request;  // the verdict's tolerance, working points and a prior (hec.session's request)
  bool json = false;
  std::string max_step, fulcrum = "auto", target_point;
  double fulcrum_tolerance_mm = 2;
  int candidates = 3000;
  int trocar_frames = 0;
  unsigned seed = 1;
  std::size_t alternatives = 4;
};

void print_uncertainty(const char* label, const std::optional<CalibrationResult::Uncertainty>& u,
                       const std::string& unit) {
  if (u)
    fmt::print("{}: rotation {:.4f} deg, translation {:.4f} {} (1 sigma)\n", label, u->rotation_deg, u->translation,
               unit);
  else
    fmt::print("{}: not known yet\n", label);
}

/// The predicted accuracy at the working points (--point).
void print_points(const char* indent, const std::vector<PointUncertainty>& points, const std::string& unit) {
  for (const auto& p : points)
    fmt::print("{}at the working point {}: {:.4f} {} (1 sigma)\n", indent, describe_point(p.point, " " + unit), p.sigma,
               unit);
}

void run(const NextPoseArgs& a) {
  const CalibrationRequest request = request_from_arguments(a.request, a.session_path);
  const Session s = load_session(a.session_path);
  const std::string& unit = s.length_unit;
  CalibrationOptions cal;
  try {
    cal = resolved_options(s, request);
  } catch (const RequestError& e) {
    throw request_failure(e, a.session_path);
  }
  GuidanceOptions g = guidance_options_for(s, a.fulcrum, a.target_point, a.fulcrum_tolerance_mm);
  if (!a.max_step.empty()) {
    const auto m = parse_rotation_length(a.max_step, "--max-step", unit);
    g.max_step = StepLimit{m.rotation_deg, m.length};
  }
  g.candidates = a.candidates;
  g.trocar_reference_frames = a.trocar_frames;
  g.seed = a.seed;
  g.alternatives = a.alternatives;

  // A misread session's motions are not the robot's: no pose advice until the input is fixed.
  const InputDiagnosis doctor = diagnose_input(observations(s), s.setup, diagnosis_options(s));
  if (doctor.alarming()) {
    const CalibrationError e(CalibrationError::Kind::invalid_input, "the session looks misread", doctor.findings);
    if (a.json) {
      fmt::print("{}", calibration_error_to_json(e, a.session_path));
    } else {
      fmt::print("Session {}: {} frames, {}, lengths in {}\n", a.session_path, s.frames.size(), to_string(s.setup),
                 unit);
      QualityReport q;
      for (const auto& f : doctor.findings) q.findings.push_back(quality_finding(f));
      fmt::print("{}", describe_findings(q, a.session_path));
    }
    throw Failure(exit_cannot_calibrate, "no next pose: " + describe_calibration_error(e, a.session_path));
  }
  cal.diagnosis.enabled = false;  // (checked above)
  const NextPose n = suggest_next_pose(observations_at_estimated_offset(s, cal), s.setup, cal, g);
  if (a.json) {
    fmt::print("{}", next_pose_to_json(n, s.setup, unit));
    return;
  }
  fmt::print("Session {}: {} frames, {}, lengths in {}\n", a.session_path, s.frames.size(), to_string(s.setup), unit);
  if (n.current) {
    fmt::print("{}", describe_quality(n.current->quality, s.setup, unit));
  }
  print_uncertainty("Now", n.current ? n.current->uncertainty : std::nullopt, unit);
  if (n.fulcrum)
    fmt::print(
        "Trocar point ({}): ({:.2f}, {:.2f}, {:.2f}) {} in the base frame; the recorded shaft lines pass it within "
        "{:.3g} {} RMS\n",
        n.fulcrum->given ? "given" : "found in the session", n.fulcrum->point.x(), n.fulcrum->point.y(),
        n.fulcrum->point.z(), unit, n.fulcrum->rms_distance, unit);
  if (n.fulcrum && n.fulcrum->reference_frames > 0)
    fmt::print(
        "  frames recorded at suggestions pass the estimate by construction and cannot pin it down: the suggestions "
        "rely on the first {} frames (--trocar-frames), which know it to {:.3g} {} (1 sigma, worst direction), and "
        "keep the shaft within the trocar tolerance of wherever they allow the point to be (give --fulcrum x,y,z "
        "when the point is measured)\n",
        n.fulcrum->reference_frames, n.fulcrum->reference_point_sigma, unit);
  else if (n.fulcrum && n.fulcrum->point_sigma > 0)
    fmt::print(
        "  known to {:.3g} {} (1 sigma) along {}: steps are limited to {:.3g} deg of rotation until a pose out of "
        "the recorded plane pins it down (or give --fulcrum x,y,z)\n",
        n.fulcrum->point_sigma, unit, describe_direction(n.fulcrum->uncertain_direction), n.step_limit.rotation_deg);
  if (n.basis != "information") fmt::print("Generic suggestion: {}\n", n.generic_reason);
  const PoseSuggestion& best = n.suggestions.front();
  fmt::print("\nNext pose, base_T_hand:\n{}", describe_pose(best.base_T_hand, unit, "  "));
  print_uncertainty("Predicted after recording it", best.predicted, unit);
  print_points("  ", best.predicted_points, unit);
  fmt::print("\n{}\n", best.instruction);
  if (n.suggestions.size() > 1) {
    fmt::print("\nAlternatives (if the pose above cannot be reached):\n");
    for (std::size_t i = 1; i < n.suggestions.size(); ++i) {
      const auto& s2 = n.suggestions[i];
      fmt::print("  {}. ", i);
      if (s2.predicted)
        fmt::print("predicted {:.4f} deg, {:.4f} {}: ", s2.predicted->rotation_deg, s2.predicted->translation, unit);
      fmt::print("{}\n", s2.instruction);
    }
  }
}

}  // namespace

void add_next_pose_command(CLI::App& app) {
  auto args = std::make_shared<NextPoseArgs>();
  auto* c = app.add_subcommand("next-pose",
                               "The robot pose to record next: largest predicted gain in accuracy, target in view");
  c->add_option("session", args->session_path, "Session file (hec-session JSON)")->required();
  c->add_flag("--json", args->json, "Print the suggestion as JSON (docs/cli.md) instead of the text");
  add_request_options(c, args->request, {"tolerance", "point", "point_tolerance"});
  add_prior_options(c, args->request);
  c->add_option("--max-step", args->max_step,
                "Largest step DEG,LENGTH from the nearest recorded pose (default: the span of the session)");
  c->add_option("--fulcrum", args->fulcrum,
                "auto (find a trocar point in the session) | none | x,y,z (the trocar point in the base frame)")
      ->capture_default_str();
  c->add_option("--fulcrum-tolerance", args->fulcrum_tolerance_mm,
                "RMS distance [mm] within which the recorded hand lines count as passing one point")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  c->add_option("--trocar-frames", args->trocar_frames,
                "How many of the first frames were recorded pivoting about the real trocar, not at suggestions "
                "(default: at least half of them)")
      ->check(CLI::Range(0, 100000000));
  c->add_option("--target-point", args->target_point,
                "Point of the target kept in view, x,y,z in the target frame (default: the board centre)");
  c->add_option("--candidates", args->candidates, "Candidate poses scored")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  c->add_option("--seed", args->seed, "Random seed of the candidates")->capture_default_str();
  c->add_option("--alternatives", args->alternatives, "Further suggestions printed")
      ->check(CLI::Range(0, 50))
      ->capture_default_str();
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
