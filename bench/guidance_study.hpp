// The guidance study of hec_bench: from a poor start session (camera rotation axes in a narrow
// cone), frames are added at `hec next-pose` suggestions or at random poses under the same
// constraints, for a free robot and for an endoscope through a trocar.
#pragma once
#include <string>
#include <vector>

namespace hec::bench {

struct GuidanceStudyOptions {
  int seeds = 20;
  int max_added = 30;                 ///< frames added at most per run
  int error_after = 5;                ///< the error of X is compared after this many added frames
  double target_rotation_deg = 0.02;  ///< one-sigma uncertainty to reach
  double target_translation_mm = 0.15;
  int candidates = 3000;  ///< of next-pose
};

/// One line of the targets table.
struct StudyTarget {
  std::string what, measured;
  bool met = false;
};

struct GuidanceStudyResult {
  std::string markdown;  ///< the section for docs/benchmarks.md
  std::vector<StudyTarget> targets;
};

GuidanceStudyResult run_guidance_study(const GuidanceStudyOptions& options);

}  // namespace hec::bench
