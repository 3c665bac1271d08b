// Strict parsing of a number from text, inside a documented range, with an
// error naming what was parsed, the text and the range. Shared by the
// command-line flags (cli_flags.h) and the sweep files' axis values.
#ifndef SCOE_COMMON_BASE_NUMBER_TEXT_H_
#define SCOE_COMMON_BASE_NUMBER_TEXT_H_

#include <cmath>
#include <limits>
#include <string>
#include <type_traits>

#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"

namespace scoe::flags {

// "lo to hi" with integers printed exactly and floating bounds as %g.
template <typename T>
std::string RangeText(T lo, T hi) {
  if constexpr (std::is_floating_point_v<T>) {
    return absl::StrFormat("%g to %g", lo, hi);
  } else {
    return absl::StrCat(lo, " to ", hi);
  }
}

// True for an optional sign followed by decimal digits only (an integer
// literal, however long), so that a failed conversion can be told apart as
// "out of range" rather than "not an integer".
inline bool LooksLikeInteger(absl::string_view text) {
  if (!text.empty() && (text[0] == '-' || text[0] == '+'))
    text.remove_prefix(1);
  if (text.empty()) return false;
  for (char c : text) {
    if (!absl::ascii_isdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// Parses `text`, the value of `flag`, as a T in [lo, hi]. Errors:
//   "--mu: 0 is out of range (allowed 2 to 100000)"
//   "--seed: 99999999999999999999 is out of range (allowed 0 to 1844...)"
//   "--mu: 'ten' is not an integer (allowed 2 to 100000)"
template <typename T>
absl::StatusOr<T> ParseNumber(absl::string_view flag, absl::string_view text,
                              T lo, T hi) {
  static_assert(std::is_arithmetic_v<T> && !std::is_same_v<T, bool>);
  const std::string range = RangeText(lo, hi);
  const absl::string_view trimmed = absl::StripAsciiWhitespace(text);
  T value{};
  bool parsed;
  bool in_range;
  if constexpr (std::is_floating_point_v<T>) {
    double d = 0;
    parsed = absl::SimpleAtod(trimmed, &d) && !trimmed.empty();
    // Overflow ("1e999") parses as an infinity; NaN compares false.
    in_range = parsed && std::isfinite(d) && d >= lo && d <= hi;
    value = static_cast<T>(d);
  } else {
    parsed = absl::SimpleAtoi(trimmed, &value);
    if (!parsed && LooksLikeInteger(trimmed)) {
      // Does not fit T: an overflow, reported as out of range.
      return absl::InvalidArgumentError(absl::StrCat(
          flag, ": ", trimmed, " is out of range (allowed ", range, ")"));
    }
    in_range = parsed && value >= lo && value <= hi;
  }
  if (!parsed) {
    return absl::InvalidArgumentError(
        absl::StrCat(flag, ": '", text, "' is not ",
                     std::is_floating_point_v<T> ? "a number" : "an integer",
                     " (allowed ", range, ")"));
  }
  if (!in_range) {
    return absl::InvalidArgumentError(absl::StrCat(
        flag, ": ", trimmed, " is out of range (allowed ", range, ")"));
  }
  return value;
}

}  // namespace scoe::flags

#endif  // SCOE_COMMON_BASE_NUMBER_TEXT_H_
