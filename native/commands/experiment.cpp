// `hec experiment table1`: a Table-1-like comparison (Schmidt et al. 2003) on simulated
// ALF1-like (55 frames) and ALF2-like (100 frames) sequences: best pairs vs temporal order,
// with and without RANSAC, with and without refinement.
#include <fmt/core.h>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "commands.hpp"
#include "../support.hpp"

import hec.simulate;

namespace hec::cli {
namespace {

struct ExperimentArgs {
  std::string name;
  int seeds = 3;
  unsigned first_seed = 1;
};

struct Config {
  const char* label;
  Method method;
  bool refine;
};

struct Stats {
  int runs = 0, failures = 0;
  double dq = 0, rot_deg = 0, trans = 0, frame_dq = 0, frame_trans = 0, rejected = 0;
  std::string last_failure;
};

void run(const ExperimentArgs& a) {
  if (a.name != "table1") throw Failure(exit_usage, "experiment: unknown experiment \"" + a.name + "\" (table1)");
  const Config configs[] = {
      {"temporal order", Method::temporal, false},    {"temporal order + refinement", Method::temporal, true},
      {"best pairs", Method::best_pairs, false},      {"best pairs + refinement", Method::best_pairs, true},
      {"best pairs + RANSAC", Method::robust, false}, {"best pairs + RANSAC + refinement", Method::robust, true},
  };
  const struct {
    const char* name;
    int frames;
  } sequences[] = {{"ALF1-like", 55}, {"ALF2-like", 100}};
  ProgressPrinter progress;
  const int total = 2 * a.seeds * 6;
  int done = 0;
  fmt::print(
      "Table-1-like comparison on simulated endoscope sequences (Schmidt et al. 2003), {} seed(s) each, lengths in "
      "mm.\n",
      a.seeds);
  fmt::print(
      "Error of X = hand_T_camera against the simulated truth, and mean per-frame error of the predicted camera "
      "pose.\n");
  for (const auto& seq : sequences) {
    std::vector<Stats> stats(6);
    for (int k = 0; k < a.seeds; ++k) {
      const SimulatedSession sim = simulate(alf_like_options(seq.frames, a.first_seed + static_cast<unsigned>(k)));
      for (std::size_t c = 0; c < 6; ++c) {
        progress(fmt::format("{} {}", seq.name, configs[c].label), double(done++) / total);
        CalibrationOptions o;
        o.method = configs[c].method;
        o.refine = configs[c].refine;
        Stats& st = stats[c];
        try {
          const CalibrationResult r = calibrate(sim.frames, sim.setup, o);
          st.runs++;
          st.dq += difference_norm(r.X.q, sim.hand_T_camera.q);
          st.rot_deg += angle_between(r.X.q, sim.hand_T_camera.q) / deg;
          st.trans += (r.X.t - sim.hand_T_camera.t).norm();
          st.rejected += double(r.frames_rejected.size());
          double fdq = 0, ft = 0;
          int n = 0;
          for (const FrameError& e : r.frame_errors) {
            if (e.rejected) continue;
            fdq += e.difference_norm;
            ft += e.translation;
            ++n;
          }
          if (n > 0) st.frame_dq += fdq / n, st.frame_trans += ft / n;
        } catch (const CalibrationError& e) {
          st.failures++;
          st.last_failure = e.what();
        }
      }
    }
    fmt::print("\n{} ({} frames, {:g} % of the frames with robot pose spikes)\n", seq.name, seq.frames,
               alf_like_options(seq.frames, a.first_seed).spike_fraction * 100);
    fmt::print("{:<34} {:>10} {:>9} {:>9} {:>11} {:>11} {:>9}\n", "method", "|dq| X", "rot deg", "trans mm",
               "frame |dq|", "frame mm", "rejected");
    for (std::size_t c = 0; c < 6; ++c) {
      const Stats& st = stats[c];
      if (st.runs == 0) {
        fmt::print("{:<34} failed: {}\n", configs[c].label, st.last_failure);
        continue;
      }
      const double n = st.runs;
      fmt::print("{:<34} {:>10.5f} {:>9.4f} {:>9.3f} {:>11.5f} {:>11.3f} {:>9.1f}{}\n", configs[c].label, st.dq / n,
                 st.rot_deg / n, st.trans / n, st.frame_dq / n, st.frame_trans / n, st.rejected / n,
                 st.failures ? fmt::format("  ({} of {} runs failed)", st.failures, st.failures + st.runs) : "");
    }
  }
  fmt::print(
      "\nPaper (real ALF1/ALF2 data): best pairs |dq| 0.00433-0.00495 and about 1 mm; temporal order about 10.8 mm.\n");
}

}  // namespace

void add_experiment_command(CLI::App& app) {
  auto args = std::make_shared<ExperimentArgs>();
  auto* c = app.add_subcommand("experiment", "Reproduce an experiment of the paper on simulated data");
  c->add_option("name", args->name, "table1: best pairs vs temporal order, RANSAC, refinement")
      ->required()
      ->check(CLI::IsMember({"table1"}));
  c->add_option("--seeds", args->seeds, "Simulated sequences per row (averaged)")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  c->add_option("--first-seed", args->first_seed, "Seed of the first sequence")->capture_default_str();
  c->callback([args] { run(*args); });
}

}  // namespace hec::cli
