// The curricula's buffer rules (common/evolution/level_buffer.h): Robust PLR's
// replay distribution on hand-computed cases, sampling, insertion with the
// duplicate check, and SFL's top-T.
#include "common/evolution/level_buffer.h"

#include <vector>

#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;

CurriculumState Buffer(const std::vector<double>& scores,
                       const std::vector<int64_t>& stamps, int64_t clock) {
  CurriculumState s;
  for (size_t i = 0; i < scores.size(); ++i) {
    CurriculumLevel* l = s.add_buffer();
    l->set_scenario(100 + i);
    l->set_score(scores[i]);
    l->set_last_sampled(stamps[i]);
  }
  s.set_decisions(clock);
  return s;
}

TEST(LevelBufferTest, ReplayDistributionHandComputed) {
  // Scores 1, 3, 2: ranks 3, 1, 2, h = 1/3, 1, 1/2.
  const CurriculumState s = Buffer({1, 3, 2}, {0, 5, 10}, 10);
  // beta 1, rho 0: P_S = h / (11/6).
  std::vector<double> p = ReplayDistribution(s, 1, 0);
  EXPECT_NEAR(p[0], 2.0 / 11, 1e-12);
  EXPECT_NEAR(p[1], 6.0 / 11, 1e-12);
  EXPECT_NEAR(p[2], 3.0 / 11, 1e-12);
  // beta 0.5: h^2 = 1/9, 1, 1/4 over 49/36.
  p = ReplayDistribution(s, 0.5, 0);
  EXPECT_NEAR(p[0], 4.0 / 49, 1e-12);
  EXPECT_NEAR(p[1], 36.0 / 49, 1e-12);
  // rho 1: staleness only, ages 10, 5, 0.
  p = ReplayDistribution(s, 1, 1);
  EXPECT_NEAR(p[0], 2.0 / 3, 1e-12);
  EXPECT_NEAR(p[1], 1.0 / 3, 1e-12);
  EXPECT_NEAR(p[2], 0, 1e-12);
  // rho 0.3 mixes them.
  p = ReplayDistribution(s, 1, 0.3);
  EXPECT_NEAR(p[1], 0.7 * 6 / 11 + 0.3 / 3, 1e-12);
  // Ties rank the lower index first; all fresh: uniform staleness.
  const CurriculumState t = Buffer({2, 2}, {4, 4}, 4);
  p = ReplayDistribution(t, 1, 0.5);
  EXPECT_NEAR(p[0], 0.5 * 2.0 / 3 + 0.25, 1e-12);
  EXPECT_NEAR(p[1], 0.5 * 1.0 / 3 + 0.25, 1e-12);
  EXPECT_TRUE(ReplayDistribution(CurriculumState(), 1, 0.3).empty());
}

TEST(LevelBufferTest, SampleIndexFollowsTheDistribution) {
  Rng rng(3);
  std::vector<int> counts(3);
  for (int i = 0; i < 30000; ++i) ++counts[SampleIndex({0.2, 0.0, 0.8}, rng)];
  EXPECT_EQ(counts[1], 0);
  EXPECT_NEAR(counts[0], 6000, 400);
  EXPECT_NEAR(counts[2], 24000, 400);
}

TEST(LevelBufferTest, InsertLevelFillsReplacesTheLowestAndMergesDuplicates) {
  CurriculumState s;
  EXPECT_TRUE(InsertLevel(&s, 2, 7, 1.0, -5, 0));
  EXPECT_TRUE(InsertLevel(&s, 2, 8, 3.0, -6, 1));
  // Full: 0.5 does not beat the lowest (1.0); 1.0 ties and does not either.
  EXPECT_FALSE(InsertLevel(&s, 2, 9, 0.5, 0, 2));
  EXPECT_FALSE(InsertLevel(&s, 2, 9, 1.0, 0, 2));
  EXPECT_TRUE(InsertLevel(&s, 2, 9, 2.0, -1, 3));
  ASSERT_EQ(s.buffer_size(), 2);
  EXPECT_EQ(s.buffer(0).scenario(), 9u);  // took 7's slot
  EXPECT_EQ(s.buffer(0).last_sampled(), 3);
  // A duplicate updates the score, keeps the stamp, raises R_max only.
  EXPECT_TRUE(InsertLevel(&s, 2, 8, 0.1, -10, 4));
  EXPECT_EQ(s.buffer(1).score(), 0.1);
  EXPECT_EQ(s.buffer(1).max_return(), -6);
  EXPECT_EQ(s.buffer(1).last_sampled(), 1);
  EXPECT_TRUE(InsertLevel(&s, 2, 8, 0.2, 4, 5));
  EXPECT_EQ(s.buffer(1).max_return(), 4);
  EXPECT_EQ(FindLevel(s, 8), 1);
  EXPECT_EQ(FindLevel(s, 7), -1);
}

TEST(LevelBufferTest, TopLevelsKeepsTheBestDistinct) {
  const std::vector<CurriculumLevel> top =
      TopLevels({5, 6, 5, 7, 8}, {0.1, 0.25, 0.9, 0.25, 0.0}, 3);
  std::vector<uint64_t> got;
  for (const CurriculumLevel& l : top) got.push_back(l.scenario());
  // 5's first sample (0.1) counts; 6 and 7 tie, first sampled first.
  EXPECT_THAT(got, ElementsAre(6, 7, 5));
}

}  // namespace
}  // namespace scoe
