// The genetic operators, survivor clearing and diversity measures
// (common/evolution/ga.h) on the default layout.
#include "common/evolution/ga.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

GaConfig Config(int mu, int lambda, int tournament, double mutation = 0.01,
                double migration = 0.03) {
  GaConfig c;
  c.set_mu(mu);
  c.set_lambda(lambda);
  c.set_generations(1);
  c.set_tournament(tournament);
  c.set_mutation_rate(mutation);
  c.set_migration_rate(migration);
  return c;
}

class GaTest : public ::testing::Test {
 protected:
  GaTest() : layout_(DefaultLayout()), space_(layout_) {}
  std::vector<uint64_t> Population(int n, uint64_t seed) {
    Rng rng(seed);
    std::vector<uint64_t> out;
    for (int i = 0; i < n; ++i) out.push_back(space_.Sample(rng).Mask());
    return out;
  }
  const FactoryLayout& layout_;
  ScenarioSpace space_;
};

TEST_F(GaTest, CrossoverTakesEachSlotFromAParent) {
  GeneticOps ops(space_, Config(10, 10, 2));
  Rng rng(1);
  int from_a = 0, from_b = 0;
  for (int draw = 0; draw < 500; ++draw) {
    const Scenario a = space_.Sample(rng);
    const Scenario b = space_.Sample(rng);
    const Scenario c = ops.Crossover(a, b, rng);
    ASSERT_EQ(c.size, a.size);
    for (int i = 0; i < c.size; ++i) {
      ASSERT_TRUE(c.cells[i] == a.cells[i] || c.cells[i] == b.cells[i]);
      if (a.cells[i] != b.cells[i]) {
        (c.cells[i] == a.cells[i] ? from_a : from_b)++;
      }
    }
  }
  // Each slot is a fair coin: both parents contribute about half.
  const int n = from_a + from_b;
  ASSERT_GT(n, 1000);
  EXPECT_NEAR(static_cast<double>(from_a) / n, 0.5, 0.05);
}

TEST_F(GaTest, MutationMovesOneObstacleOneCellAndStaysValid) {
  GeneticOps ops(space_, Config(10, 10, 2));
  Rng rng(2);
  int moved = 0, refused = 0;
  for (int draw = 0; draw < 3000; ++draw) {
    const Scenario before = space_.Sample(rng);
    Scenario s = before;
    if (ops.Mutate(s, rng)) {
      ++moved;
      ASSERT_TRUE(space_.IsValid(s));
      ASSERT_EQ(s, s.Canonical());
      const uint64_t gone = before.Mask() & ~s.Mask();
      const uint64_t added = s.Mask() & ~before.Mask();
      ASSERT_EQ(__builtin_popcountll(gone), 1);
      ASSERT_EQ(__builtin_popcountll(added), 1);
      const int from = __builtin_ctzll(gone), to = __builtin_ctzll(added);
      ASSERT_EQ(std::abs(layout_.CellX(from) - layout_.CellX(to)) +
                    std::abs(layout_.CellY(from) - layout_.CellY(to)),
                1);
    } else {
      ++refused;
      ASSERT_EQ(s, before)
          << "a refused move must leave the scenario as it was";
    }
  }
  EXPECT_GT(moved, 1000);
  EXPECT_GT(refused, 50);  // edges, workstations, the start, other obstacles
}

TEST_F(GaTest, TournamentReturnsTheFittestOfItsDraws) {
  std::vector<int> fitness(50);
  for (int i = 0; i < 50; ++i) fitness[i] = (i * 37) % 101;  // distinct
  const int global_best = static_cast<int>(
      std::min_element(fitness.begin(), fitness.end()) - fitness.begin());
  // Replaying the draws with the same stream: the result is the min of them.
  for (int size : {1, 3, 10}) {
    GeneticOps ops(space_, Config(50, 50, size));
    Rng rng(3), replay(3);
    for (int k = 0; k < 200; ++k) {
      const int got = ops.Tournament(fitness, rng);
      int best = static_cast<int>(replay.Uniform(50));
      for (int j = 1; j < size; ++j) {
        const int c = static_cast<int>(replay.Uniform(50));
        if (fitness[c] < fitness[best]) best = c;
      }
      ASSERT_EQ(got, best);
    }
  }
  // size = population: the global best with probability 1 - (49/50)^50 ~ 0.64
  // per draw... so over many draws it dominates and nothing worse than the
  // best few is ever common.
  {
    GeneticOps ops(space_, Config(50, 50, 50));
    Rng rng(4);
    int best_hits = 0;
    for (int k = 0; k < 2000; ++k)
      best_hits += ops.Tournament(fitness, rng) == global_best;
    EXPECT_NEAR(best_hits / 2000.0, 1 - std::pow(49.0 / 50, 50), 0.05);
  }
  // size 1: uniform.
  {
    GeneticOps ops(space_, Config(50, 50, 1));
    Rng rng(5);
    std::vector<int> hits(50);
    for (int k = 0; k < 50000; ++k) ++hits[ops.Tournament(fitness, rng)];
    for (int h : hits) EXPECT_NEAR(h, 1000, 150);
  }
}

