// Scenarios: where the obstacles stand (SPEC section 2, "Scenarios"). The
// genome is a list of obstacle cells; its canonical form is the sorted list
// (two genomes with the same cells are the same scenario). `ScenarioSpace`
// knows a layout's validity rules, samples valid scenarios uniformly and
// enumerates them all. The text form, everywhere, is "x,y;x,y;x,y;x,y".
#ifndef SCOE_COMMON_DOMAIN_SCENARIO_H_
#define SCOE_COMMON_DOMAIN_SCENARIO_H_

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/split.h"

namespace scoe {

// A genome of obstacle cells (cell index x * cols + y), in genome order.
struct Scenario {
  int size = 0;
  std::array<uint8_t, kMaxObstacles> cells{};

  uint64_t Mask() const {
    uint64_t m = 0;
    for (int i = 0; i < size; ++i) m |= 1ULL << cells[i];
    return m;
  }
  // The same scenario with its cells sorted.
  Scenario Canonical() const;
  // A 64-bit key of the canonical form (the obstacle mask).
  uint64_t Key() const { return Mask(); }
  bool operator==(const Scenario& o) const {
    return size == o.size && cells == o.cells;
  }
};

// "x,y;x,y;..." in genome order. Use Canonical() first for the canonical text.
std::string FormatScenario(const FactoryLayout& layout, const Scenario& s);
// Parses the text form; checks syntax and that cells lie on the grid, not the
// validity rules. Errors say what is wrong and what is expected.
absl::StatusOr<Scenario> ParseScenario(const FactoryLayout& layout,
                                       absl::string_view text);
Scenario ScenarioFromMask(uint64_t mask);

class ScenarioSpace {
 public:
  explicit ScenarioSpace(const FactoryLayout& layout);
  // Only the scenarios of one half of the sealed split (common/domain/
  // split.h): Check refuses the other half's, Sample never draws them,
  // EnumerateMasks and CountValid leave them out. A job with
  // eval.sealed_split draws every level from such a space.
  ScenarioSpace(const FactoryLayout& layout, Half only);

  const FactoryLayout& layout() const { return *layout_; }
  // Every validity rule of SPEC; the message names the broken rule. A space
  // of one half also refuses the other half's scenarios.
  absl::Status Check(const Scenario& s) const;
  bool IsValid(const Scenario& s) const { return Check(s).ok(); }
  // The fast check for a set of cells that are already known to be distinct
  // candidate cells: is the task finishable (reachability rule)? The split
  // does not enter it.
  bool Finishable(uint64_t obstacles) const;
  // Cells reachable from the start without crossing obstacles/workstations.
  uint64_t Reachable(uint64_t obstacles) const;
  // Whether some valid scenario exists (Sample only terminates if one does):
  // a depth-first search over obstacle sets in candidate order, pruned where
  // the task stops being finishable. It gives up, answering false, after
  // `budget` sets; a usable layout answers at the first few.
  bool HasValidScenario(int64_t budget = int64_t{1} << 20) const;

  // Whether a space of one half holds `mask` (always true for the whole).
  bool Admits(uint64_t mask) const {
    return !only_.has_value() || HalfOf(mask) == *only_;
  }
  // The half this space is restricted to, if any.
  const std::optional<Half>& only() const { return only_; }

  // Uniform over valid scenarios (rejection sampling), canonical form.
  Scenario Sample(Rng& rng) const;
  // Every valid scenario, as obstacle masks in increasing combination order.
  std::vector<uint64_t> EnumerateMasks() const;
  int64_t CountValid() const;

  // Cells an obstacle may stand on: not a workstation, not the start.
  const std::vector<int>& candidates() const { return candidates_; }
  bool IsCandidate(int cell) const { return (candidate_mask_ >> cell) & 1; }

 private:
  const FactoryLayout* layout_;
  std::optional<Half> only_;
  std::vector<int> candidates_;
  uint64_t candidate_mask_ = 0;
  uint64_t not_first_col_ = 0;  // cells with y > 0
  uint64_t not_last_col_ = 0;   // cells with y < cols - 1
  // For each item: the cells from which its start workstation is served; for
  // each (item, step): the cells adjacent to any workstation of that type.
  std::vector<uint64_t> required_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_SCENARIO_H_
