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
  int trials = 400;                  ///< stored calibrations per row
  int recalibration_seeds = 20;      ///< re-mounts of the guided re-calibration
  int recalibration_max_added = 30;  ///< frames it adds at most
  int recalibration_candidates = 1000;
  /// Re-calibrations on the simulated AESOP (`hec record --simulate --guided`, real images of
  /// the synthetic camera) with and without the prior; 0: none. They need the tool and a folder.
  int aesop_seeds = 8;
  std::string cli, work;
};

/// What a guided re-calibration must reach: at most max_added frames, next-pose's candidates,
/// the one-sigma uncertainty to reach.
struct RecalibrationTarget {
  int max_added = 30, candidates = 1000;
  double rotation_deg = 0.05, translation_mm = 0.3;
};

struct RemountStudyResult {
  std::string markdown;
  std::vector<StudyTarget> targets;
};

RemountStudyResult run_remount_study(const RemountStudyOptions& options);

}  // namespace hec::bench
