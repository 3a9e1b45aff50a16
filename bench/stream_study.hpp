// The stream study of hec_bench: the time offset on simulated continuous recordings against the
// simulator's, and on the ethz-asl example sets the held-out prediction error of the camera
// poses with the estimated offset, with zero offset and with nearest-time pairs.
#pragma once
#include <string>
#include <vector>

#include "guidance_study.hpp"  // StudyTarget

namespace hec::bench {

struct StreamStudyOptions {
  int seeds = 10;
  double duration = 30;  ///< seconds per simulated recording
  std::string cli;       ///< the hec tool (imports the ethz-asl sets)
  std::string datasets;  ///< tests/data
  std::string work;      ///< folder for imported sessions
};

struct StreamStudyResult {
  std::string markdown;
  std::vector<StudyTarget> targets;
};

StreamStudyResult run_stream_study(const StreamStudyOptions& options);

}  // namespace hec::bench
