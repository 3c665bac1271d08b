// The sealed train/test split of a layout's scenario space: a fixed hash of a
// scenario's 64-bit obstacle mask puts it in the training half or the sealed
// half, independently of the enumeration order, the seed or the layout. The
// rule (splitmix64's finaliser of the mask) is the one the curriculum's split
// uses, so imitation and training runs agree on which scenarios are sealed.
#ifndef SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_
#define SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"

namespace scoe {

// z = mask + 0x9E3779B97F4A7C15; z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9;
// z = (z ^ (z >> 27)) * 0x94D049BB133111EB; z ^= z >> 31.
uint64_t SplitHash(uint64_t mask);
// The training half: SplitHash(mask) even; the sealed half: odd.
inline bool InTrainingHalf(uint64_t mask) { return (SplitHash(mask) & 1) == 0; }

// Which scenarios a command takes: the training half, the sealed half, or
// all of them.
enum class Half { kTraining, kSealed, kAll };
// "training", "sealed" or "all"; the error lists the allowed names.
absl::StatusOr<Half> ParseHalf(absl::string_view name);
std::string HalfName(Half half);
bool InHalf(Half half, uint64_t mask);
// The masks of `masks` in `half`, in their order.
std::vector<uint64_t> MasksInHalf(Half half, absl::Span<const uint64_t> masks);

}  // namespace scoe

#endif  // SCOE_COMMON_IMITATION_SCENARIO_SPLIT_H_
