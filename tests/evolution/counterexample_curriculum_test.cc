// The counterexample curriculum (common/evolution/counterexample_
// curriculum.cc): through its interface with made-up outcomes (the buffer
// it builds from a pass and a re-check, the shares it trains on), and as a
// job on the small layout (its phase schedule, its cost counters, the same
// bytes twice and after a restore in each of its phases), plus its spec's
// defaults and refusals.
#include <map>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/job_spec.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/curriculum_fixture.h"
#include "tests/testing/small_job.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

JobSpec Spec(const std::string& text) {
  JobSpec s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  return s;
}

// Answers every queued unit of `phase`: a level fails when `fails(level)`,
// with score `score(level)`.
void Answer(JobPhase& phase, JobState& job,
            const std::function<bool(uint64_t)>& fails,
            const std::function<int(uint64_t)>& score) {
  std::vector<WorkUnit> units = std::move(job.ready);
  job.ready.clear();
  for (const WorkUnit& u : units) {
    ASSERT_TRUE(u.has_eval());
    UnitResult r;
    r.set_unit_id(u.unit_id());
    for (uint64_t m : u.eval().scenarios()) {
      EpisodeSummary* o = r.mutable_eval()->add_outcomes();
      o->set_score(score(m));
      o->set_success(!fails(m));
      o->set_steps(10);
    }
    ASSERT_TRUE(phase.Accept(u, r, job).ok());
  }
  phase.Finish(job, 0);
}

TEST(CounterexampleCurriculumTest, APassKeepsTheWorstFailuresThenTheNearOnes) {
  testing::CurriculumUnderTest t = testing::MakeCurriculumUnderTest(
      SmallJob("scoe",
               "eval { sealed_split: true } curriculum { kind: "
               "'counterexample' cex_max_failures: 3 cex_near: 2 "
               "cex_failure_share: 1 cex_near_share: 0 }"));
  ASSERT_NE(t.job, nullptr);
  JobState& job = *t.job;
  LevelCurriculum& cur = *t.curriculum;
  cur.Start(job);
  ASSERT_EQ(cur.AfterTraining(job), Phase::kCexPass);
  JobPhase* pass = cur.GetPhase(Phase::kCexPass);
  pass->Enter(job);
  auto half = job.levels.Enumerate();
  ASSERT_TRUE(half.ok());
  // A made-up agent: levels with an even rank fail, the score is the rank.
  std::map<uint64_t, int> rank;
  for (size_t i = 0; i < half->size(); ++i) rank[(*half)[i]] = i;
  int played = 0;
  for (const WorkUnit& u : job.ready) played += u.eval().scenarios_size();
  EXPECT_EQ(played, static_cast<int>(half->size()));
  Answer(
      *pass, job, [&](uint64_t m) { return rank[m] % 2 == 0; },
      [&](uint64_t m) { return rank[m]; });
  // Failures 0, 2, 4 (lowest scores first, at most 3), then successes 1, 3.
  ASSERT_EQ(cur.buffer()->buffer_size(), 5);
  std::vector<int> ranks;
  std::vector<bool> failed;
  for (const CurriculumLevel& l : cur.buffer()->buffer()) {
    ranks.push_back(rank[l.scenario()]);
    failed.push_back(l.failed());
  }
  EXPECT_THAT(ranks, ElementsAre(0, 2, 4, 1, 3));
  EXPECT_THAT(failed, ElementsAre(true, true, true, false, false));
  EXPECT_EQ(job.members.size(), 5u);
  EXPECT_EQ(job.time.counterexample_evaluations(),
            static_cast<int64_t>(half->size()));
  // Every training episode is a failure (share 1).
  EXPECT_EQ(cur.After(Phase::kCexPass, job), Phase::kTrain);
  TrainUnit unit;
  cur.FillTraining(job, &unit);
  ASSERT_GT(unit.scenarios_size(), 0);
  for (uint64_t m : unit.scenarios()) EXPECT_EQ(rank[m] % 2, 0);
}

