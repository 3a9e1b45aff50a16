// hec.check: the one checked precondition of the library, and the number format of the
// library's error messages.
module;
#include <cstdio>
#include <source_location>
#include <stdexcept>
#include <string>
export module hec.check;

export namespace hec {

/// Thrown when a mathematical precondition of a library function is broken (a programming
/// error, not bad user input: user input is validated where it is read).
class PreconditionError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

/// Checks a precondition; throws PreconditionError naming the condition and the call site.
/// Always on (cheap checks only), so that tests can observe it.
inline void ensure(bool condition, const char* what, std::source_location where = std::source_location::current()) {
  if (!condition) {
    throw PreconditionError(std::string("precondition failed: ") + what + " (" + where.function_name() + ")");
  }
}

/// A number as error messages show it: 3 significant digits ("1.02", "1e+150").
inline std::string short_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

/// A number with `digits` decimals, as messages and instructions show it: "12.35".
inline std::string fixed_number(double v, int digits) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace hec
