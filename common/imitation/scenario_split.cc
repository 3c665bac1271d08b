#include "common/imitation/scenario_split.h"

#include "absl/strings/str_cat.h"

namespace scoe {

absl::StatusOr<HalfSelection> ParseHalfSelection(absl::string_view name) {
  if (name == "training") return HalfSelection::kTraining;
  if (name == "sealed") return HalfSelection::kSealed;
  if (name == "all") return HalfSelection::kAll;
  return absl::InvalidArgumentError(
      absl::StrCat("--half: '", name, "' (allowed: training, sealed, all)"));
}

std::string SelectionName(HalfSelection s) {
  switch (s) {
    case HalfSelection::kTraining:
      return "training";
    case HalfSelection::kSealed:
      return "sealed";
    case HalfSelection::kAll:
      return "all";
  }
  return "all";
}

bool InSelection(HalfSelection s, uint64_t mask) {
  switch (s) {
    case HalfSelection::kTraining:
      return HalfOf(mask) == Half::kTraining;
    case HalfSelection::kSealed:
      return HalfOf(mask) == Half::kSealed;
    case HalfSelection::kAll:
      return true;
  }
  return true;
}

std::vector<uint64_t> MasksInSelection(HalfSelection s,
                                       absl::Span<const uint64_t> masks) {
  std::vector<uint64_t> out;
  for (uint64_t m : masks) {
    if (InSelection(s, m)) out.push_back(m);
  }
  return out;
}

}  // namespace scoe
