// Registration of the `hec` subcommands: each command is one file in native/commands/ and one
// line in native/main.cpp.
#pragma once
#include <CLI/CLI.hpp>

namespace hec::cli {

/// `hec calibrate SESSION`: the robust pipeline and its report.
void add_calibrate_command(CLI::App& app);
/// `hec next-pose SESSION`: the robot pose to record next (hec.guidance).
void add_next_pose_command(CLI::App& app);
/// `hec import FORMAT INPUT... -o SESSION`: visp, moveit, csv, tum.
void add_import_command(CLI::App& app);
/// `hec simulate -o SESSION`: simulated sessions with ground truth.
void add_simulate_command(CLI::App& app);
/// `hec fix SESSION -o OUT`: a corrected copy of a session (the input doctor's fixes).
void add_fix_command(CLI::App& app);
void add_check_command(CLI::App& app);
/// `hec evaluate SESSION RESULT_OR_TRUTH`: per-frame errors (Table 1, Fig. 2).
void add_evaluate_command(CLI::App& app);
/// `hec experiment table1`: the Table-1-like comparison on simulated ALF-like sequences.
void add_experiment_command(CLI::App& app);
/// `hec algebra-demo`: the quaternion conventions on a small example.
void add_algebra_demo_command(CLI::App& app);

/// `hec detect SESSION -o OUT`: chessboard detection, intrinsics and camera_T_target from images.
void add_detect_command(CLI::App& app);
/// `hec sim-robot --link PATH`: a simulated AESOP robot answering on a pseudo-terminal.
void add_sim_robot_command(CLI::App& app);
/// `hec record`: records a session from the robot and a camera (or the simulator).
void add_record_command(CLI::App& app);

}  // namespace hec::cli
