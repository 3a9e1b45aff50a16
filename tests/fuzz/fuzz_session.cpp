// Fuzz target: the session reader (hec.session parse_session, SESSION_FORMAT.md) and, for every
// document it accepts, the round trip to_json -> parse_session and observations(). The result
// reader parse_result and the stored-calibration reader of `hec check` are fed the same bytes.
// Only SessionError may leave the parsers.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "fuzz_input.hpp"
import hec.session;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = hec::fuzz::as_text(data, size);
  try {
    const hec::Session s = hec::parse_session(text);
    const std::string again = hec::to_json(s);
    hec::Session s2;
    try {
      s2 = hec::parse_session(again);  // must accept its own output
    } catch (const hec::SessionError&) {
      std::abort();
    }
    if (hec::to_json(s2) != again) std::abort();  // and be stable
    (void)hec::observations(s);
  } catch (const hec::SessionError&) {
  }
  try {
    (void)hec::parse_result(text);
  } catch (const hec::SessionError&) {
  }
  // The stored calibration `hec check` reads: what it accepts converts to other units.
  try {
    const hec::StoredCalibration c = hec::parse_stored_calibration(text);
    (void)hec::in_unit(c, "m");
  } catch (const hec::SessionError&) {
  }
  return 0;
}
