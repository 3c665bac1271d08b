// The exact planner: hand-computed optima on tiny layouts, agreement with an
// exhaustive search over the full state space that uses only Factory::Step,
// plans that replay to exactly the reported score, and "valid per Check" ==
// "the planner finds a plan".
#include "common/domain/solver.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "common/base/rng.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

FactoryLayout MustParse(const std::string& text) {
  auto l = ParseLayout(text, "test layout");
  EXPECT_TRUE(l.ok()) << l.status();
  return l.ok() ? *l : FactoryLayout();
}

Scenario MustParseScenario(const FactoryLayout& l, const std::string& text) {
  auto s = ParseScenario(l, text);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : Scenario{};
}

// Replays `plan` through Factory::Step; returns the score, sets `success`.
int Replay(const FactoryLayout& l, const Scenario& s,
           const std::vector<int>& plan, bool* success) {
  const Factory f(l, s);
  FactoryState st = f.Initial();
  int score = 0;
  *success = false;
  for (size_t k = 0; k < plan.size(); ++k) {
    EXPECT_FALSE(*success) << "plan continues after success";
    const StepResult r = f.Step(st, plan[k]);
    score += static_cast<int>(r.reward);
    *success = r.success;
    if (r.done && k + 1 < plan.size())
      ADD_FAILURE() << "done before the plan ends";
  }
  return score;
}

// Exhaustive search using only Factory::Step. The state graph (without the
// step counter) is built by breadth-first search; then the best return over
// every action sequence of at most max_steps actions is computed by backward
// induction over the remaining steps, and the fewest actions to success by the
// breadth-first distances.
struct Exhaustive {
  int best_return = 0;
  int fewest_actions = -1;  // -1: success is unreachable
  size_t states = 0;
};

uint64_t StateKey(const FactoryState& s) {
  // An item uses 6 bits of its byte; agent and carried go in the top bits.
  uint64_t key = 0;
  for (int i = 0; i < kMaxItems; ++i) {
    key |= static_cast<uint64_t>(s.items[i] & 63) << (6 * i);
  }
  return key | uint64_t{s.agent} << 48 |
         uint64_t{static_cast<uint8_t>(s.carried)} << 56;
}

Exhaustive Search(const FactoryLayout& l, uint64_t obstacles,
                  bool with_returns = true) {
  const Factory f(l, obstacles);
  std::vector<FactoryState> states = {f.Initial()};
  std::vector<int> depth = {0};
  absl::flat_hash_map<uint64_t, int> index = {{StateKey(states[0]), 0}};
  struct Edge {
    int to;  // -1: the action finishes the task
    int reward;
  };
  std::vector<std::array<Edge, kNumActions>> edges;
  Exhaustive out;
  for (size_t i = 0; i < states.size(); ++i) {
    std::array<Edge, kNumActions> e;
    for (int a = 0; a < kNumActions; ++a) {
      FactoryState s = states[i];
      s.t = 0;
      const StepResult r = f.Step(s, a);
      e[a].reward = static_cast<int>(r.reward);
      if (r.success) {
        e[a].to = -1;
        if (out.fewest_actions < 0) out.fewest_actions = depth[i] + 1;
        continue;
      }
      s.t = 0;
      auto [it, inserted] =
          index.try_emplace(StateKey(s), static_cast<int>(states.size()));
      if (inserted) {
        states.push_back(s);
        depth.push_back(depth[i] + 1);
      }
      e[a].to = it->second;
    }
    edges.push_back(e);
  }
  out.states = states.size();
  if (!with_returns) return out;
  std::vector<int> value(states.size(), 0), next(states.size());
  for (int remaining = 1; remaining <= l.max_steps; ++remaining) {
    for (size_t i = 0; i < states.size(); ++i) {
      int best = std::numeric_limits<int>::min();
      for (const Edge& e : edges[i]) {
        best = std::max(best, e.reward + (e.to < 0 ? 0 : value[e.to]));
      }
      next[i] = best;
    }
    value.swap(next);
  }
  out.best_return = value[0];
  return out;
}

