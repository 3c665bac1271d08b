// The sweep scheduler alone (server/sweep_scheduler.h): which queued job
// starts next, the sweep records, and the starter thread's wake-ups.
#include "server/sweep_scheduler.h"

#include <atomic>
#include <string>
#include <vector>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using Slot = SweepScheduler::Slot;

constexpr v1::JobState kQueued = v1::JOB_STATE_QUEUED;
constexpr v1::JobState kRunning = v1::JOB_STATE_RUNNING;
constexpr v1::JobState kDone = v1::JOB_STATE_SUCCEEDED;

TEST(SweepSchedulerNextToStart, TheFirstQueuedJobWhileFewerRunThanLearners) {
  const std::vector<Slot> jobs = {
      {kDone, false}, {kRunning, false}, {kQueued, false}, {kQueued, false}};
  EXPECT_EQ(SweepScheduler::NextToStart(jobs, 2), 2u);
  EXPECT_EQ(SweepScheduler::NextToStart(jobs, 1), std::nullopt);
  EXPECT_EQ(SweepScheduler::NextToStart(jobs, 5), 2u);
}

TEST(SweepSchedulerNextToStart, OneJobMayAlwaysRun) {
  EXPECT_EQ(SweepScheduler::NextToStart({{kQueued, false}}, 0), 0u);
  EXPECT_EQ(
      SweepScheduler::NextToStart({{kRunning, false}, {kQueued, false}}, 0),
      std::nullopt);
}

TEST(SweepSchedulerNextToStart, AStartingJobCountsAsRunningAndIsNotPicked) {
  const std::vector<Slot> jobs = {{kQueued, true}, {kQueued, false}};
  EXPECT_EQ(SweepScheduler::NextToStart(jobs, 2), 1u);
  EXPECT_EQ(SweepScheduler::NextToStart(jobs, 1), std::nullopt);
}

TEST(SweepSchedulerNextToStart, NothingQueuedNothingToStart) {
  EXPECT_EQ(SweepScheduler::NextToStart({}, 3), std::nullopt);
  EXPECT_EQ(SweepScheduler::NextToStart({{kDone, false}}, 3), std::nullopt);
}

SweepRecord Rec(const std::string& id, int64_t submitted) {
  SweepRecord r;
  r.set_sweep_id(id);
  r.set_submitted_unix(submitted);
  return r;
}

std::vector<std::string> Ids(const std::vector<SweepRecord>& recs) {
  std::vector<std::string> ids;
  for (const SweepRecord& r : recs) ids.push_back(r.sweep_id());
  return ids;
}

TEST(SweepSchedulerRecords, LoadedRecordsAreUniqueAndSortedByTimeThenId) {
  SweepScheduler s;
  EXPECT_TRUE(s.AddLoaded("c.pb", Rec("c", 5)).ok());
  EXPECT_TRUE(s.AddLoaded("b.pb", Rec("b", 7)).ok());
  EXPECT_TRUE(s.AddLoaded("a.pb", Rec("a", 7)).ok());
  absl::Status twice = s.AddLoaded("x.pb", Rec("c", 1));
  EXPECT_EQ(twice.code(), absl::StatusCode::kDataLoss);
  EXPECT_EQ(twice.message(), "'x.pb' names sweep 'c' (empty or twice)");
  EXPECT_EQ(s.AddLoaded("e.pb", Rec("", 1)).code(),
            absl::StatusCode::kDataLoss);
  s.SortLoaded();
  EXPECT_THAT(Ids(s.All()), ElementsAre("c", "a", "b"));
  ASSERT_TRUE(s.Find("b").has_value());
  EXPECT_EQ(s.Find("b")->submitted_unix(), 7);
  EXPECT_FALSE(s.Find("zz").has_value());
}

TEST(SweepSchedulerRecords, ASecondSubmissionCountsAsAResubmission) {
  SweepScheduler s;
  ExpandedSweep sweep;
  sweep.id = "s1";
  sweep.fields = {"seed"};
  SweepJob job;
  job.values = {"3"};
  job.label = "seed=3";
  job.id = "abc";
  sweep.jobs.push_back(job);
  SweepSpec spec;
  bool known = true;
  SweepRecord first = s.Record(sweep, spec, 100, &known);
  EXPECT_FALSE(known);
  EXPECT_EQ(first.sweep_id(), "s1");
  EXPECT_EQ(first.submitted_unix(), 100);
  EXPECT_THAT(first.fields(), ElementsAre("seed"));
  ASSERT_EQ(first.jobs_size(), 1);
  EXPECT_EQ(first.jobs(0).job_id(), "abc");
  EXPECT_EQ(first.jobs(0).label(), "seed=3");
  EXPECT_THAT(first.jobs(0).values(), ElementsAre("3"));
  EXPECT_EQ(first.resubmissions(), 0);
  SweepRecord again = s.Record(sweep, spec, 200, &known);
  EXPECT_TRUE(known);
  EXPECT_EQ(again.submitted_unix(), 100);
  EXPECT_EQ(again.resubmissions(), 1);
  EXPECT_THAT(Ids(s.All()), ElementsAre("s1"));
}

// The starter on a fake clock: a started job (or a Wake) runs the step again
// at once, else only once the clock has moved 200 ms; after Shutdown never.
TEST(SweepSchedulerStarter, TheStepRunsAgainAfter200msOfTheClockUntilShutdown) {
  FakeClock clock;
  SweepScheduler s(&clock);
  std::atomic<int> calls{0};
  // A job started twice, then none to start.
  s.StartThread([&]() { return ++calls <= 2; });
  // The starter waits on the clock once the third step found nothing.
  ASSERT_TRUE(clock.AwaitWaiters(1));
  EXPECT_EQ(calls, 3);
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(199)));
  EXPECT_EQ(calls, 3);
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(1)));
  EXPECT_EQ(calls, 4);
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(200)));
  EXPECT_EQ(calls, 5);
  s.Shutdown();
  s.Join();
  EXPECT_EQ(calls, 5);
}

TEST(SweepSchedulerStarter, AWakeRunsTheStepWithoutTheClockMoving) {
  FakeClock clock;
  SweepScheduler s(&clock);
  std::atomic<int> calls{0};
  absl::Notification second;
  s.StartThread([&]() {
    if (++calls == 2) second.Notify();
    return false;
  });
  ASSERT_TRUE(clock.AwaitWaiters(1));
  EXPECT_EQ(calls, 1);
  s.Wake();
  ASSERT_TRUE(second.WaitForNotificationWithTimeout(absl::Seconds(60)));
}

TEST(SweepSchedulerStarter, DestroyingTheSchedulerStopsTheStarter) {
  FakeClock clock;
  std::atomic<int> calls{0};
  {
    SweepScheduler s(&clock);
    s.StartThread([&]() {
      ++calls;
      return false;
    });
    ASSERT_TRUE(clock.AwaitWaiters(1));
  }
  // Joined: no thread waits on the clock any more.
  EXPECT_FALSE(clock.AwaitWaiters(1, absl::ZeroDuration()));
  EXPECT_EQ(calls, 1);
}

}  // namespace
}  // namespace scoe