TEST(CounterexampleCurriculumTest, ARecheckPlaysTheBufferAndFreshLevels) {
  testing::CurriculumUnderTest t = testing::MakeCurriculumUnderTest(
      SmallJob("scoe",
               "curriculum { kind: 'counterexample' cex_pass_every: 100 "
               "cex_fresh: 4 cex_near: 1 }"));
  ASSERT_NE(t.job, nullptr);
  JobState& job = *t.job;
  LevelCurriculum& cur = *t.curriculum;
  cur.Start(job);
  JobPhase* pass = cur.GetPhase(Phase::kCexPass);
  pass->Enter(job);
  // Everything fails at first.
  Answer(
      *pass, job, [](uint64_t) { return true; }, [](uint64_t) { return -5; });
  const int first = cur.buffer()->buffer_size();
  EXPECT_GT(first, 0);
  job.episodes = 2;
  ASSERT_EQ(cur.AfterTraining(job), Phase::kCexCheck);
  JobPhase* check = cur.GetPhase(Phase::kCexCheck);
  check->Enter(job);
  std::set<uint64_t> asked;
  for (const WorkUnit& u : job.ready)
    asked.insert(u.eval().scenarios().begin(), u.eval().scenarios().end());
  for (const CurriculumLevel& l : cur.buffer()->buffer())
    EXPECT_TRUE(asked.count(l.scenario())) << "buffer level not rechecked";
  // Now everything succeeds: no failures, one near failure kept.
  Answer(
      *check, job, [](uint64_t) { return false; }, [](uint64_t) { return 7; });
  ASSERT_EQ(cur.buffer()->buffer_size(), 1);
  EXPECT_FALSE(cur.buffer()->buffer(0).failed());
}

// The small layout's training half, passes every 8 of 12 episodes (at 0
// and 8) in chunks of 2, re-checks between.
JobSpec SmallCex(const std::string& extra = "") {
  return SmallJob(
      "scoe", absl::StrCat("eval { sealed_split: true } curriculum { kind: "
                           "'counterexample' cex_pass_every: 8 cex_fresh: 5 "
                           "cex_near: 3 chunk_episodes: 2 } ",
                           extra));
}

TEST(CounterexampleCurriculumTest, AJobPassesOnScheduleAndRepeatsItself) {
  auto c = testing::MustCreateCoordinator(SmallCex());
  ASSERT_NE(c, nullptr);
  std::vector<std::string> phases;
  std::vector<int64_t> pass_at;
  UnitRunner runner;
  while (!c->done()) {
    const std::vector<WorkUnit> units = c->TakeUnits();
    ASSERT_FALSE(units.empty()) << c->status();
    phases.push_back(Coordinator::PhaseName(c->phase()));
    if (c->phase() == Coordinator::Phase::kCexPass)
      pass_at.push_back(c->episodes());
    const Model model = c->model();
    for (const WorkUnit& u : units) {
      if (u.has_train()) EXPECT_LE(u.train().scenarios_size(), 2);
      ASSERT_TRUE(c->Complete(testing::MustRun(runner, u, model)).ok());
    }
  }
  ASSERT_TRUE(c->status().ok()) << c->status();
  EXPECT_THAT(pass_at, ElementsAre(0, 8));
  EXPECT_THAT(phases, ::testing::Contains("counterexample-check"));
  EXPECT_EQ(c->episodes(), 12);
  EXPECT_FALSE(c->hardest().empty());
  EXPECT_EQ(c->curriculum_name(), "counterexample");
  ASSERT_NE(c->curriculum_state().buffer_size(), 0);
  // Two passes over the small layout's training half.
  auto half =
      FactoryLevels(c->layout(), c->spec().ga(), Half::kTraining).Count();
  ASSERT_TRUE(half.ok());
  EXPECT_EQ(c->time().counterexample_evaluations(), 2 * *half);
  int replayed = 0;
  for (const RoundPoint& r : c->rounds()) replayed += r.replayed();
  EXPECT_GT(replayed, 0);
  // The same bytes again.
  auto again = testing::MustCreateCoordinator(SmallCex());
  Drive(*again);
  EXPECT_EQ(testing::Outcome(*again), testing::Outcome(*c));
  EXPECT_EQ(again->curriculum_state().SerializeAsString(),
            c->curriculum_state().SerializeAsString());
}

