// Numeric command-line flags, parsed strictly and the same way by every
// binary (scoe, scoe-server, scoe-worker): a flag that is not given stays
// std::nullopt (no sentinel value), and a given value must be a number of the
// flag's type inside its documented range, else parsing fails (exit 2) with a
// message naming the flag, the value and the allowed range. Overflowing
// values, negative values for unsigned flags, NaN and infinities are errors.
#ifndef SCOE_FLAGS_CLI_FLAGS_H_
#define SCOE_FLAGS_CLI_FLAGS_H_

#include <optional>
#include <string>
#include <type_traits>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "common/base/number_text.h"

namespace scoe::flags {

// Adds the option `name` (e.g. "--mu") to `app`. `*out` stays std::nullopt
// unless the flag is given; a given value goes through ParseNumber, and a bad
// one makes parsing throw CLI::ValidationError (CLI11's usual path to exit 2).
template <typename T>
CLI::Option* AddNumber(CLI::App* app, const std::string& name,
                       std::optional<T>* out, T lo, T hi,
                       const std::string& help) {
  CLI::Option* opt = app->add_option_function<std::string>(
      name,
      [name, out, lo, hi](const std::string& text) {
        absl::StatusOr<T> v = ParseNumber<T>(name, text, lo, hi);
        if (!v.ok())
          throw CLI::ValidationError(std::string(v.status().message()));
        *out = *v;
      },
      help);
  opt->type_name(std::is_floating_point_v<T> ? "NUMBER" : "INT");
  return opt;
}

}  // namespace scoe::flags

#endif  // SCOE_FLAGS_CLI_FLAGS_H_
