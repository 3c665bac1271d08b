// CheckUnitResult (common/evolution/unit_check.h): the result checks of a
// completed unit, apart from any Coordinator. Each rule has a result that
// passes just inside it and one that breaks it.
#include "common/evolution/unit_check.h"

#include <limits>
#include <string>

#include "common/domain/layout.h"
#include "common/evolution/fitness.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

class UnitCheckTest : public ::testing::Test {
 protected:
  const FactoryLayout& layout_ = DefaultLayout();

  // An evaluation unit of `n` scenarios, with the score terms asked for.
  static WorkUnit Eval(int n, int rollouts = 0, bool value_terms = false) {
    WorkUnit u;
    u.set_unit_id(7);
    for (int i = 0; i < n; ++i) u.mutable_eval()->add_scenarios(i + 1);
    u.mutable_eval()->set_rollouts(rollouts);
    u.mutable_eval()->set_value_terms(value_terms);
    return u;
  }
  // A result that passes for Eval(n, rollouts, value_terms).
  UnitResult Answer(int n, int rollouts = 0, bool value_terms = false) const {
    UnitResult r;
    r.set_unit_id(7);
    EvalResult* e = r.mutable_eval();
    for (int i = 0; i < n; ++i) {
      EpisodeSummary* o = e->add_outcomes();
      o->set_score(100);
      o->set_success(true);
      o->set_steps(20);
      if (rollouts > 0) e->add_rollout_successes(rollouts);
      if (value_terms) {
        e->add_pvl(0.5);
        e->add_mean_value(1.0);
        e->add_greedy_return(2.0);
      }
    }
    return r;
  }
  static WorkUnit Train(int episodes, int params) {
    WorkUnit u;
    u.set_unit_id(9);
    TrainUnit* t = u.mutable_train();
    for (int i = 0; i < episodes; ++i) t->add_scenarios(i + 1);
    t->mutable_learner()->set_episodes(40);
    for (int i = 0; i < params; ++i) t->mutable_learner()->add_online(0);
    return u;
  }
  static UnitResult Trained(int episodes, int64_t learner_episodes,
                            int params) {
    UnitResult r;
    r.set_unit_id(9);
    TrainResult* t = r.mutable_train();
    for (int i = 0; i < episodes; ++i) t->add_episodes();
    LearnerState* l = t->mutable_learner();
    l->set_episodes(learner_episodes);
    for (int i = 0; i < params; ++i) {
      l->add_online(1);
      l->add_target(1);
      l->add_adam_m(0);
      l->add_adam_v(0);
    }
    return r;
  }
  std::string Error(const WorkUnit& u, const UnitResult& r) const {
    const absl::Status s = CheckUnitResult(u, r, layout_);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << s;
    return std::string(s.message());
  }
};

TEST_F(UnitCheckTest, ConsistentResultsPass) {
  EXPECT_TRUE(CheckUnitResult(Eval(3), Answer(3), layout_).ok());
  EXPECT_TRUE(
      CheckUnitResult(Eval(3, 8, true), Answer(3, 8, true), layout_).ok());
  EXPECT_TRUE(CheckUnitResult(Train(5, 4), Trained(5, 45, 4), layout_).ok());
}

TEST_F(UnitCheckTest, TheKindMustMatch) {
  EXPECT_THAT(Error(Eval(3), Trained(3, 43, 0)),
              HasSubstr("unit 9 is an evaluation unit; the result is not"));
  EXPECT_THAT(Error(Train(3, 4), Answer(3)),
              HasSubstr("unit 7 is a training unit; the result is not"));
}

TEST_F(UnitCheckTest, OneOutcomePerScenario) {
  EXPECT_THAT(Error(Eval(3), Answer(2)),
              HasSubstr("unit 7: 2 outcomes for 3 scenarios"));
}

