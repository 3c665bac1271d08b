// The exact optimal planner (SPEC section 2, "The exact optimum"). Every
// successful plan makes the same valid pick-ups and places, and collisions or
// invalid actions only cost, so the best score is the plan with the fewest
// moves. The planner searches over (agent cell x item states) but only stops
// the agent at cells where it performs a valid pick-up or place: a layered
// dynamic programme over those actions, joined by grid shortest paths. The
// pick-up/place rules are those of Factory::TryPickUp/TryPlace, unrolled per
// search node for speed (debug builds assert they agree; the tests compare the
// planner with an exhaustive search that uses only Factory::Step).
#ifndef SCOE_COMMON_SOLVER_H_
#define SCOE_COMMON_SOLVER_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/layout.h"
#include "common/scenario.h"
#include "common/smart_factory.h"

namespace scoe {

struct Solution {
  int score = 0;          // undiscounted return of the plan
  int moves = 0;          // move actions in it
  std::vector<int> plan;  // actions, see Action
};

// Comma-separated letters, e.g. "E,E,S,P".
std::string FormatPlan(const std::vector<int>& plan);
// The inverse of FormatPlan: comma-separated action letters (N, E, S, W, P,
// D), whitespace around each allowed; empty or blank text is the empty plan.
// The error names the first unknown entry.
absl::StatusOr<std::vector<int>> ParsePlan(absl::string_view text);

// Reusable planner (keeps its buffers between calls; not thread-safe).
class Solver {
 public:
  explicit Solver(const FactoryLayout& layout);
  // InvalidArgument for a scenario that breaks a validity rule; NotFound when
  // no plan fits within max_steps.
  absl::StatusOr<Solution> Solve(const Scenario& scenario);
  // Only the optimal score (skips building the plan).
  absl::StatusOr<int> OptimalScore(const Scenario& scenario);

 private:
  absl::StatusOr<Solution> Run(const Scenario& scenario, bool want_plan);

  // One state right after a valid pick-up or place.
  struct Node {
    FactoryState state;
    int cost;    // moves so far
    int parent;  // index into nodes_, -1 for the root
    int action;  // the pick-up or place done at the agent's cell
  };

  const FactoryLayout* layout_;
  ScenarioSpace space_;
  // Buffers reused between calls.
  std::vector<Node> nodes_;
  std::vector<int> layer_, next_;
  std::vector<int> service_;
  std::array<int8_t, kMaxCells> service_index_{};
  // Per cell, the adjacent workstations in the tie order N, E, S, W; -1 ends.
  std::array<std::array<int8_t, 4>, kMaxCells> adjacent_ws_{};
  // dist_[j][c]: moves between service cell j (j == ns: the start) and cell c.
  std::vector<std::array<int16_t, kMaxCells>> dist_;
  // Per layer, the node of each state. Dense (array indexed by a mixed-radix
  // state number, entries stamped with the layer) when the layout's state
  // space is small, as the default one is; a hash map otherwise.
  std::array<std::array<int, 64>, kMaxItems>
      sub_index_{};  // item byte -> digit
  std::array<int64_t, kMaxItems> stride_{};
  int64_t dense_size_ = 0;  // 0: use index_
  struct Slot {
    uint32_t stamp = 0;  // the generation that wrote `node`
    int node = 0;
  };
  std::vector<Slot> slots_;
  uint32_t generation_ = 0;
  absl::flat_hash_map<uint64_t, int> index_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_SOLVER_H_
