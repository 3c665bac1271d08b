// Scenarios: the text form and canonical form, every validity rule with its
// message, the enumeration of the default layout's 229,765 valid scenarios,
// and the uniformity of sampling (a chi-square check that biased samplers
// fail). Only 535 of the C(50, 4) = 230,300 candidate sets are invalid, so
// per-cell statistics cannot tell "uniform over valid" from "uniform over
// candidates"; SamplesAreValidCanonicalAndEnumerated covers that difference.
#include "common/domain/scenario.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "common/base/rng.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

Scenario Parse(const std::string& text) {
  auto s = ParseScenario(DefaultLayout(), text);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : Scenario{};
}

std::string CheckMessage(const std::string& text) {
  const absl::Status st = ScenarioSpace(DefaultLayout()).Check(Parse(text));
  EXPECT_FALSE(st.ok()) << text;
  return std::string(st.message());
}

TEST(ScenarioTest, ParseAndFormatRoundTrip) {
  const FactoryLayout& l = DefaultLayout();
  const Scenario s = Parse("4,3;0,0;6,7;2, 5");
  ASSERT_EQ(s.size, 4);
  EXPECT_EQ(s.cells[0], l.CellIndex(4, 3));
  EXPECT_EQ(s.cells[3], l.CellIndex(2, 5));
  EXPECT_EQ(FormatScenario(l, s), "4,3;0,0;6,7;2,5");  // genome order kept
  EXPECT_EQ(FormatScenario(l, s.Canonical()), "0,0;2,5;4,3;6,7");
  EXPECT_EQ(Parse(FormatScenario(l, s)), s);
}

TEST(ScenarioTest, CanonicalFormIdentifiesTheSameSet) {
  const Scenario a = Parse("4,3;0,0;6,7;2,5");
  const Scenario b = Parse("6,7;2,5;0,0;4,3");
  EXPECT_FALSE(a == b);
  EXPECT_EQ(a.Canonical(), b.Canonical());
  EXPECT_EQ(a.Key(), b.Key());
  EXPECT_EQ(a.Mask(), b.Mask());
  EXPECT_NE(a.Key(), Parse("4,3;0,0;6,7;2,6").Key());
  EXPECT_EQ(ScenarioFromMask(a.Mask()), a.Canonical());
  const Scenario c = a.Canonical();
  EXPECT_TRUE(std::is_sorted(c.cells.begin(), c.cells.begin() + c.size));
}

TEST(ScenarioTest, MalformedText) {
  const FactoryLayout& l = DefaultLayout();
  for (const char* bad :
       {"", "1,2;3,4;5,6", "1,2;3,4;5,6;0,7;0,6", "1,2;3,4;5,6;",
        "a,b;1,2;3,4;5,6", "1;3,4;5,6;0,7", "1,2,3;3,4;5,6;0,7",
        "7,0;3,4;5,6;0,7", "0,8;3,4;5,6;0,7", "-1,0;3,4;5,6;0,7"}) {
    auto s = ParseScenario(l, bad);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_TRUE(absl::IsInvalidArgument(s.status()));
    EXPECT_THAT(std::string(s.status().message()),
                HasSubstr("expected 4 cells"))
        << bad;
  }
  EXPECT_THAT(
      std::string(ParseScenario(l, "7,0;3,4;5,6;0,7").status().message()),
      HasSubstr("(7, 0) is outside the 7x8 grid"));
}

TEST(ScenarioTest, ValidScenario) {
  EXPECT_TRUE(
      ScenarioSpace(DefaultLayout()).Check(Parse("0,0;0,1;0,2;0,3")).ok());
}

TEST(ScenarioTest, ObstacleOnAWorkstation) {
  EXPECT_THAT(CheckMessage("0,0;3,4;0,2;0,3"),
              HasSubstr("obstacle on workstation W2 at (3, 4)"));
}

TEST(ScenarioTest, ObstacleOnTheStart) {
  EXPECT_THAT(CheckMessage("0,0;1,1;0,2;0,3"),
              HasSubstr("obstacle on the agent's start (1, 1)"));
}