// Solves, replays the plan and compares with the exhaustive search.
void ExpectOptimal(const FactoryLayout& l, const Scenario& s) {
  Solver solver(l);
  auto sol = solver.Solve(s);
  ASSERT_TRUE(sol.ok()) << sol.status();
  bool success;
  EXPECT_EQ(Replay(l, s, sol->plan, &success), sol->score);
  EXPECT_TRUE(success);
  EXPECT_EQ(static_cast<int>(sol->plan.size()),
            sol->moves + l.total_valid_actions);
  const Exhaustive ex = Search(l, s.Mask());
  EXPECT_EQ(ex.best_return, sol->score) << FormatScenario(l, s);
  EXPECT_EQ(ex.fewest_actions, static_cast<int>(sol->plan.size()));
  auto score = solver.OptimalScore(s);
  ASSERT_TRUE(score.ok());
  EXPECT_EQ(*score, sol->score);
}

// 1x3: start (0,0), free (0,1), A at (0,2) holding an item that needs an A.
constexpr char kCorridor[] =
    "rows: 1 cols: 3 start { x: 0 y: 0 } num_obstacles: 0\n"
    "workstations { type: \"A\" cell { x: 0 y: 2 } }\n"
    "items { start_workstation: 0 sequence: \"A\" }\n";

// 2x5: A at (0,0), B at (0,4), start (0,2); one item from A to B.
constexpr char kTwoRows[] =
    "rows: 2 cols: 5 start { x: 0 y: 2 } num_obstacles: 1\n"
    "workstations { type: \"A\" cell { x: 0 y: 0 } }\n"
    "workstations { type: \"B\" cell { x: 0 y: 4 } }\n"
    "items { start_workstation: 0 sequence: \"B\" }\n";

TEST(SolverTest, HandComputedCorridor) {
  const FactoryLayout l = MustParse(kCorridor);
  Solver solver(l);
  auto sol = solver.Solve(Scenario{});
  ASSERT_TRUE(sol.ok()) << sol.status();
  // One move east, pick up, place back at the same A: 2 * 100 - 1.
  EXPECT_EQ(sol->score, 199);
  EXPECT_EQ(sol->moves, 1);
  EXPECT_EQ(FormatPlan(sol->plan), "E,P,D");
  ExpectOptimal(l, Scenario{});
}

TEST(SolverTest, HandComputedDetour) {
  const FactoryLayout l = MustParse(kTwoRows);
  Solver solver(l);
  // Obstacle out of the way at (1,2): W to (0,1), pick, E E to (0,3), place.
  auto open = solver.Solve(MustParseScenario(l, "1,2"));
  ASSERT_TRUE(open.ok()) << open.status();
  EXPECT_EQ(open->moves, 3);
  EXPECT_EQ(open->score, 197);
  EXPECT_EQ(FormatPlan(open->plan), "W,P,E,E,D");
  // Obstacle at (0,1): A is served only from (1,0), three moves away (S W W);
  // then four moves to (0,3) or (1,4).
  const Scenario blocked = MustParseScenario(l, "0,1");
  auto detour = solver.Solve(blocked);
  ASSERT_TRUE(detour.ok()) << detour.status();
  EXPECT_EQ(detour->moves, 7);
  EXPECT_EQ(detour->score, 193);
  EXPECT_THAT(FormatPlan(detour->plan), ::testing::StartsWith("S,W,W,P,"));
  ExpectOptimal(l, blocked);
  // Every obstacle cell of this layout.
  for (const char* cell : {"0,1", "0,3", "1,0", "1,1", "1,2", "1,3", "1,4"}) {
    const Scenario s = MustParseScenario(l, cell);
    if (ScenarioSpace(l).IsValid(s)) ExpectOptimal(l, s);
  }
}

TEST(SolverTest, HandComputedCustomRewards) {
  const FactoryLayout l = MustParse(absl::StrCat(
      kTwoRows,
      "rewards { move: -3 collision: -9 valid_action: 7 invalid_action: -4 }"));
  Solver solver(l);
  auto sol = solver.Solve(MustParseScenario(l, "0,1"));
  ASSERT_TRUE(sol.ok());
  EXPECT_EQ(sol->score, 2 * 7 - 7 * 3);
}

TEST(SolverTest, MaxStepsTooSmallIsNotFound) {
  const FactoryLayout three =
      MustParse(absl::StrCat(kCorridor, "max_steps: 3"));
  EXPECT_TRUE(Solver(three).Solve(Scenario{}).ok());
  const FactoryLayout two = MustParse(absl::StrCat(kCorridor, "max_steps: 2"));
  auto sol = Solver(two).Solve(Scenario{});
  ASSERT_FALSE(sol.ok());
  EXPECT_TRUE(absl::IsNotFound(sol.status()));
  EXPECT_THAT(std::string(sol.status().message()), HasSubstr("max_steps 2"));
  auto score = Solver(two).OptimalScore(Scenario{});
  ASSERT_FALSE(score.ok());
  EXPECT_EQ(score.status(), sol.status());
}