TEST_F(UnitCheckTest, OutcomesMustBePossibleInTheLayout) {
  const ScoreBounds b = ScoreBoundsOf(layout_);
  auto with = [&](int score, int steps, bool success) {
    UnitResult r = Answer(1);
    EpisodeSummary* o = r.mutable_eval()->mutable_outcomes(0);
    o->set_score(score);
    o->set_steps(steps);
    o->set_success(success);
    return r;
  };
  const int max = layout_.max_steps;
  EXPECT_TRUE(CheckUnitResult(Eval(1), with(b.hi, 1, true), layout_).ok());
  EXPECT_TRUE(CheckUnitResult(Eval(1), with(b.lo, max, false), layout_).ok());
  EXPECT_THAT(Error(Eval(1), with(b.hi + 1, 5, true)),
              HasSubstr("outcome 0 (score"));
  EXPECT_THAT(Error(Eval(1), with(b.lo - 1, max, false)),
              HasSubstr("is impossible"));
  EXPECT_THAT(Error(Eval(1), with(10, 0, true)), HasSubstr("steps 1.."));
  EXPECT_THAT(Error(Eval(1), with(10, max + 1, true)),
              HasSubstr("is impossible"));
  // A failure always lasts max_steps.
  EXPECT_THAT(Error(Eval(1), with(10, max - 1, false)),
              HasSubstr("a failure lasts max_steps"));
}

TEST_F(UnitCheckTest, ScoreTermsMustMatchTheRequest) {
  // Terms nobody asked for, terms missing, one short.
  EXPECT_THAT(Error(Eval(2), Answer(2, 8, false)),
              HasSubstr("do not match the unit's 2 scenarios"));
  EXPECT_THAT(Error(Eval(2), Answer(2, 0, true)),
              HasSubstr("do not match the unit's 2 scenarios"));
  EXPECT_THAT(Error(Eval(2, 8, false), Answer(2)), HasSubstr("do not match"));
  UnitResult short_pvl = Answer(2, 0, true);
  short_pvl.mutable_eval()->mutable_pvl()->RemoveLast();
  EXPECT_THAT(Error(Eval(2, 0, true), short_pvl), HasSubstr("do not match"));
}

TEST_F(UnitCheckTest, RolloutCountsAndValueTermsMustBeInRange) {
  UnitResult over = Answer(2, 8);
  over.mutable_eval()->set_rollout_successes(1, 9);
  EXPECT_THAT(Error(Eval(2, 8), over),
              HasSubstr("rollout_successes 1 is 9 (allowed 0..8)"));
  UnitResult negative = Answer(2, 8);
  negative.mutable_eval()->set_rollout_successes(0, -1);
  EXPECT_THAT(Error(Eval(2, 8), negative), HasSubstr("allowed 0..8"));
  for (double bad : {-0.5, std::numeric_limits<double>::quiet_NaN(),
                     std::numeric_limits<double>::infinity()}) {
    UnitResult r = Answer(2, 0, true);
    r.mutable_eval()->set_pvl(1, bad);
    EXPECT_THAT(Error(Eval(2, 0, true), r),
                HasSubstr("value terms of scenario 1 are not finite"));
  }
  UnitResult nan_value = Answer(2, 0, true);
  nan_value.mutable_eval()->set_greedy_return(
      0, std::numeric_limits<double>::quiet_NaN());
  EXPECT_THAT(Error(Eval(2, 0, true), nan_value),
              HasSubstr("value terms of scenario 0"));
}

TEST_F(UnitCheckTest, TheLearnerMustHaveTrainedExactlyTheUnit) {
  EXPECT_THAT(Error(Train(5, 4), Trained(4, 45, 4)),
              HasSubstr("4 episodes reported for 5"));
  EXPECT_THAT(Error(Train(5, 4), Trained(5, 44, 4)),
              HasSubstr("learner episodes 44, expected 45"));
  EXPECT_THAT(Error(Train(5, 4), Trained(5, 45, 3)),
              HasSubstr("does not match the unit"));
  UnitResult no_moments = Trained(5, 45, 4);
  no_moments.mutable_train()->mutable_learner()->clear_adam_v();
  EXPECT_THAT(Error(Train(5, 4), no_moments),
              HasSubstr("the learner state does not match the unit"));
}

}  // namespace
}  // namespace scoe
