#include "common/evolution/factory_levels.h"

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "common/domain/scenario_index_cache.h"

namespace scoe {

FactoryLevels::FactoryLevels(const FactoryLayout& layout, const GaConfig& ga,
                             std::optional<Half> only)
    : layout_(layout),
      space_(only ? ScenarioSpace(layout_, *only) : ScenarioSpace(layout_)),
      ops_(space_, ga) {}

uint64_t FactoryLevels::Sample(Rng& rng) const {
  return space_.Sample(rng).Mask();
}

uint64_t FactoryLevels::Mutate(uint64_t level, int edits, Rng& rng) const {
  // GeneticOps::Mutate keeps the scenario canonical, so the edits chain on
  // the same genome order a mask round trip would give.
  Scenario s = ScenarioFromMask(level);
  for (int k = 0; k < edits; ++k) ops_.Mutate(s, rng);
  return s.Mask();
}

std::optional<uint64_t> FactoryLevels::Crossover(uint64_t a, uint64_t b,
                                                 Rng& rng) const {
  const Scenario child =
      ops_.Crossover(ScenarioFromMask(a), ScenarioFromMask(b), rng);
  if (!space_.IsValid(child)) return std::nullopt;
  return child.Canonical().Mask();
}

int FactoryLevels::Distance(uint64_t a, uint64_t b) const {
  return ScenarioDistance(a, b);
}

bool FactoryLevels::IsValid(uint64_t level) const {
  return (level & ~layout_.AllCells()) == 0 &&
         space_.IsValid(ScenarioFromMask(level));
}

std::string FactoryLevels::Format(uint64_t level) const {
  return FormatScenario(layout_, ScenarioFromMask(level));
}

bool FactoryLevels::enumerable() const {
  return ObstacleSetCount(space_.candidates().size(), layout_.num_obstacles) <=
         kMaxEnumeratedObstacleSets;
}

absl::StatusOr<int64_t> FactoryLevels::Count() const {
  if (only()) {
    auto half = SplitIndex();
    if (!half.ok()) return half.status();
    return static_cast<int64_t>((*half)->masks.size());
  }
  auto index = Index();
  if (!index.ok()) return index.status();
  return (*index)->count();
}

absl::StatusOr<std::shared_ptr<const ScenarioIndex>> FactoryLevels::Index()
    const {
  return SharedScenarioIndex(layout_);
}

absl::StatusOr<std::shared_ptr<const FactoryLevels::HalfIndex>>
FactoryLevels::SplitIndex() const {
  absl::MutexLock lock(&mu_);
  if (half_ != nullptr) return half_;
  auto index = Index();
  if (!index.ok()) return index.status();
  auto half = std::make_shared<HalfIndex>();
  for (uint64_t m : (*index)->masks()) {
    if (!space_.Admits(m)) continue;
    half->id.emplace(m, static_cast<int64_t>(half->masks.size()));
    half->masks.push_back(m);
  }
  half_ = std::move(half);
  return half_;
}

absl::StatusOr<std::vector<uint64_t>> FactoryLevels::Enumerate() const {
  if (only()) {
    auto half = SplitIndex();
    if (!half.ok()) return half.status();
    return (*half)->masks;
  }
  auto index = Index();
  if (!index.ok()) return index.status();
  return (*index)->masks();
}

absl::StatusOr<int64_t> FactoryLevels::Id(uint64_t level) const {
  if (only()) {
    auto half = SplitIndex();
    if (!half.ok()) return half.status();
    auto it = (*half)->id.find(level);
    if (it == (*half)->id.end()) {
      return absl::NotFoundError(absl::StrCat(
          "level ", Format(level), " is not among the ", HalfName(*only()),
          " half's ", (*half)->masks.size(), " levels"));
    }
    return it->second;
  }
  auto index = Index();
  if (!index.ok()) return index.status();
  return (*index)->IdOf(level);
}

}  // namespace scoe
