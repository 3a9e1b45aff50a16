// hec.session:json_fields (internal to hec.session): reading JSON fields with the path of each
// in its error (`frames[3].base_T_hand.q[1]: expected a number, got a string`), and the few
// pieces written alike by the session and the result writers. nlohmann-json, ordered, so files
// keep a stable field order.
module;
#include <nlohmann/json.hpp>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
module hec.session:json_fields;

import :error;
import hec.check;
import hec.quat;
import hec.pose;

namespace hec {

using json = nlohmann::ordered_json;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw SessionError(path.empty() ? what : path + ": " + what);
}

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}
std::string at_index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

std::string describe(const json& j) {
  if (j.is_string()) return "a string";
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "a number";
}

/// Rejects deep nesting before nlohmann builds (and later recursively destroys) the tree.
void check_depth(std::string_view text) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"')
      in_string = true;
    else if (c == '[' || c == '{') {
      if (++depth > max_json_depth)
        fail("", "nesting deeper than " + std::to_string(max_json_depth) + " levels at byte " + std::to_string(i));
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

/// Where the parser is, as a field path (`frames[3].base_T_hand.t[1]`), from nlohmann's events.
class PathTracker {
 public:
  bool operator()(int, json::parse_event_t event, json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start:
        element_started();
        stack_.push_back({event == E::array_start, {}, -1});
        break;
      case E::object_end:
      case E::array_end:
        if (!stack_.empty()) stack_.pop_back();
        break;
      case E::key:
        if (!stack_.empty() && parsed.is_string()) stack_.back().key = parsed.get<std::string>();
        break;
      case E::value:
        // Members of objects are reported after their key; elements of arrays counted here.
        element_started();
        break;
    }
    return true;
  }
  /// The path of the value being read now (the next element of the innermost array).
  std::string next_value_path() const {
    std::string p;
    for (std::size_t i = 0; i < stack_.size(); ++i) {
      const Frame& f = stack_[i];
      const bool last = i + 1 == stack_.size();
      if (f.is_array)
        p += "[" + std::to_string(last ? f.index + 1 : f.index) + "]";
      else if (!f.key.empty())
        p += (p.empty() ? "" : ".") + f.key;
    }
    return p;
  }

 private:
  struct Frame {
    bool is_array;
    std::string key;
    long index;
  };
  void element_started() {
    if (!stack_.empty() && stack_.back().is_array) ++stack_.back().index;
  }
  std::vector<Frame> stack_;
};

json parse_text(std::string_view text, std::string_view what) {
  std::size_t first = 0;
  while (first < text.size() &&
         (text[first] == ' ' || text[first] == '\n' || text[first] == '\r' || text[first] == '\t'))
    ++first;
  if (first == text.size()) fail("", std::string("empty input (no JSON ") + std::string(what) + ")");
  check_depth(text);
  // Parsed plainly: the callback parser, which tracks the field path for the message of a
  // number out of range, costs time quadratic in the number of frames (it scans the parent
  // container at every object end). Only such an error makes it read the text a second time.
  try {
    return json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    // e.what() is "[json.exception.parse_error.101] parse error at line L, column C: ..."; e.byte
    // counts the characters read, so the offending one is at offset byte - 1.
    std::string msg = e.what();
    const auto colon = msg.find(": ");
    if (colon != std::string::npos) msg = msg.substr(colon + 2);
    fail("", "invalid JSON at byte " + std::to_string(e.byte > 0 ? e.byte - 1 : 0) + ": " + msg);
  } catch (const json::out_of_range&) {
    // A number too large for a double ("1e999"): read again, following the path to it.
    auto tracker = std::make_shared<PathTracker>();
    try {
      (void)json::parse(text.begin(), text.end(), [tracker](int depth, json::parse_event_t event, json& parsed) {
        return (*tracker)(depth, event, parsed);
      });
    } catch (const json::out_of_range& e) {
      const std::string msg = e.what();
      const auto a = msg.find('\''), b = msg.rfind('\'');
      const std::string token = a != std::string::npos && b > a ? msg.substr(a + 1, b - a - 1) : std::string();
      fail(tracker->next_value_path(), "non-finite number " + token);
    }
    fail("", "invalid JSON: a number out of range");
  } catch (const json::exception& e) {
    fail("", std::string("invalid JSON: ") + e.what());
  }
}

