// File helpers shared by the end-to-end tests.
#pragma once
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace hec::testing {

/// The whole file as bytes (empty when it cannot be read: the caller's checks then fail).
inline std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace hec::testing
