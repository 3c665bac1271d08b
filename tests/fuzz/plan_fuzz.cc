// Fuzzes ParsePlan (the comma-separated action list of `scoe replay
// --actions`). Invariants: a refusal is InvalidArgument naming the unknown
// entry; an accepted list holds only valid actions, as many as there are
// commas plus one (or none for blank text), and round-trips through
// FormatPlan.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/solver.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  auto plan = ParsePlan(text);
  if (!plan.ok()) {
    fuzz::ExpectRefusal(plan.status(), {absl::StatusCode::kInvalidArgument});
    FUZZ_CHECK(absl::StartsWith(plan.status().message(), "unknown action"));
    return 0;
  }
  const size_t entries =
      absl::StripAsciiWhitespace(text).empty()
          ? 0
          : static_cast<size_t>(std::count(text.begin(), text.end(), ',')) + 1;
  FUZZ_CHECK(plan->size() == entries);
  for (int a : *plan) FUZZ_CHECK(a >= 0 && a < kNumActions);
  auto again = ParsePlan(FormatPlan(*plan));
  FUZZ_CHECK(again.ok() && *again == *plan);
  return 0;
}