TEST(ScenarioTest, TwoObstaclesOnOneCell) {
  EXPECT_THAT(CheckMessage("0,0;4,4;0,2;4,4"),
              HasSubstr("two obstacles on one cell (4, 4)"));
}

TEST(ScenarioTest, UnreachableStartWorkstation) {
  // W0 (0, 5) has neighbours (0, 4), (0, 6), (1, 5): all blocked.
  EXPECT_THAT(
      CheckMessage("0,4;0,6;1,5;6,7"),
      HasSubstr("item I0's starting workstation W0 has no adjacent free "
                "cell reachable"));
  // Free neighbours that the agent cannot reach count as blocked: W4 (5, 7) is
  // served from (4, 7), (6, 7), (5, 6); wall off the corner region instead.
  EXPECT_THAT(CheckMessage("3,7;4,6;5,5;6,6"), HasSubstr("W4"));
}

TEST(ScenarioTest, UnreachableType) {
  // Both A workstations (W0 and W3) walled in: W3 (6, 2) is served from
  // (5, 2), (6, 1), (6, 3); W0 from (0, 4), (0, 6), (1, 5). Four obstacles
  // cannot close both, so use a start-region cut: the agent is boxed in at the
  // top left by (0,2), (1,2), (2,1), (2,0) and reaches no workstation at all;
  // the first rule to fire is I0's start.
  EXPECT_THAT(CheckMessage("0,2;1,2;2,1;2,0"),
              HasSubstr("task cannot be finished"));
}

TEST(ScenarioTest, UnreachableTypeOnACustomLayout) {
  // Type C exists only at (0, 3), walled in by (0, 2) and (1, 3); the items
  // start at reachable workstations, so the rule that fires is the type.
  auto l = ParseLayout(
      "rows: 3 cols: 4 start { x: 2 y: 0 } num_obstacles: 2\n"
      "workstations { type: \"A\" cell { x: 2 y: 3 } }\n"
      "workstations { type: \"C\" cell { x: 0 y: 3 } }\n"
      "items { start_workstation: 0 sequence: [\"A\", \"C\"] }\n",
      "test");
  ASSERT_TRUE(l.ok()) << l.status();
  ScenarioSpace space(*l);
  auto s = ParseScenario(*l, "0,2;1,3");
  ASSERT_TRUE(s.ok());
  const absl::Status st = space.Check(*s);
  EXPECT_THAT(std::string(st.message()),
              HasSubstr("no workstation of type C (step 2 of item I0) has an "
                        "adjacent free cell reachable"));
  EXPECT_TRUE(space.Check(*ParseScenario(*l, "0,2;1,1")).ok());
}

// A single row of 64 cells (the most a layout has): moving a row up or down
// leaves the grid, and the flood fill must not shift by 64 (the layout
// fuzzer found that undefined shift).
TEST(ScenarioTest, ReachableOnOneRowOfSixtyFourCells) {
  auto l = ParseLayout(
      "rows: 1 cols: 64 start { x: 0 y: 1 } num_obstacles: 4\n"
      "workstations { type: \"A\" cell { x: 0 y: 6 } }\n"
      "items { start_workstation: 0 sequence: \"A\" }\n",
      "test");
  ASSERT_TRUE(l.ok()) << l.status();
  ScenarioSpace space(*l);
  // Nothing in the way: y = 0..5, up to the workstation, which walls the
  // row (a workstation is not a free cell).
  EXPECT_EQ(space.Reachable(0), 0b111111ULL);
  // An obstacle at y = 3 cuts the row: only y = 0..2 are reachable.
  EXPECT_EQ(space.Reachable(1ULL << 3), 0b111ULL);
  EXPECT_FALSE(space.Finishable(1ULL << 3));
  EXPECT_TRUE(space.Finishable(1ULL << 40));
}

