// The exact optimal planner (SPEC section 2, "The exact optimum"). Every
// successful plan makes the same valid pick-ups and places, and collisions or
// invalid actions only cost, so the best score is the plan with the fewest
// moves. The planner searches over (agent cell x item states) but only stops
// the agent at cells where it performs a valid pick-up or place: a layered
// dynamic programme over those actions, joined by grid shortest paths. Plans
// use the environment's own pick-up/place rules (Factory::TryPickUp/TryPlace).
#ifndef SCOE_COMMON_SOLVER_H_
#define SCOE_COMMON_SOLVER_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/layout.h"
#include "common/scenario.h"

namespace scoe {

struct Solution {
  int score = 0;        // undiscounted return of the plan
  int moves = 0;        // move actions in it
  std::vector<int> plan;  // actions, see Action
};

// Comma-separated letters, e.g. "E,E,S,P".
std::string FormatPlan(const std::vector<int>& plan);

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

  const FactoryLayout* layout_;
  ScenarioSpace space_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_SOLVER_H_