const json& require(const json& obj, std::string_view key, const std::string& path) {
  const auto it = obj.find(key);
  if (it == obj.end()) fail(join(path, key), "missing");
  return *it;
}

/// The member or nullptr when it is absent or null.
const json* optional_member(const json& obj, std::string_view key) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) return nullptr;
  return &*it;
}

void require_object(const json& j, const std::string& path) {
  if (!j.is_object()) fail(path, "expected an object, got " + describe(j));
}

double get_number(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "expected a number, got " + describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "non-finite number");
  return v;
}

int get_int(const json& j, const std::string& path) {
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) <= 2147483647.0) return static_cast<int>(v);
    fail(path, "expected an integer, got " + j.dump());
  }
  if (!j.is_number_integer()) fail(path, "expected an integer, got " + describe(j));
  if (j.is_number_unsigned()) {
    const auto u = j.get<std::uint64_t>();
    if (u > static_cast<std::uint64_t>(std::numeric_limits<int>::max())) fail(path, "integer out of range");
    return static_cast<int>(u);
  }
  const auto v = j.get<std::int64_t>();
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max()) fail(path, "integer out of range");
  return static_cast<int>(v);
}

std::string get_string(const json& j, const std::string& path) {
  if (!j.is_string()) fail(path, "expected a string, got " + describe(j));
  return j.get<std::string>();
}

std::vector<double> get_numbers(const json& j, const std::string& path) {
  if (!j.is_array()) fail(path, "expected an array of numbers, got " + describe(j));
  std::vector<double> out;
  out.reserve(j.size());
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(get_number(j[i], at_index(path, i)));
  return out;
}

template <std::size_t N>
std::array<double, N> get_fixed(const json& j, const std::string& path) {
  if (!j.is_array()) fail(path, "expected an array of " + std::to_string(N) + " numbers, got " + describe(j));
  if (j.size() != N) fail(path, "expected " + std::to_string(N) + " numbers, got " + std::to_string(j.size()));
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = get_number(j[i], at_index(path, i));
  return out;
}

Pose get_pose(const json& j, const std::string& path) {
  require_object(j, path);
  const auto q = get_fixed<4>(require(j, "q", path), join(path, "q"));
  const auto t = get_fixed<3>(require(j, "t", path), join(path, "t"));
  const Quat quat{q[0], q[1], q[2], q[3]};
  const double n = quat.norm();
  // docs/session-format.md: readers normalise q and reject |q| outside [0.9, 1.1].
  if (!(std::abs(n - 1) <= quaternion_norm_tolerance))
    fail(join(path, "q"), "quaternion norm " + short_number(n) + " outside [0.9, 1.1]");
  // A quaternion that is unit to rounding is kept as written, so that reading what was written
  // gives back the same numbers (normalising again would move the last bits).
  const bool unit = std::abs(n - 1.0) <= 4 * std::numeric_limits<double>::epsilon();
  return Pose{unit ? quat : quat * (1.0 / n), Vector3<double>(t[0], t[1], t[2])};
}

json pose_json(const Pose& p) {
  json j = json::object();
  j["q"] = json::array({p.q.w, p.q.x, p.q.y, p.q.z});
  j["t"] = json::array({p.t.x(), p.t.y(), p.t.z()});
  return j;
}

std::string extras_of(const json& obj, std::initializer_list<std::string_view> known) {
  json extra = json::object();
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool is_known = false;
    for (auto k : known) is_known = is_known || it.key() == k;
    if (!is_known) extra[it.key()] = it.value();
  }
  return extra.empty() ? std::string() : extra.dump();
}

void append_extras(json& obj, const std::string& extra) {
  if (extra.empty()) return;
  const json e = json::parse(extra, nullptr, false);
  if (!e.is_object()) return;
  for (auto it = e.begin(); it != e.end(); ++it)
    if (!obj.contains(it.key())) obj[it.key()] = it.value();
}

void check_unit(const std::string& unit, const std::string& path) {
  if (unit != "m" && unit != "mm") fail(path, "unknown length unit \"" + unit + "\" (expected \"m\" or \"mm\")");
}

json vec3_json(const Vector3<double>& v) { return json::array({v.x(), v.y(), v.z()}); }

}  // namespace hec