TEST(ScenarioTest, WrongNumberOfObstacles) {
  Scenario s = Parse("0,0;0,1;0,2;0,3");
  s.size = 3;
  EXPECT_THAT(std::string(ScenarioSpace(DefaultLayout()).Check(s).message()),
              HasSubstr("3 obstacles given, the layout needs 4"));
}

TEST(ScenarioTest, ReachableIsAFloodFill) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  // No obstacles: every cell but the 5 workstations.
  EXPECT_EQ(__builtin_popcountll(space.Reachable(0)), 56 - 5);
  // Box the start in.
  const uint64_t box = Parse("0,1;1,0;1,2;2,1").Mask();
  EXPECT_EQ(space.Reachable(box), 1ULL << l.start);
  EXPECT_FALSE(space.Finishable(box));
  // Row 3 has W1 at (3, 0) and W2 at (3, 4): cutting (3,1)..(3,3) and (3,5)..
  // (3,7) would need 6 obstacles; with 4 the bottom stays reachable around.
  EXPECT_TRUE(
      (space.Reachable(Parse("3,1;3,2;3,3;3,5").Mask()) >> l.CellIndex(6, 0)) &
      1);
  // Wrapping across rows must not happen: (0,7) -> (1,0) is not a neighbour.
  const uint64_t right_wall = Parse("0,6;1,7;6,6;6,5").Mask();
  EXPECT_FALSE((space.Reachable(right_wall) >> l.CellIndex(0, 7)) & 1);
}

TEST(ScenarioTest, CandidatesExcludeStartAndWorkstations) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  EXPECT_EQ(space.candidates().size(), 50u);
  EXPECT_FALSE(space.IsCandidate(l.start));
  for (int w = 0; w < 5; ++w) EXPECT_FALSE(space.IsCandidate(l.ws_cell[w]));
  EXPECT_TRUE(space.IsCandidate(0));
}

// --- Enumeration ---------------------------------------------------------

const std::vector<uint64_t>& AllValid() {
  static const auto* const all = new std::vector<uint64_t>(
      ScenarioSpace(DefaultLayout()).EnumerateMasks());
  return *all;
}

TEST(EnumerationTest, DefaultLayoutHas229765ValidScenarios) {
  EXPECT_EQ(AllValid().size(), 229765u);
  EXPECT_EQ(ScenarioSpace(DefaultLayout()).CountValid(), 229765);
}

TEST(EnumerationTest, EveryEnumeratedMaskIsValidAndDistinct) {
  ScenarioSpace space(DefaultLayout());
  absl::flat_hash_set<uint64_t> seen;
  for (uint64_t m : AllValid()) {
    ASSERT_EQ(__builtin_popcountll(m), 4);
    ASSERT_TRUE(space.Check(ScenarioFromMask(m)).ok()) << m;
    ASSERT_TRUE(seen.insert(m).second) << "duplicate " << m;
  }
}

TEST(EnumerationTest, BruteForceOverAllCellQuadruplesAgrees) {
  // Independent of EnumerateMasks: all C(56, 4) sets of distinct cells through
  // the full Check (which also rejects workstations and the start).
  ScenarioSpace space(DefaultLayout());
  int64_t valid = 0;
  Scenario s;
  s.size = 4;
  for (int a = 0; a < 56; ++a)
    for (int b = a + 1; b < 56; ++b)
      for (int c = b + 1; c < 56; ++c)
        for (int d = c + 1; d < 56; ++d) {
          s.cells = {static_cast<uint8_t>(a), static_cast<uint8_t>(b),
                     static_cast<uint8_t>(c), static_cast<uint8_t>(d)};
          valid += space.IsValid(s);
        }
  EXPECT_EQ(valid, 229765);
}

// --- Sampling ------------------------------------------------------------

