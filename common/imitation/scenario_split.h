// Which scenarios an imitation or certification command takes: a half of
// the sealed split (common/domain/split.h, the rule every job's
// eval.sealed_split uses) or all of them.
#ifndef SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_
#define SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/domain/split.h"

namespace scoe {

enum class HalfSelection { kTraining, kSealed, kAll };
// "training", "sealed" or "all"; the error lists the allowed names.
absl::StatusOr<HalfSelection> ParseHalfSelection(absl::string_view name);
std::string SelectionName(HalfSelection s);
bool InSelection(HalfSelection s, uint64_t mask);
// The masks of `masks` in `s`, in their order.
std::vector<uint64_t> MasksInSelection(HalfSelection s,
                                       absl::Span<const uint64_t> masks);

}  // namespace scoe

#endif  // SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_
