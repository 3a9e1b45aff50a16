// The image-criterion study of hec_bench: on simulated recordings (`hec record --simulate`:
// rendered chessboard images through a distorting lens, detected corners, the simulator's
// truth) the error of X for the pose and the image criterion, with and without robot noise;
// on the real ViSP image sets the leave-one-frame-out prediction of the held-out frame's
// corners and pose by both criteria and OpenCV's five methods.
#pragma once
#include <string>
#include <vector>

#include "guidance_study.hpp"  // StudyTarget

namespace hec::bench {

struct ImageStudyOptions {
  int seeds = 20;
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