TEST(SolverTest, TieRulesAreFollowed) {
  // Two items at one workstation; the lowest index is picked first, so the
  // plan is forced through item 0 even though item 1 is nearer its target.
  const FactoryLayout l = MustParse(
      "rows: 3 cols: 5 start { x: 1 y: 2 } num_obstacles: 0\n"
      "workstations { type: \"A\" cell { x: 0 y: 2 } }\n"
      "workstations { type: \"B\" cell { x: 2 y: 0 } }\n"
      "workstations { type: \"C\" cell { x: 2 y: 4 } }\n"
      "items { start_workstation: 0 sequence: \"B\" }\n"
      "items { start_workstation: 0 sequence: \"C\" }\n");
  ExpectOptimal(l, Scenario{});
}

TEST(SolverTest, AgreesWithExhaustiveSearchOnSmallLayouts) {
  const FactoryLayout l = MustParse(
      "rows: 4 cols: 4 start { x: 0 y: 0 } num_obstacles: 2 max_steps: 40\n"
      "workstations { type: \"A\" cell { x: 1 y: 2 } }\n"
      "workstations { type: \"B\" cell { x: 3 y: 0 } }\n"
      "workstations { type: \"A\" cell { x: 3 y: 3 } }\n"
      "items { start_workstation: 0 sequence: [\"B\", \"A\"] }\n"
      "items { start_workstation: 1 sequence: [\"A\", \"B\", \"A\"] }\n"
      "items { start_workstation: 2 sequence: \"B\" }\n");
  ScenarioSpace space(l);
  int checked = 0;
  for (uint64_t mask : space.EnumerateMasks()) {
    ExpectOptimal(l, ScenarioFromMask(mask));
    if (HasFailure()) return;
    ++checked;
  }
  EXPECT_GT(checked, 50);
}

TEST(SolverTest, AgreesWithExhaustiveSearchOnTheDefaultLayout) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  Rng rng = Rng::Derive(3, "solver-exhaustive");
  ExpectOptimal(l, MustParseScenario(l, "0,0;0,1;0,2;0,3"));
  for (int i = 0; i < 2; ++i) ExpectOptimal(l, space.Sample(rng));
}

TEST(SolverTest, PlansReplayToTheirScore) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  Solver solver(l);
  Rng rng = Rng::Derive(4, "solver-replay");
  for (int i = 0; i < 300; ++i) {
    const Scenario s = space.Sample(rng);
    auto sol = solver.Solve(s);
    ASSERT_TRUE(sol.ok()) << sol.status();
    bool success;
    ASSERT_EQ(Replay(l, s, sol->plan, &success), sol->score);
    ASSERT_TRUE(success);
    ASSERT_EQ(sol->score, 18 * 100 - sol->moves);
    ASSERT_EQ(static_cast<int>(sol->plan.size()), sol->moves + 18);
    // Genome order does not matter.
    Scenario reversed = s;
    std::reverse(reversed.cells.begin(), reversed.cells.begin() + s.size);
    auto again = solver.Solve(reversed);
    ASSERT_TRUE(again.ok());
    ASSERT_EQ(again->plan, sol->plan);
  }
}

TEST(SolverTest, InvalidScenariosAreInvalidArgument) {
  const FactoryLayout& l = DefaultLayout();
  Solver solver(l);
  for (const char* bad :
       {"0,0;3,4;0,2;0,3", "0,0;1,1;0,2;0,3", "0,0;4,4;0,2;4,4",
        "0,4;0,6;1,5;6,7", "0,2;1,2;2,1;2,0"}) {
    const Scenario s = MustParseScenario(l, bad);
    auto sol = solver.Solve(s);
    ASSERT_FALSE(sol.ok()) << bad;
    EXPECT_TRUE(absl::IsInvalidArgument(sol.status())) << bad;
    EXPECT_EQ(sol.status(), ScenarioSpace(l).Check(s)) << bad;
    EXPECT_FALSE(solver.OptimalScore(s).ok());
  }
}

