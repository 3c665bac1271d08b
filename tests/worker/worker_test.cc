// The worker library (worker/worker.h) in process against a real Hub served
// by RpcServer on loopback (tests/server/rpc_fixture.h): a learner and an
// evaluator Worker, each on a thread of this test, finish a tiny job whose
// results must be those of `scoe run` (RunJob + WriteResults); Stop returns
// promptly, idle or in the middle of a job; Create refuses bad options by
// field. Every wait is on a condition (the Hub's WaitForChange, a
// notification) with a deadline.
#include "worker/worker.h"

#include <sys/stat.h>

#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <utility>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/integration/harness.h"
#include "tests/server/rpc_fixture.h"
#include "tests/testing/hub_checks.h"

namespace scoe::worker {
namespace {

using ::testing::HasSubstr;

// A Worker running on a thread of its own, stopped (twice: its units
// abandoned) and joined however the test ends.
class RunningWorker {
 public:
  explicit RunningWorker(std::unique_ptr<Worker> w) : worker_(std::move(w)) {
    thread_ = std::thread([this]() {
      status_ = worker_->Run();
      done_.Notify();
    });
  }
  ~RunningWorker() {
    if (!done_.HasBeenNotified()) {
      worker_->Stop();
      worker_->Stop();
    }
    thread_.join();
  }
  Worker& worker() { return *worker_; }
  // Whether Run returned within `d`.
  bool WaitForExit(absl::Duration d) {
    return done_.WaitForNotificationWithTimeout(d);
  }
  // Run's status, once WaitForExit returned true.
  const absl::Status& status() const { return status_; }

 private:
  std::unique_ptr<Worker> worker_;
  std::thread thread_;
  absl::Notification done_;
  absl::Status status_;
};

class WorkerTest : public testing::RpcFixture {
 protected:
  void SetUp() override { ASSERT_NO_FATAL_FAILURE(StartServer({})); }

