// The split rule against fixed values; the expert (the planner from any
// state) against the project's planner at the start and against a
// breadth-first search that knows only Factory::Step at arbitrary states.
#include "common/imitation/expert.h"

#include <cstdint>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"
#include "common/imitation/scenario_split.h"
#include "gtest/gtest.h"
#include "tests/testing/dqn_fixtures.h"

namespace scoe {
namespace {

FactoryLayout Default() {
  return ::scoe::testing::MustOk(LoadLayout(""), "LoadLayout");
}

// --- the split -------------------------------------------------------------

TEST(ScenarioSplitTest, HashMatchesTheRuleOnFixedMasks) {
  // splitmix64's first output for seed 0, and two more by hand (Python).
  EXPECT_EQ(SplitHash(0), 0xe220a8397b1dcdafULL);
  EXPECT_EQ(SplitHash(1), 0x910a2dec89025cc1ULL);
  const uint64_t m = (1ULL << 10) | (1ULL << 20) | (1ULL << 30) | (1ULL << 40);
  EXPECT_EQ(SplitHash(m), 0x2d486601f1db9176ULL);
  EXPECT_FALSE((HalfOf(0) == Half::kTraining));
  EXPECT_TRUE((HalfOf(m) == Half::kTraining));
}

TEST(ScenarioSplitTest, HalvesPartitionTheDefaultSpace) {
  const FactoryLayout l = Default();
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  const auto training = MasksInSelection(HalfSelection::kTraining, all);
  const auto sealed = MasksInSelection(HalfSelection::kSealed, all);
  EXPECT_EQ(MasksInSelection(HalfSelection::kAll, all).size(), all.size());
  EXPECT_EQ(training.size() + sealed.size(), all.size());
  // About half each (a binomial(229765, 1/2) is within 1% of half).
  EXPECT_NEAR(static_cast<double>(training.size()) / all.size(), 0.5, 0.01);
  for (uint64_t mask : sealed) ASSERT_FALSE((HalfOf(mask) == Half::kTraining));
  auto bad = ParseHalfSelection("test");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("allowed: training, sealed, all"),
            absl::string_view::npos);
  EXPECT_EQ(*ParseHalfSelection("sealed"), HalfSelection::kSealed);
}

// --- the expert --------------------------------------------------------------

// Fewest actions to finish from `s`, by breadth-first search over whole
// states with Factory::Step alone (the clock reset before every step).
int ReferenceActionsToGo(const Factory& f, FactoryState s) {
  if (f.AllFinished(s)) return 0;
  s.t = 0;
  std::vector<FactoryState> layer = {s}, next;
  absl::flat_hash_set<uint64_t> seen = {StateKey(s)};
  for (int depth = 1; !layer.empty(); ++depth) {
    next.clear();
    for (const FactoryState& x : layer) {
      for (int a = 0; a < kNumActions; ++a) {
        FactoryState y = x;
        const StepResult r = f.Step(y, a);
        if (r.success) return depth;
        y.t = 0;
        if (seen.insert(StateKey(y)).second) next.push_back(y);
      }
    }
    layer.swap(next);
  }
  return Expert::kUnfinishable;
}

// The start's value against Solver, and the optimal actions followed from
// the start give Solver's optimal score in that many actions.
TEST(ExpertTest, StartValueAndGreedyPlanMatchTheSolver) {
  const FactoryLayout l = Default();
  const ScenarioSpace space(l);
  Solver solver(l);
  Rng rng(7);
  int valid_ops = 0;
  for (int i = 0; i < l.num_items; ++i) valid_ops += 2 * l.item_length[i];
  for (int n = 0; n < 150; ++n) {
    const Scenario sc = space.Sample(rng);
    auto best = solver.Solve(sc);
    ASSERT_TRUE(best.ok()) << best.status();
    Expert expert(l, sc.Mask());
    FactoryState s = expert.factory().Initial();
    const int to_go = expert.ActionsToGo(s);
    ASSERT_GT(to_go, 0);
    EXPECT_EQ(valid_ops * l.reward_valid + (to_go - valid_ops) * l.reward_move,
              best->score)
        << FormatScenario(l, sc);
    int score = 0, steps = 0;
    StepResult r;
    do {
      const int a = expert.FirstOptimalAction(s);
      ASSERT_GE(a, 0);
      r = expert.factory().Step(s, a);
      score += static_cast<int>(r.reward);
      ++steps;
    } while (!r.done);
    EXPECT_TRUE(r.success);
    EXPECT_EQ(score, best->score);
    EXPECT_EQ(steps, to_go);
  }
}

// At states off any optimal path (random walks), the value is the
// breadth-first search's and the optimal set is exactly the actions whose
// successor is one action closer.
TEST(ExpertTest, AnyStateMatchesBreadthFirstSearch) {
  struct Case {
    FactoryLayout layout;
    int scenarios;
    int walks;
  };
  const Case cases[] = {{::scoe::testing::TinyLayout(), 8, 30},
                        {Default(), 3, 6}};
  Rng rng(11);
  int checked = 0, off_path = 0;
  for (const Case& c : cases) {
    const ScenarioSpace space(c.layout);
    for (int n = 0; n < c.scenarios; ++n) {
      const Scenario sc = space.Sample(rng);
      Expert expert(c.layout, sc.Mask());
      const Factory& f = expert.factory();
      for (int w = 0; w < c.walks; ++w) {
        FactoryState s = f.Initial();
        const int length = static_cast<int>(rng.Uniform(25));
        for (int k = 0; k < length; ++k) {
          FactoryState t = s;
          const StepResult r = f.Step(t, static_cast<int>(rng.Uniform(6)));
          if (r.done) break;
          s = t;
        }
        s.t = 0;
        const int want = ReferenceActionsToGo(f, s);
        ASSERT_EQ(expert.ActionsToGo(s), want);
        const uint8_t set = expert.OptimalActions(s);
        for (int a = 0; a < kNumActions; ++a) {
          FactoryState t = s;
          const StepResult r = f.Step(t, a);
          const int after = r.success ? 0 : ReferenceActionsToGo(f, t);
          EXPECT_EQ(((set >> a) & 1) != 0, after == want - 1) << "action " << a;
        }
        if (expert.FirstOptimalAction(f.Initial()) !=
            expert.FirstOptimalAction(s)) {
          ++off_path;
        }
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 8 * 30 + 3 * 6);
  EXPECT_GT(off_path, 20);  // the walks really leave the start's plan
}

}  // namespace
}  // namespace scoe