// Random 4-cell sets: uniform ones (often on a workstation, the start or each
// other) and ones crowded around a workstation or the start (often cutting it
// off). Check's verdict equals the planner's, and for every set without a
// workstation/start/duplicate cell, it equals "the exhaustive search reaches
// success".
TEST(SolverTest, ValidPerCheckIsExactlyPlannerFindsAPlan) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  Solver solver(l);
  Rng rng = Rng::Derive(5, "check-vs-solver");
  int valid = 0, invalid = 0, unreachable = 0, searched = 0;
  for (int i = 0; i < 3000; ++i) {
    Scenario s;
    s.size = 4;
    if (i % 2 == 0) {
      for (int k = 0; k < 4; ++k)
        s.cells[k] = static_cast<uint8_t>(rng.Uniform(56));
    } else {
      // The free neighbours of a workstation or the start, in random order,
      // then random cells two steps away.
      const int w = static_cast<int>(rng.Uniform(6));
      const int centre = w == 5 ? l.start : l.ws_cell[w];
      std::vector<int> near, ring;
      for (int d = 0; d < 4; ++d) {
        const int n = l.neighbour[centre][d];
        if (n < 0) continue;
        if (space.IsCandidate(n)) near.push_back(n);
        for (int e = 0; e < 4; ++e) {
          const int m = l.neighbour[n][e];
          if (m >= 0 && m != centre && space.IsCandidate(m)) ring.push_back(m);
        }
      }
      for (size_t k = near.size(); k > 1; --k) {
        std::swap(near[k - 1], near[rng.Uniform(k)]);
      }
      for (int k = 0; k < 4; ++k) {
        int c = k < static_cast<int>(near.size()) && rng.Bernoulli(0.9)
                    ? near[k]
                    : ring[rng.Uniform(ring.size())];
        s.cells[k] = static_cast<uint8_t>(c);
      }
    }
    const absl::Status check = space.Check(s);
    auto sol = solver.Solve(s);
    ASSERT_EQ(check.ok(), sol.ok()) << FormatScenario(l, s) << ": " << check;
    if (check.ok()) {
      ++valid;
      continue;
    }
    ++invalid;
    EXPECT_TRUE(absl::IsInvalidArgument(sol.status()));
    const uint64_t mask = s.Mask();
    const bool placeable = __builtin_popcountll(mask) == 4 &&
                           !(mask & l.ws_mask) && !((mask >> l.start) & 1);
    if (!placeable) continue;
    ++unreachable;
    // The search is cheap when the agent is cut off; bound the work anyway.
    if (searched < 150) {
      ++searched;
      EXPECT_EQ(Search(l, mask, /*with_returns=*/false).fewest_actions, -1)
          << FormatScenario(l, s) << " was rejected (" << check
          << ") yet a success is reachable";
    }
  }
  EXPECT_GT(valid, 500);
  EXPECT_GT(invalid, 500);
  EXPECT_GT(unreachable, 100);
  // And valid ones are reachable per the search (a few, it is slower).
  Rng rng2 = Rng::Derive(6, "check-vs-search");
  for (int i = 0; i < 3; ++i) {
    EXPECT_GT(Search(l, space.Sample(rng2).Mask(), false).fewest_actions, 0);
  }
}

// Every valid scenario of the default layout fits in max_steps 150, and the
// best-first search (OptimalScore) finds the layered programme's optimum:
// checked on every 16th of the enumeration (all of them take about a minute;
// a run over all found 30 to 46 moves, and the same optimum both ways).
TEST(SolverTest, ValidDefaultScenariosHaveAPlan) {
  const FactoryLayout& l = DefaultLayout();
  Solver solver(l);
  int worst = 0, best = 1 << 30;
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  for (size_t i = 0; i < all.size(); i += 16) {
    const uint64_t m = all[i];
    auto sol = solver.Solve(ScenarioFromMask(m));
    ASSERT_TRUE(sol.ok()) << sol.status();
    auto score = solver.OptimalScore(ScenarioFromMask(m));
    ASSERT_TRUE(score.ok()) << score.status();
    ASSERT_EQ(*score, sol->score) << FormatScenario(l, ScenarioFromMask(m));
    worst = std::max(worst, sol->moves);
    best = std::min(best, sol->moves);
  }
  std::printf("moves: fewest %d, most %d\n", best, worst);
  EXPECT_GE(best, 30);
  EXPECT_LE(worst + l.total_valid_actions, l.max_steps);
}

}  // namespace
}  // namespace scoe
