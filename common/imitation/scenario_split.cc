#include "common/imitation/scenario_split.h"

#include "absl/strings/str_cat.h"

namespace scoe {

uint64_t SplitHash(uint64_t mask) {
  uint64_t z = mask + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z;
}

absl::StatusOr<Half> ParseHalf(absl::string_view name) {
  if (name == "training") return Half::kTraining;
  if (name == "sealed") return Half::kSealed;
  if (name == "all") return Half::kAll;
  return absl::InvalidArgumentError(
      absl::StrCat("--half: '", name, "' (allowed: training, sealed, all)"));
}

std::string HalfName(Half half) {
  switch (half) {
    case Half::kTraining:
      return "training";
    case Half::kSealed:
      return "sealed";
    case Half::kAll:
      return "all";
  }
  return "all";
}

bool InHalf(Half half, uint64_t mask) {
  switch (half) {
    case Half::kTraining:
      return InTrainingHalf(mask);
    case Half::kSealed:
      return !InTrainingHalf(mask);
    case Half::kAll:
      return true;
  }
  return true;
}

std::vector<uint64_t> MasksInHalf(Half half, absl::Span<const uint64_t> masks) {
  std::vector<uint64_t> out;
  for (uint64_t m : masks) {
    if (InHalf(half, m)) out.push_back(m);
  }
  return out;
}

}  // namespace scoe
