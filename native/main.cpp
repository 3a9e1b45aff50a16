// hec: command-line entry point. A command is one file in native/commands/ plus one line below.
//
// The commands that need OpenCV (detect, record) live in a second executable, hec-vision, next
// to hec: OpenCV's shared libraries (with their codecs and video back-ends, some 250 libraries)
// take about a third of a second to load, which `hec calibrate` should not pay. `hec detect` and
// `hec record` hand their arguments on to hec-vision unchanged. Both are built from this file;
// HEC_VISION_COMMANDS selects the set.
#include <fmt/core.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string_view>

#include "commands/commands.hpp"
#include "support.hpp"

namespace {
#ifndef HEC_VISION_COMMANDS
/// Commands of hec-vision, listed by `hec --help` and handed on by `hec`.
struct VisionCommand {
  const char* name;
  const char* description;
};
constexpr VisionCommand vision_commands[] = {
    {"detect", "Find the chessboard in the session's images: camera_T_target (and intrinsics)"},
    {"record", "Record a session from the robot and a camera (crash-safe, resumable)"},
};

/// Replaces this process by hec-vision (same folder as this executable) with the same arguments.
[[noreturn]] void run_vision_tool(char** argv) {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  const std::string tool = (ec ? std::filesystem::path(argv[0]) : self).parent_path() / "hec-vision";
  ::execv(tool.c_str(), argv);
  fmt::print(stderr, "hec: cannot run {} for `hec {}`: {}\n", tool, argv[1], std::strerror(errno));
  std::exit(hec::cli::exit_io);
}
#endif
}  // namespace

int main(int argc, char** argv) {
  using namespace hec::cli;
  CLI::App app{"hec: robust hand-eye calibration with dual quaternions (Schmidt, Vogt & Niemann 2003)"};
  app.name("hec");
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Help for every command");

#ifdef HEC_VISION_COMMANDS
  add_detect_command(app);
  add_record_command(app);
#else
  for (const auto& c : vision_commands)
    if (argc > 1 && std::string_view(argv[1]) == c.name) run_vision_tool(argv);
  struct Command {
    const char* name;
    void (*add)(CLI::App&);
  };
  constexpr Command commands[] = {
      {"calibrate", add_calibrate_command},   {"next-pose", add_next_pose_command},
      {"import", add_import_command},         {"fix", add_fix_command},
      {"simulate", add_simulate_command},     {"evaluate", add_evaluate_command},
      {"experiment", add_experiment_command}, {"algebra-demo", add_algebra_demo_command},
      {"sim-robot", add_sim_robot_command},   {"check", add_check_command},
  };
  // Only the command asked for is set up (its options, checks and defaults), unless the whole
  // help is asked for or the first argument names no command.
  const Command* only = nullptr;
  for (const auto& c : commands)
    if (argc > 1 && std::string_view(argv[1]) == c.name) only = &c;
  for (int i = 1; i < argc && only; ++i)
    if (std::string_view(argv[i]) == "--help-all") only = nullptr;
  if (only) {
    only->add(app);
  } else {
    for (const auto& c : commands) c.add(app);
    for (const auto& c : vision_commands) app.add_subcommand(c.name, c.description);  // listed; run by hec-vision
  }
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    fmt::print(stderr, "hec: {} (see hec --help)\n", e.what());
    return exit_usage;
  } catch (const Failure& e) {
    fmt::print(stderr, "hec: {}\n", e.what());
    return e.code();
  } catch (const hec::SessionError& e) {
    fmt::print(stderr, "hec: {}\n", e.what());
    return exit_bad_input;
  } catch (const hec::CalibrationError& e) {
    fmt::print(stderr, "hec: cannot calibrate: {}\n", e.what());
    return exit_cannot_calibrate;
  } catch (const std::exception& e) {
    fmt::print(stderr, "hec: internal error: {}\n", e.what());
    return exit_internal;
  }
  return exit_ok;
}
