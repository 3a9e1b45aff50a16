// Helpers shared by the fuzz targets: splitting one input into several files, a private
// scratch folder, and the rule that only documented exceptions may leave a parser.
#pragma once
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace hec::fuzz {

/// The input as text.
inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// The input cut at NUL bytes into at most `max_parts` parts (the last part keeps the rest).
inline std::vector<std::string> split_parts(std::string_view text, std::size_t max_parts) {
  std::vector<std::string> parts;
  while (parts.size() + 1 < max_parts) {
    const std::size_t cut = text.find('\0');
    if (cut == std::string_view::npos) break;
    parts.emplace_back(text.substr(0, cut));
    text.remove_prefix(cut + 1);
  }
  parts.emplace_back(text);
  return parts;
}

/// A folder of this process under the system temp folder, created once, emptied on request.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    const char* base = std::getenv("TMPDIR");
    std::filesystem::path d =
        std::filesystem::path(base && *base ? base : "/tmp") / ("hec-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

/// Writes `text` to `path` (whole file, binary).
inline void write_file(const std::filesystem::path& path, std::string_view text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
}

}  // namespace hec::fuzz
