// Shared by the libFuzzer targets: FUZZ_CHECK aborts with the broken
// invariant (libFuzzer then saves the input), and ExpectRefusal checks that a
// refused input got a clear status: the expected code and a message.
#ifndef SCOE_TESTS_FUZZ_FUZZ_CHECK_H_
#define SCOE_TESTS_FUZZ_FUZZ_CHECK_H_

#include <cstdio>
#include <cstdlib>
#include <initializer_list>
#include <string>

#include "absl/status/status.h"

#define FUZZ_CHECK(cond)                                              \
  do {                                                                \
    if (!(cond)) {                                                    \
      std::fprintf(stderr, "%s:%d: invariant broken: %s\n", __FILE__, \
                   __LINE__, #cond);                                  \
      std::abort();                                                   \
    }                                                                 \
  } while (0)

namespace scoe::fuzz {

// `s` is an error with one of `codes` and a non-empty message.
inline void ExpectRefusal(const absl::Status& s,
                          std::initializer_list<absl::StatusCode> codes) {
  bool known = false;
  for (absl::StatusCode c : codes) known = known || s.code() == c;
  if (s.ok() || !known || s.message().empty()) {
    std::fprintf(stderr, "unexpected refusal status: %s\n",
                 s.ToString().c_str());
    std::abort();
  }
}

}  // namespace scoe::fuzz

#endif  // SCOE_TESTS_FUZZ_FUZZ_CHECK_H_
