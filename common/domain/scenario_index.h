// Scenario ids: every valid scenario of a layout has one number, its position
// in the canonical enumeration `ScenarioSpace::EnumerateMasks()` (obstacle
// sets in increasing combination order over the layout's candidate cells, the
// order certify and the optima cache use). For the shipped default layout the
// ids are 0 ... 229,764. An id belongs to a layout: it depends on the
// resolved candidate cells (grid, start, workstations) and on the validity
// rules (items and their sequences), so a changed layout renumbers.
//
// The enumeration order is NOT increasing in mask value (it compares the
// lowest cells first, a mask's value the highest), so IdOf looks masks up in
// a hash map; MaskOf is an array read.
//
// Building one enumerates the space: code that needs the index of a layout
// more than once per process takes the shared one (scenario_index_cache.h).
//
// Thread contract: a ScenarioIndex is immutable after construction; its const
// methods may be called from any number of threads at once. It keeps a
// pointer to the layout it was built for, which must outlive it.
#ifndef SCOE_COMMON_DOMAIN_SCENARIO_INDEX_H_
#define SCOE_COMMON_DOMAIN_SCENARIO_INDEX_H_

#include <cstdint>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"

namespace scoe {

// The most obstacle sets (candidate cells choose num_obstacles) an index or a
// certification enumerates: the space is held whole in memory. The default
// layout has 230,300 (50 candidate cells choose 4); every id fits an int32.
inline constexpr uint64_t kMaxEnumeratedObstacleSets = 20'000'000;

// n choose k, or ~0 (UINT64_MAX) when it exceeds 2^63.
uint64_t ObstacleSetCount(uint64_t n, uint64_t k);

class ScenarioIndex {
 public:
  // Enumerates `layout`'s space once (about what EnumerateMasks costs, plus
  // the hash map). Refuses, naming the count, a layout with more than
  // kMaxEnumeratedObstacleSets obstacle sets.
  static absl::StatusOr<ScenarioIndex> Build(const FactoryLayout& layout);
  // From an enumeration the caller already holds: `masks` must be
  // ScenarioSpace(layout).EnumerateMasks() (not checked).
  static ScenarioIndex FromEnumeration(const FactoryLayout& layout,
                                       std::vector<uint64_t> masks);

  // Valid scenarios of the layout: ids are 0 .. count() - 1.
  int64_t count() const { return static_cast<int64_t>(masks_.size()); }
  // Every valid scenario's mask, by id.
  const std::vector<uint64_t>& masks() const { return masks_; }

  // The id of a scenario given as an obstacle mask. InvalidArgument, naming
  // the scenario and the reason, for a mask that is not a valid scenario of
  // this layout (wrong number of cells, a cell off the grid, on the start or a
  // workstation, or a task that cannot be finished).
  absl::StatusOr<int64_t> IdOf(uint64_t mask) const;
  // The same for a genome (any cell order; duplicate cells are an error).
  absl::StatusOr<int64_t> IdOf(const Scenario& s) const;
  // The mask of an id. InvalidArgument, naming the id and the allowed range
  // 0..count()-1, for an id out of range.
  absl::StatusOr<uint64_t> MaskOf(int64_t id) const;

 private:
  ScenarioIndex(const FactoryLayout& layout, std::vector<uint64_t> masks);

  const FactoryLayout* layout_;
  std::vector<uint64_t> masks_;
  absl::flat_hash_map<uint64_t, int32_t> ids_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_SCENARIO_INDEX_H_
