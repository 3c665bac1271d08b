// The smart factory's levels (common/evolution/levels.h): obstacle masks of
// a layout's valid scenarios, drawn by ScenarioSpace's rejection sampling,
// edited and crossed by GeneticOps' operators (SPEC section 4), apart by the
// Hamming distance of their masks, numbered by ScenarioIndex.
//
// With a half of the sealed split (common/domain/split.h), the levels are
// that half's only: the space refuses and never draws the other half's, so
// sampling, edits, crossover and the GA's operators stay inside it, and
// Count, Enumerate and Id number that half alone.
//
// Thread contract: logically immutable after construction; const methods
// may be called from any number of threads. Keeps a copy of the layout; the
// index is the process's shared one (SharedScenarioIndex), asked for on the
// first Enumerate or Id (a half's enumeration is filtered from it once).
#ifndef SCOE_COMMON_EVOLUTION_FACTORY_LEVELS_H_
#define SCOE_COMMON_EVOLUTION_FACTORY_LEVELS_H_

#include <memory>
#include <optional>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/split.h"
#include "common/evolution/ga.h"
#include "common/evolution/levels.h"

namespace scoe {

class FactoryLevels final : public Levels {
 public:
  // `ga` must be resolved; only its operators' settings matter here.
  FactoryLevels(const FactoryLayout& layout, const GaConfig& ga,
                std::optional<Half> only = std::nullopt);
  FactoryLevels(const FactoryLevels&) = delete;
  FactoryLevels& operator=(const FactoryLevels&) = delete;

  uint64_t Sample(Rng& rng) const override;
  uint64_t Mutate(uint64_t level, int edits, Rng& rng) const override;
  std::optional<uint64_t> Crossover(uint64_t a, uint64_t b,
                                    Rng& rng) const override;
  int Distance(uint64_t a, uint64_t b) const override;
  bool IsValid(uint64_t level) const override;
  std::string Format(uint64_t level) const override;
  bool enumerable() const override;
  absl::StatusOr<int64_t> Count() const override;
  absl::StatusOr<std::vector<uint64_t>> Enumerate() const override;
  absl::StatusOr<int64_t> Id(uint64_t level) const override;

  const FactoryLayout& layout() const { return layout_; }
  // The half the levels are restricted to, if any.
  const std::optional<Half>& only() const { return space_.only(); }
  const ScenarioSpace& space() const { return space_; }
  // The GA's operators on this space (the selection rules beside them).
  const GeneticOps& ops() const { return ops_; }

 private:
  FactoryLayout layout_;
  ScenarioSpace space_;
  GeneticOps ops_;
  absl::StatusOr<std::shared_ptr<const ScenarioIndex>> Index() const;
  // The half's levels in the index's order, and each one's position there
  // (filtered from the index on first use).
  struct HalfIndex {
    std::vector<uint64_t> masks;
    absl::flat_hash_map<uint64_t, int64_t> id;
  };
  absl::StatusOr<std::shared_ptr<const HalfIndex>> SplitIndex() const;

  mutable absl::Mutex mu_;
  mutable std::shared_ptr<const HalfIndex> half_ ABSL_GUARDED_BY(mu_);
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_FACTORY_LEVELS_H_
