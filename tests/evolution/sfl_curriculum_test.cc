// SFL (common/evolution/sfl_curriculum.cc) through the LevelCurriculum
// interface, with made-up scores: a refresh keeps the best samples, the
// chunk trains on them, and no refresh happens before it is due.
#include <algorithm>
#include <set>
#include <vector>

#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/curriculum_fixture.h"

namespace scoe {
namespace {

using ::scoe::testing::AnswerPhase;
using ::scoe::testing::MakeCurriculumUnderTest;

int ScoreOf(uint64_t m) { return static_cast<int>(m % 101); }

TEST(SflCurriculumTest, KeepsTheBestSamplesAndTrainsOnThem) {
  JobSpec s;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(
      "mode: 'scoe' seed: 6 episodes: 40 eval_unit_size: 4 "
      "eval { snapshot_every: 20 test_count: 5 } "
      "curriculum { kind: 'sfl' score: 'pvl' chunk_episodes: 4 "
      "sfl_samples: 12 sfl_keep: 3 sfl_refresh_every: 10 "
      "sfl_buffer_fraction: 1 }",
      &s));
  auto t = MakeCurriculumUnderTest(s);
  JobState& job = *t.job;
  LevelCurriculum& sfl = *t.curriculum;
  sfl.Start(job);
  JobPhase& score = *sfl.GetPhase(Phase::kScore);
  score.Enter(job);
  std::vector<uint64_t> sampled;
  for (const WorkUnit& u : job.ready) {
    sampled.insert(sampled.end(), u.eval().scenarios().begin(),
                   u.eval().scenarios().end());
  }
  // The samples come from the buffer's own stream.
  Rng rng = Rng::Derive(6, "sfl-samples");
  std::vector<uint64_t> expected;
  for (int i = 0; i < 12; ++i) expected.push_back(job.levels.Sample(rng));
  std::vector<uint64_t> distinct;
  for (uint64_t m : expected) {
    if (std::find(distinct.begin(), distinct.end(), m) == distinct.end())
      distinct.push_back(m);
  }
  EXPECT_EQ(sampled, distinct);
  AnswerPhase(score, job, ScoreOf);
  ASSERT_TRUE(job.status.ok());
  ASSERT_EQ(sfl.After(Phase::kScore, job), Phase::kTrain);
  std::vector<int> scores;
  for (uint64_t m : distinct) scores.push_back(ScoreOf(m));
  std::sort(scores.rbegin(), scores.rend());
  ASSERT_EQ(sfl.buffer()->buffer_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(sfl.buffer()->buffer(i).score(), scores[i]);
  }
  TrainUnit unit;
  sfl.FillTraining(job, &unit);
  ASSERT_EQ(unit.scenarios_size(), 4);
  const std::set<uint64_t> kept(job.members.begin(), job.members.end());
  for (uint64_t m : unit.scenarios()) EXPECT_TRUE(kept.count(m) > 0);
  job.episodes += 4;
  sfl.ChunkDone(job);
  EXPECT_EQ(sfl.buffer()->to_rescore_size(), 0);
  // 4 of 10 episodes since the refresh: the next score phase scores nothing.
  score.Enter(job);
  EXPECT_TRUE(job.ready.empty());
}

}  // namespace
}  // namespace scoe
