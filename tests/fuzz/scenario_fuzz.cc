// Fuzzes ParseScenario (the "x,y;x,y;x,y;x,y" text form) on the default
// layout. Invariants: a refusal is InvalidArgument with a message; an
// accepted scenario has its cells on the grid and round-trips through
// FormatScenario; its canonical form is sorted with the same cells; the
// validity check agrees with the exact planner, and the planner's plan,
// replayed, finishes the task with the score it claims, which OptimalScore's
// best-first search finds too.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  static const FactoryLayout& layout = DefaultLayout();
  static const ScenarioSpace* space = new ScenarioSpace(layout);
  static Solver* solver = new Solver(layout);
  const absl::string_view text(reinterpret_cast<const char*>(data), size);

  auto s = ParseScenario(layout, text);
  if (!s.ok()) {
    fuzz::ExpectRefusal(s.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(s->size >= 0 && s->size <= kMaxObstacles);
  for (int i = 0; i < s->size; ++i) FUZZ_CHECK(s->cells[i] < layout.num_cells);
  auto again = ParseScenario(layout, FormatScenario(layout, *s));
  FUZZ_CHECK(again.ok() && *again == *s);
  const Scenario c = s->Canonical();
  FUZZ_CHECK(c.size == s->size && c.Mask() == s->Mask());
  FUZZ_CHECK(std::is_sorted(c.cells.begin(), c.cells.begin() + c.size));

  const absl::Status valid = space->Check(*s);
  auto solution = solver->Solve(*s);
  FUZZ_CHECK(valid.ok() == solution.ok());
  if (!valid.ok()) {
    fuzz::ExpectRefusal(valid, {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  const Factory factory(layout, *s);
  FactoryState state = factory.Initial();
  int score = 0;
  bool success = false;
  for (int a : solution->plan) {
    FUZZ_CHECK(!success);
    const StepResult r = factory.Step(state, a);
    score += static_cast<int>(r.reward);
    success = r.success;
  }
  FUZZ_CHECK(success && score == solution->score);
  // The best-first search finds the layered programme's optimum.
  auto best = solver->OptimalScore(*s);
  FUZZ_CHECK(best.ok() && *best == solution->score);
  return 0;
}
