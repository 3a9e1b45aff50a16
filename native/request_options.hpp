// The calibration request on the command line: every field of hec.session's request as an option
// of a command (`hec calibrate`), read by the library's one reader. Include last (support.hpp).
#pragma once
#include <CLI/CLI.hpp>

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "support.hpp"

namespace hec::cli {

/// The words given to the request's options, by field key.
struct RequestArguments {
  std::map<std::string, std::string> words;
  std::map<std::string, bool> switches;
  std::map<std::string, std::vector<std::string>> lists;  ///< repeatable options, one word each
  std::map<std::string, std::string> json_texts;          ///< fields given as JSON text (a file's content)
};

/// Registers every field of calibration_request_fields() that has a flag on `command`.
void add_request_options(CLI::App* command, RequestArguments& args);

/// The request the options give, with `session_path` as the session's name in the fix command
/// lines. Throws Failure(exit_usage) naming the option.
CalibrationRequest request_from_arguments(const RequestArguments& args, const std::string& session_path);

/// A field's name on the command line: its flag ("--min-angle"), or its key when it has none.
std::string flag_name(std::string_view key);

}  // namespace hec::cli