TEST(SamplingTest, SamplesAreValidCanonicalAndEnumerated) {
  ScenarioSpace space(DefaultLayout());
  const absl::flat_hash_set<uint64_t> all(AllValid().begin(), AllValid().end());
  Rng rng(5);
  for (int i = 0; i < 20000; ++i) {
    const Scenario s = space.Sample(rng);
    ASSERT_TRUE(space.IsValid(s));
    ASSERT_EQ(s, s.Canonical());
    ASSERT_TRUE(all.count(s.Mask()));
  }
}

TEST(SamplingTest, SameSeedSameScenarios) {
  ScenarioSpace space(DefaultLayout());
  Rng a(9), b(9), c(10);
  bool differs = false;
  for (int i = 0; i < 100; ++i) {
    const Scenario sa = space.Sample(a);
    EXPECT_EQ(sa, space.Sample(b));
    differs |= !(sa == space.Sample(c));
  }
  EXPECT_TRUE(differs);
}

// Per-cell occupancy of `samples` draws against the exact frequencies of the
// uniform distribution over valid scenarios (from the enumeration). Each cell
// is in a draw or not, so O_c ~ Binomial(n, p_c) and the statistic
// sum (O_c - n p_c)^2 / (n p_c (1 - p_c)) has mean = number of cells (50).
double OccupancyStatistic(const std::function<uint64_t(Rng&)>& sampler,
                          int samples, uint64_t seed) {
  const std::vector<uint64_t>& all = AllValid();
  std::vector<double> p(64, 0.0);
  for (uint64_t m : all) {
    for (; m != 0; m &= m - 1) p[__builtin_ctzll(m)] += 1;
  }
  for (double& v : p) v /= static_cast<double>(all.size());
  std::vector<double> observed(64, 0.0);
  Rng rng(seed);
  for (int i = 0; i < samples; ++i) {
    for (uint64_t m = sampler(rng); m != 0; m &= m - 1)
      observed[__builtin_ctzll(m)]++;
  }
  double stat = 0;
  for (int c = 0; c < 64; ++c) {
    if (p[c] == 0) {
      EXPECT_EQ(observed[c], 0)
          << "cell " << c << " can never hold an obstacle";
      continue;
    }
    const double e = samples * p[c];
    stat += (observed[c] - e) * (observed[c] - e) / (e * (1 - p[c]));
  }
  return stat;
}

// 50 cells: mean 50, sd about 10 (the cells are only weakly dependent);
// 100 is about five standard deviations.
constexpr double kThreshold = 100;
constexpr int kSamples = 400000;

TEST(SamplingTest, CellOccupancyMatchesTheUniformDistribution) {
  ScenarioSpace space(DefaultLayout());
  const double stat = OccupancyStatistic(
      [&](Rng& rng) { return space.Sample(rng).Mask(); }, kSamples, 17);
  EXPECT_LT(stat, kThreshold);
}

TEST(SamplingTest, TheCheckCatchesBiasedSamplers) {
  ScenarioSpace space(DefaultLayout());
  const std::vector<int>& cand = space.candidates();
  const int n = static_cast<int>(cand.size());
  // Floyd's algorithm with an off-by-one (Uniform(j) for Uniform(j + 1)).
  const double off_by_one = OccupancyStatistic(
      [&](Rng& rng) {
        while (true) {
          uint64_t m = 0;
          for (int j = n - 4; j < n; ++j) {
            const uint64_t bit = 1ULL << cand[rng.Uniform(j)];
            m |= (m & bit) ? (1ULL << cand[j]) : bit;
          }
          if (space.Finishable(m)) return m;
        }
      },
      kSamples, 17);
  EXPECT_GT(off_by_one, kThreshold);
  // Uniform, except that one in ten scenarios holding an obstacle at (0, 0)
  // is thrown away: that cell is 10% under-represented.
  const double shy = OccupancyStatistic(
      [&](Rng& rng) {
        while (true) {
          const uint64_t m = space.Sample(rng).Mask();
          if ((m & 1) && rng.Uniform(10) == 0) continue;
          return m;
        }
      },
      kSamples, 17);
  EXPECT_GT(shy, kThreshold);
}

}  // namespace
}  // namespace scoe