  std::unique_ptr<RunningWorker> Start(v1::Role role, const std::string& name,
                                       bool test_resend = false) {
    WorkerOptions o;
    o.client.server = address_;
    o.role = role;
    o.name = name;
    o.test_resend = test_resend;
    auto w = Worker::Create(std::move(o));
    EXPECT_TRUE(w.ok()) << w.status();
    if (!w.ok()) return nullptr;
    return std::make_unique<RunningWorker>(*std::move(w));
  }
  std::string Submit(const JobSpec& spec) {
    v1::SubmitRequest req;
    *req.mutable_spec() = spec;
    auto r = hub_->Submit(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->job_id() : "";
  }
  // The job's status once `done` holds of it, or after `limit`.
  template <typename Pred>
  v1::JobStatus WaitUntil(const std::string& job, Pred done,
                          absl::Duration limit) {
    const absl::Time end = absl::Now() + limit;
    int64_t seq = 0;
    v1::JobStatus st;
    while (absl::Now() < end) {
      auto s = hub_->WaitForChange(job, &seq, end - absl::Now());
      if (!s.ok()) {
        ADD_FAILURE() << s.status();
        break;
      }
      st = *s;
      if (done(st)) break;
    }
    return st;
  }
  // The job's status once it has ended (or after 2 minutes).
  v1::JobStatus WaitForEnd(const std::string& job) {
    return WaitUntil(
        job,
        [](const v1::JobStatus& s) {
          return s.state() != v1::JOB_STATE_RUNNING &&
                 s.state() != v1::JOB_STATE_QUEUED;
        },
        absl::Seconds(120));
  }
  // Stops `w` gracefully: Run must return OK within 10 s.
  static void StopAndExpectOk(RunningWorker& w) {
    w.worker().Stop();
    ASSERT_TRUE(w.WaitForExit(absl::Seconds(10)));
    EXPECT_TRUE(w.status().ok()) << w.status();
  }
};

TEST_F(WorkerTest, ALearnerAndAnEvaluatorFinishAJobAsScoeRunDoes) {
  const JobSpec spec = testing::TinyJobSpec();
  const std::string job = Submit(spec);
  auto learner = Start(v1::ROLE_LEARNER, "learner-1");
  auto evaluator = Start(v1::ROLE_EVALUATOR, "evaluator-1");
  ASSERT_TRUE(learner && evaluator);
  const v1::JobStatus st = WaitForEnd(job);
  ASSERT_EQ(st.state(), v1::JOB_STATE_SUCCEEDED) << st.error();

  auto results = hub_->FetchResults(job);
  ASSERT_TRUE(results.ok()) << results.status();
  auto reference = RunJob(spec, 1, nullptr);
  ASSERT_TRUE(reference.ok()) << reference.status();
  ASSERT_TRUE(WriteResults(**reference, tmp_.path() + "/ref").ok());
  const std::string got = tmp_.path() + "/served";
  ASSERT_EQ(::mkdir(got.c_str(), 0755), 0);
  for (const v1::ResultFile& f : results->files())
    std::ofstream(got + "/" + f.name(), std::ios::binary) << f.content();
  it::ExpectSameResults(got, tmp_.path() + "/ref");

  // Both hand in what they hold and return OK.
  StopAndExpectOk(*learner);
  StopAndExpectOk(*evaluator);
}

// The test hook of tests/deploy/chaos_test.py (SIGUSR1 in scoe-worker): the
// first accepted completion is sent again, and the server counts it as a
// duplicate without changing the job's result.
TEST_F(WorkerTest, TheResendHookSendsADuplicateThatTheServerIgnores) {
  const JobSpec spec = testing::TinyJobSpec();
  const std::string job = Submit(spec);
  auto learner = Start(v1::ROLE_LEARNER, "learner-1");
  auto evaluator = Start(v1::ROLE_EVALUATOR, "evaluator-1", true);
  ASSERT_TRUE(learner && evaluator);
  evaluator->worker().ResendNow();
  const v1::JobStatus st = WaitForEnd(job);
  ASSERT_EQ(st.state(), v1::JOB_STATE_SUCCEEDED) << st.error();
  // Run returns once the resender has sent what was due.
  StopAndExpectOk(*evaluator);
  auto after = hub_->Get(job);
  ASSERT_TRUE(after.ok()) << after.status();
  EXPECT_EQ(after->duplicate_completions(), 1);
  EXPECT_EQ(after->units_completed(), st.units_completed());
}

TEST_F(WorkerTest, StopReturnsPromptlyWhenIdle) {
  auto evaluator = Start(v1::ROLE_EVALUATOR, "idle");
  ASSERT_TRUE(evaluator);
  // Still running with nothing to do (no job), in its 10 s long poll, then
  // stopped: the stop cancels the poll, so it exits well before the poll
  // would have ended.
  static_assert(kLongPollMs >= 10000, "the bound below must be below it");
  EXPECT_FALSE(evaluator->WaitForExit(absl::Milliseconds(300)));
  const absl::Time t0 = absl::Now();
  evaluator->worker().Stop();
  ASSERT_TRUE(evaluator->WaitForExit(absl::Seconds(3)));
  EXPECT_LT(absl::Now() - t0, absl::Seconds(3));
  EXPECT_TRUE(evaluator->status().ok()) << evaluator->status();
}

TEST_F(WorkerTest, StopInTheMiddleOfAJobReturnsPromptly) {
  const std::string job = Submit(testing::TinyJobSpec());
  auto learner = Start(v1::ROLE_LEARNER, "learner-1");
  auto evaluator = Start(v1::ROLE_EVALUATOR, "evaluator-1");
  ASSERT_TRUE(learner && evaluator);
  const v1::JobStatus st = WaitUntil(
      job, [](const v1::JobStatus& s) { return s.units_completed() >= 2; },
      absl::Seconds(60));
  ASSERT_GE(st.units_completed(), 2);
  StopAndExpectOk(*learner);
  StopAndExpectOk(*evaluator);
}

TEST_F(WorkerTest, ARefusedRegistrationEndsRunWithTheRefusal) {
  // An oversized fingerprint: the server refuses it (INVALID_ARGUMENT), which
  // is not worth retrying.
  WorkerOptions o;
  o.client.server = address_;
  o.role = v1::ROLE_EVALUATOR;
  o.numerics_override = std::string(257, 'f');
  auto w = Worker::Create(std::move(o));
  ASSERT_TRUE(w.ok()) << w.status();
  RunningWorker running(*std::move(w));
  ASSERT_TRUE(running.WaitForExit(absl::Seconds(10)));
  EXPECT_EQ(running.status().code(), absl::StatusCode::kInvalidArgument)
      << running.status();
  EXPECT_THAT(std::string(running.status().message()),
              HasSubstr("numerics_fingerprint is 257 bytes"));
}

TEST(WorkerCreateTest, RefusesBadOptionsNamingTheField) {
  WorkerOptions o;
  o.client.server = "127.0.0.1:1";
  auto no_role = Worker::Create(o);
  EXPECT_THAT(std::string(no_role.status().message()),
              HasSubstr("WorkerOptions.role"));
  o.role = v1::ROLE_EVALUATOR;
  for (auto [field, set] :
       std::initializer_list<std::pair<const char*, void (*)(WorkerOptions&)>>{
           {"depth", [](WorkerOptions& w) { w.depth = 17; }},
           {"max_units", [](WorkerOptions& w) { w.max_units = 0; }},
           {"train_threads", [](WorkerOptions& w) { w.train_threads = 3; }},
           {"lease_units", [](WorkerOptions& w) { w.lease_units = 65; }},
           {"lease_scenarios",
            [](WorkerOptions& w) { w.lease_scenarios = 0; }}}) {
    WorkerOptions bad = o;
    set(bad);
    auto w = Worker::Create(bad);
    ASSERT_FALSE(w.ok()) << field;
    EXPECT_EQ(w.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(w.status().message()),
                HasSubstr(absl::StrCat("WorkerOptions.", field, " is ")));
  }
  EXPECT_TRUE(Worker::Create(o).ok());
}

}  // namespace
}  // namespace scoe::worker
