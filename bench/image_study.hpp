// The image-criterion study of hec_bench: on simulated recordings (`hec record --simulate`:
// rendered chessboard images through a distorting lens, detected corners, the simulator's
// truth) the error of X for the pose and the image criterion and OpenCV's five methods, with
// and without robot noise; on the real ViSP image sets the leave-one-frame-out prediction of
// the held-out frame's corners and pose by all of them, with the error no calibration removes;
// and the same on simulated copies of those sets (their poses, targets and intrinsics, the
// noise the image criterion estimates on them), where the truth is known.
#pragma once
#include <string>
#include <vector>

#include "guidance_study.hpp"  // StudyTarget

namespace hec::bench {

struct ImageStudyOptions {
  int seeds = 20;
  int replicas = 200;     ///< simulated copies of each real set
  int frames = 24;        ///< per simulated recording
  double interval = 0.2;  ///< seconds between frames
  double period = 0.2;    ///< the simulator's seconds per path pose
  std::string cli;        ///< the hec tool (records, imports, detects)
  std::string datasets;   ///< tests/data
  std::string work;       ///< folder for recordings and imported sessions
};

struct ImageStudyResult {
  std::string markdown;
  std::vector<StudyTarget> targets;
};

ImageStudyResult run_image_study(const ImageStudyOptions& options);

}  // namespace hec::bench
