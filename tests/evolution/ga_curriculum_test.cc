// The GA curriculum (common/evolution/ga_curriculum.cc) through the
// LevelCurriculum interface, with made-up scores: its population, the
// replays of a round, and a generation's (mu + lambda) selection.
#include <algorithm>
#include <numeric>
#include <vector>

#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/curriculum_fixture.h"

namespace scoe {
namespace {

using ::scoe::testing::AnswerPhase;
using ::scoe::testing::MakeCurriculumUnderTest;

JobSpec GaJob(double replay_fraction) {
  JobSpec s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(
      absl::StrCat("mode: 'scoe' seed: 5 episodes: 40 eval_unit_size: 7 "
                   "ga { mu: 6 lambda: 6 generations: 2 fitness: 'score' "
                   "migration_rate: 0.5 } "
                   "curriculum { population_share: 0.5 replay_fraction: ",
                   replay_fraction,
                   " } eval { snapshot_every: 20 test_count: 5 }"),
      &s));
  return s;
}

// A score per level that is a function of the level alone.
int ScoreOf(uint64_t m) { return static_cast<int>(m % 997); }

TEST(GaCurriculumTest, StartsWithMuValidMembersFromItsOwnStream) {
  auto a = MakeCurriculumUnderTest(GaJob(1));
  auto b = MakeCurriculumUnderTest(GaJob(1));
  a.curriculum->Start(*a.job);
  b.curriculum->Start(*b.job);
  ASSERT_EQ(a.job->members.size(), 6u);
  EXPECT_EQ(a.job->members, b.job->members);
  for (uint64_t m : a.job->members) EXPECT_TRUE(a.job->levels.IsValid(m));
  EXPECT_EQ(a.curriculum->round_episodes(), 3);
  EXPECT_TRUE(a.curriculum->has_members());
  EXPECT_THAT(a.curriculum->phases(),
              ::testing::ElementsAre(Phase::kReevaluate, Phase::kGeneration));
}

TEST(GaCurriculumTest, ARoundReplaysTheMembersInOrderThenReevaluates) {
  auto t = MakeCurriculumUnderTest(GaJob(1));
  JobState& job = *t.job;
  t.curriculum->Start(job);
  TrainUnit unit;
  t.curriculum->FillTraining(job, &unit);
  // A round is 3 episodes; every one replays the next member.
  ASSERT_EQ(unit.scenarios_size(), 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(unit.scenarios(i), job.members[i]);
  job.episodes += 3;
  t.curriculum->Trained(job, unit);
  EXPECT_EQ(t.curriculum->AfterTraining(job), Phase::kReevaluate);
  ASSERT_EQ(job.rounds.size(), 1u);
  EXPECT_EQ(job.rounds[0].replayed(), 3);
}

TEST(GaCurriculumTest, WithoutReplaysTrainingLevelsComeFromTheTrainStream) {
  auto t = MakeCurriculumUnderTest(GaJob(0));
  JobState& job = *t.job;
  t.curriculum->Start(job);
  TrainUnit unit;
  t.curriculum->FillTraining(job, &unit);
  Rng train = Rng::Derive(job.spec.seed(), "train-scenarios");
  ASSERT_EQ(unit.scenarios_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(unit.scenarios(i), job.levels.Sample(train));
  }
  job.episodes += 3;
  t.curriculum->Trained(job, unit);
  ASSERT_EQ(t.curriculum->AfterTraining(job), Phase::kReevaluate);
  EXPECT_EQ(job.rounds[0].replayed(), 0);
}

TEST(GaCurriculumTest, AGenerationKeepsTheMuFittestOfParentsAndChildren) {
  auto t = MakeCurriculumUnderTest(GaJob(1));
  JobState& job = *t.job;
  t.curriculum->Start(job);
  JobPhase* reevaluate = t.curriculum->GetPhase(Phase::kReevaluate);
  JobPhase* generation = t.curriculum->GetPhase(Phase::kGeneration);
  ASSERT_NE(reevaluate, nullptr);
  ASSERT_NE(generation, nullptr);
  reevaluate->Enter(job);
  AnswerPhase(*reevaluate, job, ScoreOf);
  ASSERT_TRUE(job.status.ok());
  for (size_t i = 0; i < job.members.size(); ++i) {
    EXPECT_EQ(job.fitness[i], ScoreOf(job.members[i]));
  }
  ASSERT_EQ(t.curriculum->After(Phase::kReevaluate, job), Phase::kGeneration);
  for (int g = 0; g < 2; ++g) {
    std::vector<uint64_t> before = job.members;
    generation->Enter(job);
    // Every unit names levels at the job's model version; children and
    // migrants are valid levels.
    std::vector<uint64_t> candidates;
    for (const WorkUnit& u : job.ready) {
      for (uint64_t m : u.eval().scenarios()) {
        EXPECT_TRUE(job.levels.IsValid(m));
        candidates.push_back(m);
      }
    }
    AnswerPhase(*generation, job, ScoreOf);
    ASSERT_TRUE(job.status.ok());
    // The survivors are the mu lowest scores among parents and every
    // evaluated candidate.
    std::vector<int> all;
    for (uint64_t m : before) all.push_back(ScoreOf(m));
    for (uint64_t m : candidates) all.push_back(ScoreOf(m));
    std::sort(all.begin(), all.end());
    std::vector<int> kept = job.fitness;
    std::sort(kept.begin(), kept.end());
    EXPECT_EQ(kept, std::vector<int>(all.begin(), all.begin() + 6));
    EXPECT_EQ(t.curriculum->generation(), g + 1);
    EXPECT_EQ(t.curriculum->After(Phase::kGeneration, job),
              g == 0 ? Phase::kGeneration : Phase::kTrain);
  }
}

TEST(GaCurriculumTest, RestoreRefusesAPopulationThatIsNotMu) {
  auto t = MakeCurriculumUnderTest(GaJob(1));
  JobCheckpoint cp;
  cp.add_population(1);
  const absl::Status s = t.curriculum->Restore(cp, *t.job);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()),
              ::testing::HasSubstr("a population of 1 (ga.mu 6)"));
}

}  // namespace
}  // namespace scoe
