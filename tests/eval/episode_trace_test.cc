// Episode traces (common/eval/episode_trace.h) and the failure atlas
// (common/eval/failure_atlas.h): a greedy trace ends exactly as the lockstep
// evaluator's episode (loop detection included), a plan's trace scores the
// solver's optimum, and the atlas counts and orders the failures it is given.
#include "common/eval/episode_trace.h"

#include <algorithm>
#include <cstdint>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/solver.h"
#include "common/eval/evaluation.h"
#include "common/eval/evaluator.h"
#include "common/eval/failure_atlas.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

// A small network with random weights (one conv layer, unlike the
// evaluator test's): an agent that loops a lot.
nn::Network Untrained(uint64_t seed) {
  const FactoryLayout& l = DefaultLayout();
  nn::NetworkConfig c;
  c.height = l.rows;
  c.width = l.cols;
  c.conv_layers = 1;
  c.filters = 8;
  c.dense_units = 16;
  nn::Network net(c);
  Rng rng(seed);
  net.InitParams(rng);
  return net;
}

TEST(EpisodeTraceTest, GreedyTraceEndsAsTheEvaluatorsEpisode) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<uint64_t> masks = TestSet(l, 91, 120);
  int loops = 0;
  for (uint64_t seed : {1, 2, 3}) {
    nn::Network net = Untrained(seed);
    for (const uint64_t m : masks) {
      const EpisodeOutcome o = EvaluateOne(net, l, m, /*loop_detection=*/true);
      const EpisodeTrace tr = TraceGreedy(net, l, m);
      ASSERT_EQ(tr.score, o.score) << m;
      ASSERT_EQ(tr.success, o.success) << m;
      ASSERT_EQ(tr.steps, o.steps) << m;
      ASSERT_EQ(tr.looped, o.loop_cut) << m;
      ASSERT_EQ(tr.cells.size(), tr.actions.size() + 1);
      ASSERT_EQ(tr.rewards.size(), tr.actions.size());
      if (tr.looped) {
        ++loops;
        ASSERT_GE(tr.loop_start, 0);
        ASSERT_LT(tr.loop_start, static_cast<int>(tr.cells.size()) - 1);
        // The loop closes where it started.
        EXPECT_EQ(tr.cells.back(), tr.cells[tr.loop_start]);
        const std::vector<int> cells = LoopCells(tr);
        ASSERT_FALSE(cells.empty());
        EXPECT_EQ(cells.front(), tr.cells[tr.loop_start]);
      } else {
        EXPECT_EQ(tr.loop_start, -1);
        EXPECT_TRUE(LoopCells(tr).empty());
      }
    }
  }
  // Untrained agents loop a lot: the loop branch was exercised.
  EXPECT_GT(loops, 10);
}

TEST(EpisodeTraceTest, PlanTraceScoresTheOptimum) {
  const FactoryLayout& l = DefaultLayout();
  Solver solver(l);
  for (const uint64_t m : TestSet(l, 5, 20)) {
    auto sol = solver.Solve(ScenarioFromMask(m));
    ASSERT_TRUE(sol.ok()) << sol.status();
    const EpisodeTrace tr = TracePlan(l, m, sol->plan);
    EXPECT_TRUE(tr.success);
    EXPECT_EQ(tr.score, sol->score);
    EXPECT_EQ(tr.actions.size(), sol->plan.size());
    EXPECT_EQ(tr.cells.size(), sol->plan.size() + 1);
    EXPECT_EQ(tr.cells.front(), l.start);
  }
}

TEST(FailureAtlasTest, CountsAndOrdersTheFailures) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<uint64_t> masks = TestSet(l, 17, 200);
  nn::Network net = Untrained(4);
  LockstepEvaluator ev(l, 64);
  std::vector<EpisodeOutcome> outcomes;
  ev.Evaluate(net, masks, &outcomes);
  Solver solver(l);
  std::vector<int> optima;
  for (const uint64_t m : masks) {
    optima.push_back(*solver.OptimalScore(ScenarioFromMask(m)));
  }
  int failed = 0;
  std::vector<int> counts(l.num_cells, 0);
  for (size_t i = 0; i < masks.size(); ++i) {
    if (outcomes[i].success) continue;
    ++failed;
    for (int c = 0; c < l.num_cells; ++c) counts[c] += (masks[i] >> c) & 1;
  }
  ASSERT_GT(failed, 10);
  const FailureAtlas a =
      BuildFailureAtlas(l, net, masks, optima, outcomes, /*worst=*/8);
  EXPECT_EQ(a.rows(), l.rows);
  EXPECT_EQ(a.cols(), l.cols);
  EXPECT_EQ(a.failed(), failed);
  ASSERT_EQ(a.obstacle_counts_size(), l.num_cells);
  for (int c = 0; c < l.num_cells; ++c) {
    EXPECT_EQ(a.obstacle_counts(c), counts[c]) << c;
  }
  ASSERT_EQ(a.worst_size(), 8);
  for (int k = 0; k < a.worst_size(); ++k) {
    const AtlasFailure& f = a.worst(k);
    const int i = f.scenario().id();  // its position in masks
    ASSERT_GE(i, 0);
    ASSERT_LT(i, static_cast<int>(masks.size()));
    EXPECT_FALSE(f.scenario().success());
    EXPECT_EQ(f.scenario().score(), outcomes[i].score);
    EXPECT_EQ(f.scenario().optimum(), optima[i]);
    EXPECT_EQ(f.looped(), outcomes[i].loop_cut);
    EXPECT_EQ(f.obstacles_size(), __builtin_popcountll(masks[i]));
    if (k > 0) {
      EXPECT_LE(a.worst(k - 1).scenario().score(), f.scenario().score());
    }
    EXPECT_EQ(f.path(0), l.start);
    if (f.looped()) {
      EXPECT_FALSE(f.loop_cells().empty());
      EXPECT_NE(f.loop_key(), "no loop");
    } else {
      EXPECT_EQ(f.loop_key(), "no loop");
    }
  }
  // Asking for more failures than there are lists them all.
  EXPECT_EQ(
      BuildFailureAtlas(l, net, masks, optima, outcomes, 100000).worst_size(),
      failed);
}

}  // namespace
}  // namespace scoe
