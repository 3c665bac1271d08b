#include "common/domain/scenario_index.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace scoe {
namespace {

constexpr uint64_t kTooMany = ~uint64_t{0};

}  // namespace

uint64_t ObstacleSetCount(uint64_t n, uint64_t k) {
  if (k > n) return 0;
  unsigned __int128 c = 1;
  for (uint64_t i = 1; i <= k; ++i) {
    c = c * (n - k + i) / i;  // exact: c is C(n - k + i, i) after the step
    if (c > (static_cast<unsigned __int128>(1) << 63)) return kTooMany;
  }
  return static_cast<uint64_t>(c);
}

ScenarioIndex::ScenarioIndex(const FactoryLayout& layout,
                             std::vector<uint64_t> masks)
    : layout_(&layout), masks_(std::move(masks)) {
  ids_.reserve(masks_.size());
  for (size_t i = 0; i < masks_.size(); ++i) {
    ids_.emplace(masks_[i], static_cast<int32_t>(i));
  }
}

absl::StatusOr<ScenarioIndex> ScenarioIndex::Build(
    const FactoryLayout& layout) {
  const ScenarioSpace space(layout);
  const uint64_t sets =
      ObstacleSetCount(space.candidates().size(), layout.num_obstacles);
  if (sets > kMaxEnumeratedObstacleSets) {
    return absl::InvalidArgumentError(absl::StrCat(
        "the layout has ", sets == kTooMany ? "over 2^63" : absl::StrCat(sets),
        " obstacle sets (", space.candidates().size(),
        " candidate cells choose ", layout.num_obstacles,
        "); scenario ids are only numbered for at most ",
        kMaxEnumeratedObstacleSets));
  }
  return ScenarioIndex(layout, space.EnumerateMasks());
}

ScenarioIndex ScenarioIndex::FromEnumeration(const FactoryLayout& layout,
                                             std::vector<uint64_t> masks) {
  return ScenarioIndex(layout, std::move(masks));
}

absl::StatusOr<int64_t> ScenarioIndex::IdOf(uint64_t mask) const {
  if (auto it = ids_.find(mask); it != ids_.end()) return it->second;
  const FactoryLayout& l = *layout_;
  const int cells = __builtin_popcountll(mask);
  if ((mask & ~l.AllCells()) != 0 || cells > kMaxObstacles) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "obstacle mask 0x%x has no scenario id: it is not a valid scenario of "
        "the layout (%d cells set, %s; the layout needs %d obstacles on its "
        "%dx%d grid)",
        mask, cells,
        (mask & ~l.AllCells()) != 0 ? "some off the grid" : "too many",
        l.num_obstacles, l.rows, l.cols));
  }
  return IdOf(ScenarioFromMask(mask));
}

absl::StatusOr<int64_t> ScenarioIndex::IdOf(const Scenario& s) const {
  const FactoryLayout& l = *layout_;
  const absl::Status valid = ScenarioSpace(l).Check(s);
  const std::string name =
      absl::StrCat("scenario \"", FormatScenario(l, s.Canonical()), "\"");
  if (!valid.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(name,
                     " has no id: it is not a valid scenario of the "
                     "layout: ",
                     valid.message()));
  }
  if (auto it = ids_.find(s.Mask()); it != ids_.end()) return it->second;
  return absl::InternalError(absl::StrCat(
      name,
      " is valid but missing from the index: the index was not built "
      "from this layout's enumeration"));
}

absl::StatusOr<uint64_t> ScenarioIndex::MaskOf(int64_t id) const {
  if (id < 0 || id >= count()) {
    return absl::InvalidArgumentError(
        count() == 0
            ? absl::StrCat("scenario id ", id,
                           " does not exist: the layout has no valid scenario")
            : absl::StrCat("scenario id ", id,
                           " is out of range: the layout's ids are 0..",
                           count() - 1, " (", count(), " valid scenarios)"));
  }
  return masks_[static_cast<size_t>(id)];
}

}  // namespace scoe
