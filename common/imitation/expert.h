// The planner as a teacher: for one scenario, the fewest actions that finish
// every item from ANY state (not only the start, as Solver plans), and the
// set of actions that begin such a shortest finish. Every finish makes the
// same valid pick-ups and places and wrong actions only cost, so a shortest
// finish is an optimal one (the argument of common/domain/solver.h); the
// tests check the start's value against Solver. The search is a memoised
// recursion over the states right after a valid pick-up or place, joined by
// grid shortest paths. Not thread-safe (it keeps its memo).
#ifndef SCOE_COMMON_IMITATION_EXPERT_H_
#define SCOE_COMMON_IMITATION_EXPERT_H_

#include <array>
#include <cstdint>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "common/domain/layout.h"
#include "common/domain/smart_factory.h"

namespace scoe {

// A state without its clock as one number (58 bits: 6 per item byte, the
// carried item, the agent's cell); two states with the same key act alike.
uint64_t StateKey(const FactoryState& s);

class Expert {
 public:
  // `layout` must outlive the expert; `obstacles` a valid scenario's mask.
  Expert(const FactoryLayout& layout, uint64_t obstacles);
  Expert(const Expert&) = delete;
  Expert& operator=(const Expert&) = delete;

  inline static constexpr int kUnfinishable = -1;

  // The fewest actions from `s` (its clock ignored) to finish every item, or
  // kUnfinishable.
  int ActionsToGo(const FactoryState& s);
  // Bit a set for every action a that starts a shortest finish from `s`;
  // 0 when every item is finished or none can be.
  uint8_t OptimalActions(const FactoryState& s);
  // The lowest-index optimal action, or -1 when there is none.
  int FirstOptimalAction(const FactoryState& s);

  const Factory& factory() const { return factory_; }

 private:
  const FactoryLayout* layout_;
  Factory factory_;
  // Free cells next to a workstation that the start reaches.
  std::vector<int> service_;
  // dist_[a][b]: moves from free cell a to free cell b (-1: unreachable).
  std::vector<std::array<int16_t, kMaxCells>> dist_;
  absl::flat_hash_map<uint64_t, int> memo_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_IMITATION_EXPERT_H_