TEST(CounterexampleCurriculumTest, ARestoreInEitherOfItsPhasesEndsTheSame) {
  auto c = testing::MustCreateCoordinator(SmallCex());
  ASSERT_NE(c, nullptr);
  Drive(*c);
  const std::string expected = testing::Outcome(*c);
  // The batch at which each of its phases first runs.
  std::vector<std::string> seen;
  auto probe = testing::MustCreateCoordinator(SmallCex());
  Drive(*probe, &seen);
  int pass = -1, check = -1;
  for (size_t i = 0; i < seen.size(); ++i) {
    if (seen[i] == "counterexample-pass" && pass < 0) pass = i;
    if (seen[i] == "counterexample-check" && check < 0) check = i;
  }
  ASSERT_GE(pass, 0);
  ASSERT_GE(check, 0);
  auto a =
      FinishAfterARestore(SmallCex(), pass, Coordinator::Phase::kCexPass, 0);
  ASSERT_NE(a, nullptr);
  EXPECT_EQ(testing::Outcome(*a), expected);
  auto b =
      FinishAfterARestore(SmallCex(), check, Coordinator::Phase::kCexCheck, 0);
  ASSERT_NE(b, nullptr);
  EXPECT_EQ(testing::Outcome(*b), expected);
}

TEST(CounterexampleCurriculumTest, ItsSpecHasDefaultsAndRefusals) {
  auto r = ResolveJobSpec(Spec("curriculum { kind: 'counterexample' }"));
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->curriculum().cex_pass_every(), 1000);
  EXPECT_EQ(r->curriculum().cex_fresh(), 200);
  EXPECT_EQ(r->curriculum().cex_max_failures(), 2000);
  EXPECT_EQ(r->curriculum().cex_near(), 500);
  EXPECT_DOUBLE_EQ(r->curriculum().cex_failure_share(), 0.5);
  EXPECT_DOUBLE_EQ(r->curriculum().cex_near_share(), 0.25);
  EXPECT_EQ(r->curriculum().chunk_episodes(), 50);
  EXPECT_FALSE(r->curriculum().has_score());

  auto sum = ResolveJobSpec(
      Spec("curriculum { kind: 'counterexample' cex_failure_share: 0.8 "
           "cex_near_share: 0.3 }"));
  EXPECT_THAT(sum.status().message(), HasSubstr("at most 1"));
  auto range = ResolveJobSpec(
      Spec("curriculum { kind: 'counterexample' cex_pass_every: 0 }"));
  EXPECT_THAT(range.status().message(),
              HasSubstr("curriculum.cex_pass_every: 0 is out of range"));
  auto other = ResolveJobSpec(
      Spec("curriculum { kind: 'counterexample' buffer_size: 10 }"));
  EXPECT_THAT(other.status().message(), HasSubstr("counterexample takes"));
  auto random = ResolveJobSpec(
      Spec("mode: 'random' curriculum { kind: 'counterexample' }"));
  EXPECT_FALSE(random.ok());
  // The other kinds refuse its fields.
  auto ga = ResolveJobSpec(Spec("curriculum { cex_fresh: 3 }"));
  EXPECT_THAT(ga.status().message(), HasSubstr("cex_*"));
  auto plr = ResolveJobSpec(Spec("curriculum { kind: 'plr' cex_near: 3 }"));
  EXPECT_THAT(plr.status().message(), HasSubstr("cex_*"));
  EXPECT_THAT(CurriculumNames(), ::testing::Contains("counterexample"));
}

}  // namespace
}  // namespace scoe