TEST_F(GaTest, TournamentTiesGoToTheEarliestDraw) {
  const std::vector<int> fitness(20, 7);
  GeneticOps ops(space_, Config(20, 20, 5));
  Rng rng(6), replay(6);
  for (int k = 0; k < 100; ++k) {
    const int got = ops.Tournament(fitness, rng);
    const int first = static_cast<int>(replay.Uniform(20));
    for (int j = 1; j < 5; ++j) replay.Uniform(20);
    ASSERT_EQ(got, first);
  }
}

TEST_F(GaTest, BreedGivesLambdaValidCanonicalChildren) {
  const std::vector<uint64_t> pop = Population(30, 7);
  std::vector<int> fitness(30);
  for (int i = 0; i < 30; ++i) fitness[i] = i;
  GeneticOps ops(space_, Config(30, 45, 5, /*mutation=*/0.5));
  Rng rng(8);
  const std::vector<uint64_t> children = ops.Breed(pop, fitness, rng);
  ASSERT_EQ(children.size(), 45u);
  const std::set<uint64_t> parents(pop.begin(), pop.end());
  int novel = 0;
  for (uint64_t c : children) {
    const Scenario s = ScenarioFromMask(c);
    EXPECT_EQ(s.size, layout_.num_obstacles);
    EXPECT_TRUE(space_.IsValid(s)) << FormatScenario(layout_, s);
    EXPECT_EQ(s.Mask(), c);
    novel += !parents.count(c);
  }
  EXPECT_GT(novel, 0);
  // Deterministic in the stream.
  Rng again(8);
  EXPECT_EQ(ops.Breed(pop, fitness, again), children);
}

TEST_F(GaTest, MigrantsCountAndValidity) {
  for (const auto& [rate, mu, expected] :
       std::vector<std::tuple<double, int, int>>{{0.03, 500, 15},
                                                 {0.03, 50, 2},
                                                 {0.03, 10, 0},
                                                 {0.05, 10, 1},
                                                 {0.0, 100, 0},
                                                 {1.0, 7, 7}}) {
    GeneticOps ops(space_, Config(mu, mu, 1, 0.01, rate));
    EXPECT_EQ(ops.num_migrants(), expected) << rate << " x " << mu;
    Rng rng(9);
    const std::vector<uint64_t> m = ops.Migrants(rng);
    ASSERT_EQ(static_cast<int>(m.size()), expected);
    for (uint64_t x : m) EXPECT_TRUE(space_.IsValid(ScenarioFromMask(x)));
  }
}

