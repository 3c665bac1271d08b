// Mode random's curriculum (common/evolution/random_curriculum.cc): fresh
// levels from the train stream up to the next snapshot, nothing kept.
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/curriculum_fixture.h"

namespace scoe {
namespace {

using ::scoe::testing::MakeCurriculumUnderTest;

TEST(RandomCurriculumTest, TrainsOnFreshLevelsUpToTheSnapshot) {
  JobSpec s;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(
      "mode: 'random' seed: 9 episodes: 30 eval { snapshot_every: 8 "
      "test_count: 5 }",
      &s));
  auto t = MakeCurriculumUnderTest(s);
  JobState& job = *t.job;
  EXPECT_EQ(CurriculumNameOf(job.spec), "random");
  EXPECT_FALSE(t.curriculum->has_members());
  EXPECT_TRUE(t.curriculum->phases().empty());
  t.curriculum->Start(job);
  EXPECT_TRUE(job.members.empty());
  job.episodes = 5;
  TrainUnit unit;
  t.curriculum->FillTraining(job, &unit);
  ASSERT_EQ(unit.scenarios_size(), 3);  // up to the snapshot at 8
  Rng train = Rng::Derive(9, "train-scenarios");
  for (uint64_t m : unit.scenarios()) EXPECT_EQ(m, job.levels.Sample(train));
  job.episodes = 8;
  EXPECT_EQ(t.curriculum->AfterTraining(job), Phase::kTrain);
  job.episodes = 30;
  EXPECT_EQ(t.curriculum->AfterTraining(job), Phase::kFinal);
  JobCheckpoint cp;
  t.curriculum->Save(&cp);
  EXPECT_EQ(cp.ByteSizeLong(), 0u);
}

}  // namespace
}  // namespace scoe
