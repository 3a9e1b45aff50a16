// The re-mount study of hec_bench: `hec check`'s false-alarm rate at its nominal alpha and its
// power against re-mounts, next to the plain chi-square test of the target-pose residuals, and
// the accuracy at a working point against the realised error there, on simulated free-robot
// sessions (many seeds).
#pragma once
#include <string>
#include <vector>

#include "guidance_study.hpp"  // StudyTarget

namespace hec::bench {

struct RemountStudyOptions {
  int trials = 400;  ///< stored calibrations per row
};

struct RemountStudyResult {
  std::string markdown;
  std::vector<StudyTarget> targets;
};

RemountStudyResult run_remount_study(const RemountStudyOptions& options);

}  // namespace hec::bench
