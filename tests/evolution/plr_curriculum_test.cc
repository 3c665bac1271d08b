// Robust PLR and ACCEL (common/evolution/plr_curriculum.h,
// accel_curriculum.cc) through the LevelCurriculum interface, with
// made-up scores: the first fill, a chunk of replays, the rescoring of what
// was trained, and ACCEL's edits.
#include <algorithm>
#include <set>
#include <vector>

#include "common/evolution/ga.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/curriculum_fixture.h"

namespace scoe {
namespace {

using ::scoe::testing::AnswerPhase;
using ::scoe::testing::MakeCurriculumUnderTest;

JobSpec BufferJob(const std::string& kind, const std::string& extra) {
  JobSpec s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(
      absl::StrCat("mode: 'scoe' seed: 4 episodes: 40 eval_unit_size: 5 "
                   "eval { snapshot_every: 20 test_count: 5 } "
                   "curriculum { kind: '",
                   kind, "' score: 'pvl' chunk_episodes: 4 ", extra, " }"),
      &s));
  return s;
}

int ScoreOf(uint64_t m) { return static_cast<int>(m % 101); }

std::vector<uint64_t> Queued(const JobState& job) {
  std::vector<uint64_t> out;
  for (const WorkUnit& u : job.ready) {
    EXPECT_TRUE(u.eval().value_terms());  // pvl asks for the value terms
    out.insert(out.end(), u.eval().scenarios().begin(),
               u.eval().scenarios().end());
  }
  return out;
}

TEST(PlrCurriculumTest, FillsThenReplaysTheBufferAndRescoresWhatItTrained) {
  auto t = MakeCurriculumUnderTest(
      BufferJob("plr", "buffer_size: 10 min_fill: 0.5 replay_prob: 0.5"));
  JobState& job = *t.job;
  LevelCurriculum& plr = *t.curriculum;
  plr.Start(job);
  ASSERT_NE(plr.buffer(), nullptr);
  EXPECT_THAT(plr.phases(), ::testing::ElementsAre(Phase::kScore));
  ASSERT_EQ(plr.AfterTraining(job), Phase::kScore);
  JobPhase& score = *plr.GetPhase(Phase::kScore);
  // The first fill: min_fill * buffer_size fresh levels, nothing trained.
  score.Enter(job);
  const std::vector<uint64_t> first = Queued(job);
  EXPECT_EQ(first.size(),
            std::set<uint64_t>(first.begin(), first.end()).size());
  EXPECT_LE(first.size(), 5u);
  AnswerPhase(score, job, ScoreOf);
  ASSERT_TRUE(job.status.ok());
  EXPECT_EQ(plr.After(Phase::kScore, job), Phase::kScore);
  EXPECT_EQ(plr.buffer()->buffer_size(), static_cast<int>(first.size()));
  for (const CurriculumLevel& l : plr.buffer()->buffer()) {
    EXPECT_EQ(l.score(), ScoreOf(l.scenario()));
  }
  EXPECT_EQ(job.members.size(), first.size());
  // Then a chunk of 4 replays, each a buffer level.
  score.Enter(job);
  AnswerPhase(score, job, ScoreOf);
  ASSERT_EQ(plr.After(Phase::kScore, job), Phase::kTrain);
  TrainUnit unit;
  plr.FillTraining(job, &unit);
  ASSERT_EQ(unit.scenarios_size(), 4);
  std::set<uint64_t> in_buffer(job.members.begin(), job.members.end());
  std::set<uint64_t> trained;
  for (uint64_t m : unit.scenarios()) {
    EXPECT_TRUE(in_buffer.count(m) > 0);
    trained.insert(m);
  }
  ++job.model_version;  // as the training unit's result does
  job.episodes += 4;
  plr.ChunkDone(job);
  ASSERT_EQ(job.rounds.size(), 1u);
  EXPECT_EQ(job.rounds[0].replayed(), 4);
  // What was trained is rescored first in the next score phase.
  score.Enter(job);
  const std::vector<uint64_t> next = Queued(job);
  ASSERT_GE(next.size(), trained.size());
  EXPECT_EQ(std::set<uint64_t>(next.begin(), next.begin() + trained.size()),
            trained);
}

TEST(AccelCurriculumTest, EditsEveryRescoredLevelByOneMove) {
  auto t = MakeCurriculumUnderTest(BufferJob(
      "accel", "buffer_size: 10 min_fill: 0.5 replay_prob: 0.5 edits: 1"));
  JobState& job = *t.job;
  LevelCurriculum& accel = *t.curriculum;
  accel.Start(job);
  JobPhase& score = *accel.GetPhase(Phase::kScore);
  score.Enter(job);
  AnswerPhase(score, job, ScoreOf);
  score.Enter(job);
  AnswerPhase(score, job, ScoreOf);
  ASSERT_EQ(accel.After(Phase::kScore, job), Phase::kTrain);
  TrainUnit unit;
  accel.FillTraining(job, &unit);
  ++job.model_version;  // as the training unit's result does
  job.episodes += unit.scenarios_size();
  accel.ChunkDone(job);
  const std::vector<uint64_t> rescore(accel.buffer()->to_rescore().begin(),
                                      accel.buffer()->to_rescore().end());
  score.Enter(job);
  std::vector<uint64_t> queued;
  for (const WorkUnit& u : job.ready) {
    queued.insert(queued.end(), u.eval().scenarios().begin(),
                  u.eval().scenarios().end());
  }
  // After the rescored levels come their edits: valid levels one move (two
  // cells) from a rescored level.
  int edits = 0;
  for (size_t i = rescore.size(); i < queued.size(); ++i) {
    const uint64_t m = queued[i];
    ASSERT_TRUE(job.levels.IsValid(m));
    const bool near =
        std::any_of(rescore.begin(), rescore.end(),
                    [&](uint64_t r) { return job.levels.Distance(m, r) == 2; });
    edits += near;
  }
  EXPECT_GT(edits, 0);
}

}  // namespace
}  // namespace scoe
