// Implementation of hec.calibrate: the pipeline of Schmidt et al. 2003.
module;
#include <optional>
#include <span>
#include <string_view>
module hec.calibrate;

namespace hec {

std::string_view to_string(Method m) {
  switch (m) {
    case Method::robust: return "robust";
    case Method::best_pairs: return "best-pairs";
    case Method::all_pairs: return "all-pairs";
    case Method::temporal: return "temporal";
  }
  return "robust";
}

std::optional<Method> method_from_string(std::string_view s) {
  for (Method m : {Method::robust, Method::best_pairs, Method::all_pairs, Method::temporal})
    if (to_string(m) == s) return m;
  return std::nullopt;
}

CalibrationResult calibrate(std::span<const Observation>, Setup, const CalibrationOptions&, const Progress&) {
  throw CalibrationError(CalibrationError::Kind::invalid_input, "calibration pipeline not built yet");
}

}  // namespace hec
