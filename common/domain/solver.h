// The exact optimal planner (SPEC section 2, "The exact optimum"). Every
// successful plan makes the same valid pick-ups and places, and collisions or
// invalid actions only cost, so the best score is the plan with the fewest
// moves. The planner searches over (agent cell x item states) but only stops
// the agent at cells where it performs a valid pick-up or place: a layered
// dynamic programme over those actions, joined by grid shortest paths. The
// pick-up/place rules are those of Factory::TryPickUp/TryPlace, unrolled per
// search node for speed (debug builds assert they agree; the tests compare the
// planner with an exhaustive search that uses only Factory::Step).
// OptimalScore searches the same graph best-first (A*, with a lower bound on
// the moves still needed), which finds the same optimum about five times
// faster but not necessarily the same one of several equally short plans.
#ifndef SCOE_COMMON_DOMAIN_SOLVER_H_
#define SCOE_COMMON_DOMAIN_SOLVER_H_

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "absl/base/attributes.h"
#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"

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
  // Only the optimal score, by the best-first search (the same errors).
  absl::StatusOr<int> OptimalScore(const Scenario& scenario);

 private:
  // One state right after a valid pick-up or place.
  struct Node {
    FactoryState state;
    int cost;    // moves so far
    int parent;  // index into nodes_, -1 for the root
    int action;  // the pick-up or place done at the agent's cell
  };

  // Checks the scenario and fills the per-scenario tables below.
  absl::Status Prepare(const Scenario& scenario, const Factory& factory);
  // Calls visit(next, moves, action) for every state right after the next
  // valid pick-up or place the agent can walk to from `s` (increasing cell
  // order), `moves` the walk's length.
  template <typename Visit>
  void ForEachSuccessor(const Factory& factory, const FactoryState& s,
                        Visit&& visit) const;
  // Starts a generation of the state index (every state unclaimed).
  void NewGeneration();
  // The node slot of `s` in this generation; claims it for `node` (and says
  // so) if it was unclaimed. Inlined: the searches' innermost step.
  ABSL_ATTRIBUTE_ALWAYS_INLINE std::pair<int*, bool> Claim(
      const FactoryState& s, int node);
  std::pair<int*, bool> ClaimHashed(const FactoryState& s, int node);
  // The fewest moves that finish every item (-1: none): the layered
  // programme, which keeps every state's first-found best parent (the plan),
  // and the best-first search.
  int LayeredSearch(const Factory& factory);
  int BestFirstSearch(const Factory& factory);
  // A lower bound on the moves from `s` to the end (consistent: it drops by
  // at most the moves of any step), from the tables PrepareBounds fills.
  void PrepareBounds();
  ABSL_ATTRIBUTE_ALWAYS_INLINE int LowerBound(const FactoryState& s) const;
  absl::StatusOr<int> CheckFits(int moves) const;

  const FactoryLayout* layout_;
  ScenarioSpace space_;
  // Buffers reused between calls.
  std::vector<Node> nodes_;
  std::vector<int> layer_, next_;
  std::vector<std::vector<int>> buckets_;  // best-first: node ids by bound
  // Per scenario: the service cells (reachable free cells next to a
  // workstation), those next to each workstation and to each type.
  std::vector<int> service_;
  std::array<int8_t, kMaxCells> service_index_{};
  std::array<uint64_t, kMaxWorkstations> ws_cells_{};
  std::array<uint64_t, 26> type_cells_{};
  // Per cell, the adjacent workstations in the tie order N, E, S, W; -1 ends.
  std::array<std::array<int8_t, 4>, kMaxCells> adjacent_ws_{};
  // dist_[j][c]: moves between service cell j (j == ns: the start) and cell c.
  std::vector<std::array<int16_t, kMaxCells>> dist_;
  // The bound's tables: from service cell j (or the start) to the nearest
  // cell next to workstation w / next to a workstation of type t; from a cell
  // next to w to one next to type t; from next to type t1 to next to t2; and
  // per item and progress p, the carries after its step p (0-based) is done.
  std::vector<std::array<int, kMaxWorkstations>> to_ws_;
  std::vector<std::array<int, 26>> to_type_;
  std::array<std::array<int, 26>, kMaxWorkstations> ws_to_type_{};
  std::array<std::array<int, 26>, 26> type_to_type_{};
  std::array<std::array<int, kMaxSequence + 1>, kMaxItems> later_carries_{};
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

#endif  // SCOE_COMMON_DOMAIN_SOLVER_H_
