// hec: command-line entry point. A command is one file in native/commands/ plus one line below.
#include <fmt/core.h>
#include <exception>

#include "commands/commands.hpp"
#include "support.hpp"

int main(int argc, char** argv) {
  using namespace hec::cli;
  CLI::App app{"hec: robust hand-eye calibration with dual quaternions (Schmidt, Vogt & Niemann 2003)"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Help for every command");

  add_calibrate_command(app);
  add_import_command(app);
  add_simulate_command(app);
  add_evaluate_command(app);
  add_experiment_command(app);
  add_algebra_demo_command(app);
  add_detect_command(app);
  add_sim_robot_command(app);
  add_record_command(app);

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
