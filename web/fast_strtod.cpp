// strtod for the browser build. Emscripten's libc (musl) converts decimal text through software
// 128-bit long double on wasm (fmodl, __addtf3, __multf3): reading a 1000-frame session took
// 53 ms with it and 28 ms with this. The link wraps strtod (-Wl,--wrap=strtod): calls go to
// __wrap_strtod below, which converts with fast_float (Lemire's correctly rounded algorithm in
// double arithmetic) what JSON and the session reader pass: leading white space, an optional
// sign, decimal digits with fraction and exponent, inf and nan; ERANGE on overflow. Anything else
// (hexadecimal floats, text that is no number) goes to musl's own strtod, __real_strtod.
#include <fast_float/fast_float.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <system_error>

namespace {
/// Characters that can belong to a decimal number, inf, infinity or nan.
bool number_char(char c) {
  switch (c) {
    case '0':
    case '1':
    case '2':
    case '3':
    case '4':
    case '5':
    case '6':
    case '7':
    case '8':
    case '9':
    case '+':
    case '-':
    case '.':
    case 'e':
    case 'E':
    case 'i':
    case 'I':
    case 'n':
    case 'N':
    case 'f':
    case 'F':
    case 'a':
    case 'A':
    case 't':
    case 'T':
    case 'y':
    case 'Y':
      return true;
    default:
      return false;
  }
}
}  // namespace

extern "C" double __real_strtod(const char* __restrict text, char** __restrict end);

extern "C" double __wrap_strtod(const char* __restrict text, char** __restrict end) {
  const char* p = text;
  while (std::isspace(static_cast<unsigned char>(*p))) ++p;
  // fast_float 3.9 takes a leading '-' but no '+'.
  const bool plus = *p == '+' && p[1] != '-' && p[1] != '+';
  if (plus) ++p;
  // Where the number can end at the latest: no scan over the rest of a long text.
  const char* last = p;
  while (number_char(*last)) ++last;
  double value = 0;
  const auto r = fast_float::from_chars(p, last, value);
  const char* digits = *p == '-' ? p + 1 : p;
  const bool hex = digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X');
  if (r.ec != std::errc() || hex) return __real_strtod(text, end);
  // A decimal number too large for a double (not the text "inf").
  if (std::isinf(value) && (std::isdigit(static_cast<unsigned char>(*digits)) || *digits == '.')) errno = ERANGE;
  if (end) *end = const_cast<char*>(r.ptr);
  return value;
}
