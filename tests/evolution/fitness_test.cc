// The GA's fitness functions and the exact-optimum cache
// (common/evolution/fitness.h), against hand-computed values on a small layout
// whose optima are known.
#include "common/evolution/fitness.h"

#include <algorithm>
#include <numeric>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/solver.h"
#include "common/eval/optima_cache.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

// 2x5: A at (0,0), B at (0,4), start (0,2); one item from A to B. Optimal
// scores (tests/solver_test.cc): obstacle at (1,2) 197 (3 moves), at (0,1)
// 193 (7 moves). Scores lie in 150 * -100 .. 2 * 100.
constexpr char kTwoRows[] =
    "rows: 2 cols: 5 start { x: 0 y: 2 } num_obstacles: 1\n"
    "workstations { type: \"A\" cell { x: 0 y: 0 } }\n"
    "workstations { type: \"B\" cell { x: 0 y: 4 } }\n"
    "items { start_workstation: 0 sequence: \"B\" }\n";

FactoryLayout MustParse(const std::string& text) {
  auto l = ParseLayout(text, "test layout");
  EXPECT_TRUE(l.ok()) << l.status();
  return *l;
}

uint64_t MaskOf(const FactoryLayout& l, const std::string& text) {
  auto s = ParseScenario(l, text);
  EXPECT_TRUE(s.ok()) << s.status();
  return s->Canonical().Mask();
}

EpisodeSummary Outcome(int score, bool success, int steps) {
  EpisodeSummary o;
  o.set_score(score);
  o.set_success(success);
  o.set_steps(steps);
  return o;
}

std::unique_ptr<FitnessFunction> Make(const std::string& name,
                                      const FactoryLayout& l) {
  auto f = MakeFitness(name, l);
  EXPECT_TRUE(f.ok()) << f.status();
  return f.ok() ? std::move(*f) : nullptr;
}

TEST(FitnessTest, ScoreBounds) {
  const ScoreBounds two = ScoreBoundsOf(MustParse(kTwoRows));
  EXPECT_EQ(two.hi, 200);     // pick-up and place, +100 each
  EXPECT_EQ(two.lo, -15000);  // 150 steps of -100
  // The default layout: 5 items of 1, 2, 3, 1 and 2 steps, each step a
  // pick-up and a place: 18 valid actions.
  EXPECT_EQ(ScoreBoundsOf(DefaultLayout()).hi, 1800);
  EXPECT_EQ(ScoreBoundsOf(DefaultLayout()).lo, -15000);
}

TEST(FitnessTest, NamesAndErrors) {
  EXPECT_EQ(FitnessNames(),
            (std::vector<std::string>{"score", "regret", "failure"}));
  for (const std::string& name : FitnessNames()) {
    EXPECT_EQ(Make(name, DefaultLayout())->name(), name);
  }
  auto bad = MakeFitness("hardness", DefaultLayout());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(),
            "ga.fitness: 'hardness' (allowed: score, regret, failure)");
  // A layout whose scores span more than the integer fitness can separate.
  const FactoryLayout huge = MustParse(absl::StrCat(
      kTwoRows, "max_steps: 10000 rewards { collision: -1000000 }"));
  auto f = MakeFitness("failure", huge);
  ASSERT_FALSE(f.ok());
  EXPECT_THAT(std::string(f.status().message()),
              HasSubstr("-10000000000 to 200"));
  EXPECT_TRUE(MakeFitness("regret", huge).ok());
}

TEST(FitnessTest, HandComputedValues) {
  const FactoryLayout l = MustParse(kTwoRows);
  SolvedOptima optima(l);
  const uint64_t open = MaskOf(l, "1,2"), detour = MaskOf(l, "0,1");
  ASSERT_EQ(*optima.Get(open), 197);
  ASSERT_EQ(*optima.Get(detour), 193);
  // The greedy agent: solves (1,2) with two extra moves (195); fails (0,1)
  // at -250 and (1,2) at -100 (another agent).
  struct Case {
    uint64_t mask;
    EpisodeSummary outcome;
    int score, regret, failure;
  };
  const int span = 200 - (-15000) + 1;
  const Case cases[] = {
      {open, Outcome(195, true, 7), 195, -(197 - 195), span - 2},
      {detour, Outcome(-250, false, 150), -250, -(193 + 250), -443},
      {open, Outcome(-100, false, 150), -100, -(197 + 100), -297},
      {detour, Outcome(193, true, 9), 193, 0, span},
  };
  auto score = Make("score", l), regret = Make("regret", l),
       failure = Make("failure", l);
  EXPECT_FALSE(score->needs_optimum());
  EXPECT_TRUE(regret->needs_optimum());
  EXPECT_TRUE(failure->needs_optimum());
  std::vector<int> by_score, by_regret, by_failure;
  for (const Case& c : cases) {
    const int optimum = *optima.Get(c.mask);
    EXPECT_EQ(score->Of(c.outcome, optimum), c.score);
    EXPECT_EQ(score->Of(c.outcome, 12345), c.score);  // ignores the optimum
    EXPECT_EQ(regret->Of(c.outcome, optimum), c.regret);
    EXPECT_EQ(failure->Of(c.outcome, optimum), c.failure);
    by_score.push_back(c.score);
    by_regret.push_back(c.regret);
    by_failure.push_back(c.failure);
  }
  // What the GA (lower first) makes of them.
  auto order = [](const std::vector<int>& f) {
    std::vector<int> idx(f.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(),
                     [&](int a, int b) { return f[a] < f[b]; });
    return idx;
  };
  EXPECT_EQ(order(by_score), (std::vector<int>{1, 2, 3, 0}));
  EXPECT_EQ(order(by_regret), (std::vector<int>{1, 2, 0, 3}));
  // Unsolved first (most regret first), then solved (most regret first).
  EXPECT_EQ(order(by_failure), (std::vector<int>{1, 2, 0, 3}));
  // A failure with no regret still comes before a success with the most
  // regret the layout allows.
  EXPECT_LT(failure->Of(Outcome(193, false, 150), 193),
            failure->Of(Outcome(-15000, true, 150), 200));
}

TEST(FitnessTest, SolvedOptimaSolvesOnceAndReportsErrors) {
  const FactoryLayout l = MustParse(kTwoRows);
  SolvedOptima optima(l);
  Solver solver(l);
  ScenarioSpace space(l);
  for (uint64_t m : space.EnumerateMasks()) {
    EXPECT_EQ(*optima.Get(m), *solver.OptimalScore(ScenarioFromMask(m)));
  }
  const size_t all = optima.size();
  EXPECT_EQ(all, space.EnumerateMasks().size());
  EXPECT_EQ(*optima.Get(MaskOf(l, "1,2")), 197);  // cached
  EXPECT_EQ(optima.size(), all);
  // The start cell (0,2) is no place for an obstacle.
  auto invalid = optima.Get(MaskOf(l, "0,2"));
  EXPECT_EQ(invalid.status().code(), absl::StatusCode::kInvalidArgument);
  // 9 steps needed, 8 allowed.
  const FactoryLayout eight = MustParse(absl::StrCat(kTwoRows, "max_steps: 8"));
  SolvedOptima short_steps(eight);
  EXPECT_EQ(short_steps.Get(MaskOf(l, "0,1")).status().code(),
            absl::StatusCode::kNotFound);
  EXPECT_EQ(*short_steps.Get(MaskOf(l, "1,2")), 197);
  EXPECT_EQ(short_steps.size(), 1u);
}

}  // namespace
}  // namespace scoe