TEST_F(GaTest, SelectBestKeepsTheFittestStably) {
  GeneticOps ops(space_, Config(4, 4, 1));
  const std::vector<int> fitness = {5, -3, 5, 0, -3, 9, 5};
  EXPECT_EQ(ops.SelectBest(fitness, 4), (std::vector<int>{1, 4, 3, 0}));
  EXPECT_EQ(ops.SelectBest(fitness, 5), (std::vector<int>{1, 4, 3, 0, 2}));
  EXPECT_EQ(ops.SelectBest(fitness, 10).size(), fitness.size());
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

TEST(GaSurvivorsTest, DistinctSelectionSkipsClonesAndTopsUp) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  GaConfig c;
  c.set_mu(3);
  c.set_lambda(3);
  c.set_tournament(2);
  c.set_mutation_rate(0);
  c.set_migration_rate(0);
  c.set_distinct(true);
  GeneticOps distinct(space, c);
  // Masks 7 (twice) and 9 are the fittest; 11 is worse, 13 worst.
  const std::vector<uint64_t> masks = {7, 7, 9, 11, 13};
  const std::vector<int> fitness = {-500, -500, -400, -100, 0};
  EXPECT_EQ(distinct.SelectSurvivors(masks, fitness, 3),
            (std::vector<int>{0, 2, 3}));
  // Fewer distinct masks than mu: the best duplicate fills the gap.
  const std::vector<uint64_t> few = {7, 7, 9};
  EXPECT_EQ(distinct.SelectSurvivors(few, {-500, -500, -400}, 3),
            (std::vector<int>{0, 2, 1}));
  c.set_distinct(false);
  GeneticOps plain(space, c);
  EXPECT_EQ(plain.SelectSurvivors(masks, fitness, 3),
            (std::vector<int>{0, 1, 2}));
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

// The distance from its definition: cells in one obstacle set, not the other.
int NaiveDistance(uint64_t a, uint64_t b) {
  const Scenario x = ScenarioFromMask(a), y = ScenarioFromMask(b);
  std::set<int> sx(x.cells.begin(), x.cells.begin() + x.size);
  std::set<int> sy(y.cells.begin(), y.cells.begin() + y.size);
  std::vector<int> diff;
  std::set_symmetric_difference(sx.begin(), sx.end(), sy.begin(), sy.end(),
                                std::back_inserter(diff));
  return static_cast<int>(diff.size());
}

Scenario Parse(const std::string& text) {
  auto s = ParseScenario(DefaultLayout(), text);
  EXPECT_TRUE(s.ok()) << s.status();
  return s->Canonical();
}

TEST(GaDiversityTest, DistanceCountsCellsInOneSetOnly) {
  const uint64_t a = Parse("0,0;2,2;4,4;5,5").Mask();
  EXPECT_EQ(ScenarioDistance(a, a), 0);
  EXPECT_EQ(ScenarioDistance(a, Parse("0,1;2,2;4,4;5,5").Mask()), 2);
  EXPECT_EQ(ScenarioDistance(a, Parse("5,5;4,4;0,1;2,3").Mask()), 4);
  EXPECT_EQ(ScenarioDistance(a, Parse("6,7;6,6;6,5;6,4").Mask()), 8);
}

TEST(GaDiversityTest, MeasuresMatchANaiveComputation) {
  ScenarioSpace space(DefaultLayout());
  Rng rng(11);
  for (int n : {0, 1, 2, 3, 17, 60}) {
    SCOPED_TRACE(n);
    std::vector<uint64_t> pop;
    for (int i = 0; i < n; ++i) {
      // A third of the members repeat an earlier one, some are one move away.
      if (i > 0 && rng.Uniform(3) == 0) {
        pop.push_back(pop[rng.Uniform(i)]);
      } else if (i > 0 && rng.Uniform(2) == 0) {
        Scenario s = ScenarioFromMask(pop[rng.Uniform(i)]);
        GeneticOps(space, Config(2, 2, 1)).Mutate(s, rng);
        pop.push_back(s.Mask());
      } else {
        pop.push_back(space.Sample(rng).Mask());
      }
    }
    std::set<uint64_t> distinct(pop.begin(), pop.end());
    double sum = 0;
    int pairs = 0;
    for (int i = 0; i < n; ++i) {
      for (int j = i + 1; j < n; ++j) {
        EXPECT_EQ(ScenarioDistance(pop[i], pop[j]),
                  NaiveDistance(pop[i], pop[j]));
        sum += NaiveDistance(pop[i], pop[j]);
        ++pairs;
      }
    }
    const Diversity d = MeasureDiversity(pop);
    EXPECT_EQ(d.distinct, static_cast<int>(distinct.size()));
    EXPECT_DOUBLE_EQ(d.mean_distance, pairs == 0 ? 0.0 : sum / pairs);
  }
  // Clones only: one distinct, distance 0.
  const std::vector<uint64_t> clones(5, Parse("0,0;2,2;4,4;5,5").Mask());
  EXPECT_EQ(MeasureDiversity(clones).distinct, 1);
  EXPECT_EQ(MeasureDiversity(clones).mean_distance, 0.0);
}

GaConfig Clearing(int mu, int min_distance, bool distinct = true) {
  GaConfig c = Config(mu, mu, 2);
  c.set_distinct(distinct);
  c.set_min_distance(min_distance);
  return c;
}

TEST(GaClearingTest, RadiusOneIsDistinctSelection) {
  ScenarioSpace space(DefaultLayout());
  GeneticOps distinct(space, Clearing(8, 0, true));
  GeneticOps radius1(space, Clearing(8, 1, true));
  EXPECT_EQ(distinct.clearing_radius(), 1);
  EXPECT_EQ(radius1.clearing_radius(), 1);
  EXPECT_EQ(GeneticOps(space, Clearing(8, 0, false)).clearing_radius(), 0);
  Rng rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<uint64_t> masks;
    std::vector<int> fitness;
    for (int i = 0; i < 30; ++i) {
      masks.push_back(i > 0 && rng.Uniform(2) ? masks[rng.Uniform(i)]
                                              : space.Sample(rng).Mask());
      fitness.push_back(static_cast<int>(rng.Uniform(5)));
    }
    EXPECT_EQ(radius1.SelectSurvivors(masks, fitness, 8),
              distinct.SelectSurvivors(masks, fitness, 8));
  }
}

