// Small text helpers of the studies: a file's content, a number with fixed digits ("—" for NaN).
#pragma once
#include <fmt/core.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace hec::bench {

/// The whole file (empty when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// `v` with `digits` after the point, or "—" when it is not finite.
inline std::string fixed(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "—"; }

}  // namespace hec::bench
