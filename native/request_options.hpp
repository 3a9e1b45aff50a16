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
  std::string prior_path, prior_spread;                   ///< --prior RESULT, --prior-spread ROT_DEG,LENGTH
};

/// Registers the fields of calibration_request_fields() that have a flag on `command`: every one,
/// or those of `keys`.
void add_request_options(CLI::App* command, RequestArguments& args, std::vector<std::string_view> keys = {});

/// --prior RESULT (a stored result, read from its file) and --prior-spread ROT_DEG,LENGTH: the
/// request's prior and prior_spread.
void add_prior_options(CLI::App* command, RequestArguments& args);

/// The request the options give, with `session_path` as the session's name in the fix command
/// lines. Throws Failure(exit_usage) naming the option.
CalibrationRequest request_from_arguments(const RequestArguments& args, const std::string& session_path);

/// A request that does not fit the session (RequestError from the library) as the command's
/// usage error, the field named by its flag.
Failure request_failure(const RequestError& e, const std::string& session_path);

/// A field's name on the command line: its flag ("--min-angle"), or its key when it has none.
std::string flag_name(std::string_view key);

}  // namespace hec::cli