TEST(GaClearingTest, SurvivorsKeepTheirDistanceAndClearTheRest) {
  ScenarioSpace space(DefaultLayout());
  Rng rng(9);
  for (int k : {2, 4, 6, 8}) {
    for (int trial = 0; trial < 10; ++trial) {
      SCOPED_TRACE(absl::StrCat("k ", k, " trial ", trial));
      const int mu = 10;
      GeneticOps ops(space, Clearing(mu, k));
      // Random scenarios and their one-move mutants (2 apart): plenty of
      // near neighbours to clear.
      std::vector<uint64_t> masks;
      std::vector<int> fitness;
      for (int i = 0; i < 80; ++i) {
        if (i > 0 && rng.Uniform(2)) {
          Scenario s = ScenarioFromMask(masks[rng.Uniform(i)]);
          ops.Mutate(s, rng);
          masks.push_back(s.Mask());
        } else {
          masks.push_back(space.Sample(rng).Mask());
        }
        fitness.push_back(static_cast<int>(rng.Uniform(40)) - 20);
      }
      const std::vector<int> out = ops.SelectSurvivors(masks, fitness, mu);
      ASSERT_EQ(static_cast<int>(out.size()), mu);
      const std::vector<int> order = ops.SelectBest(fitness, 80);
      EXPECT_EQ(out[0], order[0]);  // the fittest always survives
      // Winners: the survivors in fitness order up to the first top-up.
      std::set<int> chosen(out.begin(), out.end());
      std::vector<int> winners;
      for (int i : order) {
        bool far = true;
        for (int w : winners)
          far = far && ScenarioDistance(masks[i], masks[w]) >= k;
        if (far) winners.push_back(i);
      }
      if (static_cast<int>(winners.size()) >= mu) {
        // The population allows it: no two survivors closer than k, and
        // every member fitter than the last survivor that did not survive
        // is within k of a fitter survivor.
        for (int a = 0; a < mu; ++a) {
          for (int b = a + 1; b < mu; ++b)
            EXPECT_GE(ScenarioDistance(masks[out[a]], masks[out[b]]), k);
        }
        const auto last = std::find(order.begin(), order.end(), out.back());
        for (auto it = order.begin(); it != last; ++it) {
          if (chosen.count(*it)) continue;
          bool covered = false;
          for (auto w = order.begin(); w != it; ++w) {
            covered = covered || (chosen.count(*w) &&
                                  ScenarioDistance(masks[*w], masks[*it]) < k);
          }
          EXPECT_TRUE(covered) << "member " << *it << " was cleared by nobody";
        }
      } else {
        // Too few far-apart members: all of them, then the fittest of the
        // rest in fitness order.
        std::vector<int> expected = winners;
        for (int i : order) {
          if (static_cast<int>(expected.size()) >= mu) break;
          if (std::find(winners.begin(), winners.end(), i) == winners.end())
            expected.push_back(i);
        }
        EXPECT_EQ(out, expected);
      }
    }
  }
}

TEST(GaClearingTest, TopsUpWhenThePoolIsTooClose) {
  ScenarioSpace space(DefaultLayout());
  GeneticOps ops(space, Clearing(4, 4));
  // A, its clone, and two scenarios one move from A: all within 2 of A.
  const uint64_t a = Parse("0,0;2,2;4,4;5,5").Mask();
  const uint64_t b = Parse("0,1;2,2;4,4;5,5").Mask();
  const uint64_t c = Parse("0,0;2,3;4,4;5,5").Mask();
  const uint64_t far = Parse("6,7;6,6;6,5;6,4").Mask();
  const std::vector<uint64_t> masks = {b, a, a, c, far};
  const std::vector<int> fitness = {-5, -9, -9, -7, 0};
  // a (fittest) wins, far wins (8 from a); b, c and the clone are cleared
  // and top up in fitness order (clone -9, c -7).
  EXPECT_EQ(ops.SelectSurvivors(masks, fitness, 4),
            (std::vector<int>{1, 4, 2, 3}));
}

}  // namespace
}  // namespace scoe
