// The curriculum scores (common/evolution/scores.h): each formula on a
// hand-computed case, the names, and what each asks of an evaluation unit.
#include "common/evolution/scores.h"

#include "gtest/gtest.h"

namespace scoe {
namespace {

TEST(ScoresTest, Formulas) {
  EpisodeSummary o;
  o.set_score(150);
  EXPECT_EQ(Regret(o, 290), 140);
  o.set_score(-2000);
  EXPECT_EQ(Regret(o, 290), 2290);
  EXPECT_EQ(Learnability(0, 8), 0);
  EXPECT_EQ(Learnability(8, 8), 0);
  EXPECT_DOUBLE_EQ(Learnability(4, 8), 0.25);
  EXPECT_DOUBLE_EQ(Learnability(3, 8), 3.0 / 8 * 5.0 / 8);
  EXPECT_EQ(Learnability(1, 0), 0);
  EXPECT_DOUBLE_EQ(MaxMc(-10, -25.5), 15.5);

  ScoreInputs in;
  in.outcome.set_score(100);
  in.optimum = 250;
  in.rollouts = 8;
  in.rollout_successes = 2;
  in.pvl = 3.5;
  in.mean_value = 4;
  in.max_return = 9;
  EXPECT_EQ(ScoreOf(ScoreKind::kRegret, in), 150);
  EXPECT_DOUBLE_EQ(ScoreOf(ScoreKind::kLearnability, in), 0.25 * 0.75);
  EXPECT_EQ(ScoreOf(ScoreKind::kPvl, in), 3.5);
  EXPECT_EQ(ScoreOf(ScoreKind::kMaxMc, in), 5);
}

TEST(ScoresTest, NamesAndRequests) {
  for (const std::string& n : ScoreNames()) {
    auto k = ParseScore(n, "curriculum.score");
    ASSERT_TRUE(k.ok());
    EXPECT_EQ(ScoreName(*k), n);
  }
  auto bad = ParseScore("ucb", "curriculum.score");
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("curriculum.score: 'ucb'"),
            std::string::npos);

  Curriculum c;
  c.set_rollouts(8);
  c.set_rollout_epsilon(0.1);
  DqnConfig d;
  d.set_gamma(0.9f);
  d.set_reward_scale(0.5f);
  EvalUnit u;
  RequestScoreTerms(ScoreKind::kRegret, c, d, 42, &u);
  EXPECT_EQ(u.ByteSizeLong(), 0u);  // a plain greedy unit
  RequestScoreTerms(ScoreKind::kLearnability, c, d, 42, &u);
  EXPECT_EQ(u.rollouts(), 8);
  EXPECT_EQ(u.rollout_seed(), 42u);
  EXPECT_FALSE(u.value_terms());
  EvalUnit v;
  RequestScoreTerms(ScoreKind::kMaxMc, c, d, 42, &v);
  EXPECT_TRUE(v.value_terms());
  EXPECT_EQ(v.rollouts(), 0);
  EXPECT_FLOAT_EQ(v.gamma(), 0.9f);
  EXPECT_FLOAT_EQ(v.reward_scale(), 0.5f);
  EXPECT_TRUE(NeedsOptimum(ScoreKind::kRegret));
  EXPECT_FALSE(NeedsOptimum(ScoreKind::kPvl));
}

}  // namespace
}  // namespace scoe
