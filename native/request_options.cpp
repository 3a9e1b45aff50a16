// The calibration request's fields (hec.session's calibration_request_fields) as command-line
// options: each field's flag takes its words, which become the request's JSON object, read and
// checked by the library's one reader; its errors come back with the flag's name.
#include <fmt/core.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <string>

#include "request_options.hpp"

namespace hec::cli {

void add_request_options(CLI::App* command, RequestArguments& args, std::vector<std::string_view> keys) {
  for (const RequestField& f : calibration_request_fields()) {
    if (f.flag.empty()) continue;  // (the session's name comes from its path)
    if (!keys.empty() && std::find(keys.begin(), keys.end(), f.key) == keys.end()) continue;
    const std::string key(f.key), flag(f.flag), help(f.help);
    if (f.kind == RequestField::Kind::switch_on || f.kind == RequestField::Kind::switch_off)
      command->add_flag(flag, args.switches[key], help);
    else if (f.kind == RequestField::Kind::points)
      command->add_option(flag, args.lists[key], help)->type_name(std::string(f.value))->allow_extra_args(false);
    else
      command->add_option(flag, args.words[key], help)->type_name(std::string(f.value));
  }
}

void add_prior_options(CLI::App* command, RequestArguments& args) {
  command
      ->add_option("--prior", args.prior_path,
                   "A stored result (hec calibrate -o) as a prior on the transform: a short session after a re-mount")
      ->type_name("RESULT");
  command
      ->add_option("--prior-spread", args.prior_spread,
                   "With --prior: the spread of a re-mount, 1 sigma per axis, added to the prior's covariance "
                   "(LENGTH in the session's unit or with mm/m; default none)")
      ->type_name("ROT_DEG,LENGTH");
}

CalibrationRequest request_from_arguments(const RequestArguments& args, const std::string& session_path) {
  std::map<std::string, std::string> json_texts;  // fields given as JSON text (a file's content)
  if (!args.prior_path.empty()) {
    const std::string text = read_file(args.prior_path);
    try {
      (void)parse_stored_calibration(text);
    } catch (const SessionError& e) {
      throw Failure(exit_bad_input, args.prior_path + ": " + e.what());
    }
    json_texts["prior"] = text;
  }
  if (!args.prior_spread.empty()) json_texts["prior_spread"] = nlohmann::json(args.prior_spread).dump();
  nlohmann::json j = nlohmann::json::object();
  for (const RequestField& f : calibration_request_fields()) {
    const std::string key(f.key);
    using Kind = RequestField::Kind;
    if (f.kind == Kind::switch_on || f.kind == Kind::switch_off) {
      const auto it = args.switches.find(key);
      if (it != args.switches.end() && it->second) j[key] = f.kind == Kind::switch_on;
      continue;
    }
    if (f.kind == Kind::points) {
      const auto list = args.lists.find(key);
      if (list != args.lists.end() && !list->second.empty()) j[key] = list->second;
      continue;
    }
    const auto it = args.words.find(key);
    if (it == args.words.end() || it->second.empty()) continue;
    const std::string& word = it->second;
    if (f.kind == Kind::number || f.kind == Kind::integer) {
      const nlohmann::json n = nlohmann::json::parse(word, nullptr, false);
      if (!n.is_number()) throw Failure(exit_usage, fmt::format("{}: expected a number, got \"{}\"", f.flag, word));
      j[key] = n;
    } else {
      j[key] = word;
    }
  }
  for (const auto& [key, text] : json_texts) {
    const nlohmann::json v = nlohmann::json::parse(text, nullptr, false);
    if (v.is_discarded()) throw Failure(exit_bad_input, fmt::format("{}: not JSON", flag_name(key)));
    j[key] = v;
  }
  j["session_name"] = session_path;
  try {
    return calibration_request_from_json(j.dump());
  } catch (const RequestError& e) {
    throw Failure(exit_usage, e.describe(flag_name));
  }
}

Failure request_failure(const RequestError& e, const std::string& session_path) {
  return Failure(exit_usage, flag_name(e.field()) + ": " + session_path + ": " + e.message(flag_name));
}

std::string flag_name(std::string_view key) {
  // Fields the command line fills itself (hec calibrate reads the prior from a file).
  if (key == "prior") return "--prior";
  if (key == "prior_spread") return "--prior-spread";
  const RequestField* f = request_field(key);
  return f && !f->flag.empty() ? std::string(f->flag) : std::string(key);
}

}  // namespace hec::cli
