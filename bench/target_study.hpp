// The target study of hec_bench: on simulated recordings where the board is often partly out of
// view (`hec record --simulate`: the AESOP's own path, the synthetic camera rendering real images),
// a whole-view chessboard against a ChArUco board and an AprilGrid of about its size on the same
// path: the frames each target is posed in, and the error of X against the simulator's truth,
// over many seeds.
#pragma once
#include <string>
#include <vector>

#include "guidance_study.hpp"  // StudyTarget

namespace hec::bench {

struct TargetStudyOptions {
  int seeds = 12;         ///< recordings per target
  int frames = 30;        ///< per recording
  double interval = 0.1;  ///< seconds between frames
  double period = 0.05;   ///< the simulator's seconds per path pose
  std::string cli, work;  ///< the hec tool (records); a folder for the recordings
};

struct TargetStudyResult {
  std::string markdown;
  std::vector<StudyTarget> targets;
};

TargetStudyResult run_target_study(const TargetStudyOptions& options);

}  // namespace hec::bench
