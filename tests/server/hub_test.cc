// The Hub in process: its numerics guard (a job is pinned to the numerics
// fingerprint of the worker that takes its first unit, only workers with that
// fingerprint get its units, the others are told why, and the pin survives a
// server restart) and Progress, what the Lab draws. Workers are driven by
// hand (UnitRunner) and registered with made-up fingerprints.
#include "server/hub.h"

#include <stdlib.h>
#include <unistd.h>

#include <atomic>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "common/base/file_io.h"
#include "common/base/text_proto.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/result_log.h"
#include "server/sealed_file.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/hub_worker.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

// Runs in well under a second: 4 test scenarios, a population of 4, a tiny
// network.
constexpr char kTinySpec[] = R"(preset: "quick"
episodes: 12
eval_unit_size: 2
ga { mu: 4 lambda: 4 generations: 1 tournament: 2 }
eval { test_count: 4 snapshot_every: 4 hardest_count: 2 }
dqn {
  network { filters: 4 dense_units: 8 }
  replay_capacity: 64 warmup: 8 batch_size: 4 target_sync: 10
}
)";

JobSpec TinySpec() {
  JobSpec spec;
  EXPECT_TRUE(ParseTextProto(kTinySpec, "tiny spec", &spec).ok());
  return spec;
}

class HubNumerics : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    dir_ = tmp_.path();
    options_.data_dir = dir_ + "/data";
    options_.lease = absl::Seconds(3600);  // no lease expires in a test
    StartHub();
  }
  void TearDown() override {
    hub_.reset();  // before tmp_ goes
  }
  void StartHub() {
    hub_ = std::make_unique<Hub>(options_);
    ASSERT_TRUE(hub_->Start().ok());
  }
  // A new server process on the same data directory: workers must register
  // again.
  void Restart() {
    hub_.reset();  // drains the queued writes
    StartHub();
  }

  std::string Submit() {
    v1::SubmitRequest req;
    *req.mutable_spec() = TinySpec();
    auto r = hub_->Submit(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->job_id() : "";
  }
  std::string Register(v1::Role role, const std::string& numerics) {
    v1::RegisterRequest req;
    req.set_role(role);
    req.set_name(numerics.empty() ? "old" : numerics);
    req.set_numerics_fingerprint(numerics);
    auto r = hub_->Register(req, "test");
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? r->worker_id() : "";
  }
  v1::LeaseUnitResponse Lease(const std::string& worker) {
    v1::LeaseUnitRequest req;
    req.set_worker_id(worker);
    req.set_wait_ms(0);
    auto r = hub_->LeaseUnit(req);
    EXPECT_TRUE(r.ok()) << r.status();
    return r.ok() ? *r : v1::LeaseUnitResponse();
  }
  // Runs the leased unit and hands in its result, which must be accepted.
  void RunAndComplete(const std::string& worker,
                      const v1::LeaseUnitResponse& lease) {
    std::unique_ptr<UnitRunner>& runner = runners_[lease.unit().job_id()];
    if (!runner) runner = std::make_unique<UnitRunner>();
    auto r = testing::RunAndComplete(*hub_, *runner, worker, lease);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_TRUE(r->accepted());
  }
  // The job's model.pb and hardest.csv are those of `spec` run in-process.
  void ExpectSameAsInProcess(const std::string& job, const JobSpec& spec) {
    auto reference = RunJob(spec, 1, nullptr);
    ASSERT_TRUE(reference.ok()) << reference.status();
    const std::string ref_dir = absl::StrCat(dir_, "/reference-", job);
    ASSERT_TRUE(WriteResults(**reference, ref_dir).ok());
    auto results = hub_->FetchResults(job);
    ASSERT_TRUE(results.ok()) << results.status();
    int compared = 0;
    for (const v1::ResultFile& f : results->files()) {
      if (f.name() != "model.pb" && f.name() != "hardest.csv") continue;
      auto want = ReadFile(ref_dir + "/" + f.name());
      ASSERT_TRUE(want.ok()) << want.status();
      EXPECT_EQ(f.content(), *want) << job << " " << f.name();
      ++compared;
    }
    EXPECT_EQ(compared, 2);
  }
  v1::JobStatus Status(const std::string& job) {
    auto st = hub_->Get(job);
    EXPECT_TRUE(st.ok()) << st.status();
    return st.ok() ? *st : v1::JobStatus();
  }

  TempDir tmp_{"scoe-hub-test-", ::testing::TempDir()};
  std::string dir_;
  HubOptions options_;
  std::unique_ptr<Hub> hub_;
  // One per job: UnitRunner caches its network by model version only.
  std::map<std::string, std::unique_ptr<UnitRunner>> runners_;
};

TEST_F(HubNumerics, APinnedJobIsServedOnlyToItsNumericsAndGivesTheSameBytes) {
  const std::string job = Submit();
  const std::string learner_a = Register(v1::ROLE_LEARNER, "fp-a");
  const std::string eval_a = Register(v1::ROLE_EVALUATOR, "fp-a");
  const std::string eval_b = Register(v1::ROLE_EVALUATOR, "fp-b");
  // Not pinned yet, but no learner has fp-b: the job would end up with two
  // numerics.
  v1::LeaseUnitResponse lease = Lease(eval_b);
  EXPECT_FALSE(lease.has_unit());
  EXPECT_THAT(lease.refusals(),
              ElementsAre(absl::StrCat(
                  "job ", job,
                  " is not pinned to a numerics fingerprint yet and no "
                  "connected learner has this worker's (fp-b): a job takes "
                  "its learner's numerics")));
  EXPECT_EQ(Status(job).numerics_fingerprint(), "");

  lease = Lease(eval_a);
  ASSERT_TRUE(lease.has_unit());
  EXPECT_THAT(lease.refusals(), IsEmpty());
  EXPECT_EQ(Status(job).numerics_fingerprint(), "fp-a");
  EXPECT_EQ(hub_->List().jobs(0).numerics_fingerprint(), "fp-a");
  RunAndComplete(eval_a, lease);

  // Now a learner with fp-b does not help: the job is pinned.
  const std::string learner_b = Register(v1::ROLE_LEARNER, "fp-b");
  const std::string old_eval = Register(v1::ROLE_EVALUATOR, "");
  const std::string pinned =
      absl::StrCat("job ", job, " is pinned to numerics fp-a; this worker ");
  int served = 0;
  while (Status(job).state() == v1::JOB_STATE_RUNNING) {
    ASSERT_LT(served, 10000) << "the job does not end";
    for (const std::string& w : {eval_b, learner_b}) {
      lease = Lease(w);
      ASSERT_FALSE(lease.has_unit()) << w << " got a unit";
      EXPECT_THAT(lease.refusals(),
                  ElementsAre(absl::StrCat(pinned, "has fp-b")));
    }
    lease = Lease(old_eval);
    ASSERT_FALSE(lease.has_unit()) << "a worker without fingerprint got a unit";
    EXPECT_THAT(lease.refusals(),
                ElementsAre(absl::StrCat(pinned,
                                         "sent no numerics fingerprint (it "
                                         "predates them): upgrade it")));
    bool any = false;
    for (const std::string& w : {learner_a, eval_a}) {
      lease = Lease(w);
      if (!lease.has_unit()) continue;
      any = true;
      ++served;
      RunAndComplete(w, lease);
      if (HasFatalFailure()) return;
    }
    ASSERT_TRUE(any) << "the job is running but has no unit for fp-a";
  }
  ASSERT_EQ(Status(job).state(), v1::JOB_STATE_SUCCEEDED)
      << Status(job).error();
  EXPECT_GT(served, 10);

  // The same bytes as the job run in-process.
  ExpectSameAsInProcess(job, TinySpec());

  // A finished job keeps its pin across a restart.
  Restart();
  EXPECT_EQ(Status(job).numerics_fingerprint(), "fp-a");
}

TEST_F(HubNumerics, ThePinSurvivesARestartOfARunningJob) {
  const std::string job = Submit();
  Register(v1::ROLE_LEARNER, "fp-a");
  const v1::LeaseUnitResponse first =
      Lease(Register(v1::ROLE_EVALUATOR, "fp-a"));
  ASSERT_TRUE(first.has_unit());
  ASSERT_EQ(Status(job).numerics_fingerprint(), "fp-a");
  Restart();
  const v1::JobStatus st = Status(job);
  EXPECT_EQ(st.state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(st.restarts(), 1);
  EXPECT_EQ(st.numerics_fingerprint(), "fp-a");
  // Even with a learner of its own numerics, fp-b stays out.
  Register(v1::ROLE_LEARNER, "fp-b");
  v1::LeaseUnitResponse lease = Lease(Register(v1::ROLE_EVALUATOR, "fp-b"));
  EXPECT_FALSE(lease.has_unit());
  EXPECT_THAT(lease.refusals(),
              ElementsAre(absl::StrCat("job ", job,
                                       " is pinned to numerics fp-a; this "
                                       "worker has fp-b")));
  // The unit in flight before the restart is issued again, to fp-a.
  lease = Lease(Register(v1::ROLE_EVALUATOR, "fp-a"));
  ASSERT_TRUE(lease.has_unit());
  EXPECT_EQ(lease.unit().unit_id(), first.unit().unit_id());
}

// Old workers (no fingerprint) keep a server with old workers only working
// as before: they serve jobs not pinned yet and never pin one. The first
// worker with a fingerprint to take a unit pins the job, here a learner after
// an old evaluator did the first snapshot.
TEST_F(HubNumerics, OldWorkersServeOnlyJobsNotPinnedAndALearnerPins) {
  const std::string job = Submit();
  const std::string old_eval = Register(v1::ROLE_EVALUATOR, "");
  int snapshot_units = 0;
  for (v1::LeaseUnitResponse l = Lease(old_eval); l.has_unit();
       l = Lease(old_eval)) {
    RunAndComplete(old_eval, l);
    if (HasFatalFailure()) return;
    ++snapshot_units;
  }
  EXPECT_EQ(snapshot_units, 2);  // 4 test scenarios in units of 2
  EXPECT_EQ(Status(job).numerics_fingerprint(), "");
  EXPECT_EQ(Status(job).phase(), "train");

  const std::string learner_b = Register(v1::ROLE_LEARNER, "fp-b");
  v1::LeaseUnitResponse lease = Lease(learner_b);
  ASSERT_TRUE(lease.has_unit());
  ASSERT_TRUE(lease.unit().has_train());
  EXPECT_EQ(Status(job).numerics_fingerprint(), "fp-b");
  RunAndComplete(learner_b, lease);

  const std::string pinned =
      absl::StrCat("job ", job, " is pinned to numerics fp-b; this worker ");
  lease = Lease(old_eval);
  EXPECT_FALSE(lease.has_unit());
  EXPECT_THAT(lease.refusals(),
              ElementsAre(absl::StrCat(pinned,
                                       "sent no numerics fingerprint (it "
                                       "predates them): upgrade it")));
  lease = Lease(Register(v1::ROLE_EVALUATOR, "fp-a"));
  EXPECT_FALSE(lease.has_unit());
  EXPECT_THAT(lease.refusals(), ElementsAre(absl::StrCat(pinned, "has fp-a")));
  lease = Lease(Register(v1::ROLE_EVALUATOR, "fp-b"));
  EXPECT_TRUE(lease.has_unit());
}

TEST_F(HubNumerics, RefusalsNameEveryJobThatRefuses) {
  const std::string a = Submit();
  const std::string b = Submit();
  const std::string learner_a = Register(v1::ROLE_LEARNER, "fp-a");
  const std::string eval_a = Register(v1::ROLE_EVALUATOR, "fp-a");
  // Pin both jobs: the first lease of each.
  std::set<std::string> pinned_jobs;
  for (int i = 0; i < 8 && pinned_jobs.size() < 2; ++i) {
    const v1::LeaseUnitResponse l = Lease(eval_a);
    ASSERT_TRUE(l.has_unit());
    pinned_jobs.insert(l.unit().job_id());
  }
  ASSERT_EQ(pinned_jobs.size(), 2u);
  Register(v1::ROLE_LEARNER, "fp-b");
  const v1::LeaseUnitResponse lease =
      Lease(Register(v1::ROLE_EVALUATOR, "fp-b"));
  EXPECT_FALSE(lease.has_unit());
  EXPECT_THAT(
      lease.refusals(),
      ElementsAre(absl::StrCat("job ", a,
                               " is pinned to numerics fp-a; this worker "
                               "has fp-b"),
                  absl::StrCat("job ", b,
                               " is pinned to numerics fp-a; this worker "
                               "has fp-b")));
  (void)learner_a;
}

TEST_F(HubNumerics, RegisterRefusesAnOversizedFingerprint) {
  v1::RegisterRequest req;
  req.set_role(v1::ROLE_EVALUATOR);
  req.set_numerics_fingerprint(std::string(257, 'x'));
  auto r = hub_->Register(req, "test");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(r.status().message(),
              HasSubstr("numerics_fingerprint is 257 bytes (at most 256)"));
  req.set_numerics_fingerprint(std::string(256, 'x'));
  EXPECT_TRUE(hub_->Register(req, "test").ok());
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

// Hub::Progress, what the Lab draws: live from the coordinator while the job
// runs, from the last checkpoint once it has finished (also after a
// restart), equal to the same job run in-process.
class HubProgress : public HubNumerics {};

TEST_F(HubProgress, IsTheCoordinatorsWhileRunningAndTheCheckpointsAfter) {
  EXPECT_EQ(hub_->Progress("j999").status().code(),
            absl::StatusCode::kNotFound);
  const std::string job = Submit();
  auto running = hub_->Progress(job);
  ASSERT_TRUE(running.ok()) << running.status();
  EXPECT_TRUE(running->spec().has_layout());
  EXPECT_EQ(running->population_size(), 4);
  const std::string learner = Register(v1::ROLE_LEARNER, "fp");
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  int served = 0;
  while (Status(job).state() == v1::JOB_STATE_RUNNING) {
    ASSERT_LT(served++, 10000) << "the job does not end";
    for (const std::string& w : {learner, eval}) {
      v1::LeaseUnitResponse lease = Lease(w);
      if (lease.has_unit()) RunAndComplete(w, lease);
      if (HasFatalFailure()) return;
    }
  }
  ASSERT_EQ(Status(job).state(), v1::JOB_STATE_SUCCEEDED);
  auto reference = RunJob(TinySpec(), 1, nullptr);
  ASSERT_TRUE(reference.ok()) << reference.status();
  const Coordinator& c = **reference;
  for (int pass = 0; pass < 2; ++pass) {
    auto p = hub_->Progress(job);
    ASSERT_TRUE(p.ok()) << p.status();
    ASSERT_EQ(p->curve_size(), static_cast<int>(c.curve().size()));
    ASSERT_GT(p->curve_size(), 1);
    for (int i = 0; i < p->curve_size(); ++i) {
      EXPECT_EQ(p->curve(i).episodes(), c.curve()[i].episodes());
      EXPECT_EQ(p->curve(i).mean_score(), c.curve()[i].mean_score());
    }
    ASSERT_EQ(p->hardest_size(), static_cast<int>(c.hardest().size()));
    for (int i = 0; i < p->hardest_size(); ++i)
      EXPECT_EQ(p->hardest(i).scenario(), c.hardest()[i].scenario());
    EXPECT_EQ(p->rounds_size(), static_cast<int>(c.rounds().size()));
    EXPECT_FALSE(p->has_learner());
    EXPECT_TRUE(p->spec().has_layout());
    Restart();  // the second pass reads it back from disk
  }
}

// Per-job locks (hub.h): several jobs driven at once from many threads (a
// learner, evaluators taking several units per lease, a watcher reading
// every job's status, list and progress) all finish, and each gives the
// bytes of its in-process run.
TEST_F(HubNumerics, JobsDrivenFromManyThreadsAtOnceEndAsInProcess) {
  constexpr int kJobs = 4, kEvaluators = 4;
  std::vector<std::string> jobs;
  for (int j = 0; j < kJobs; ++j) {
    v1::SubmitRequest req;
    *req.mutable_spec() = TinySpec();
    req.mutable_spec()->set_seed(100 + j);
    auto r = hub_->Submit(req);
    ASSERT_TRUE(r.ok()) << r.status();
    jobs.push_back(r->job_id());
  }
  std::atomic<bool> stop{false};
  std::atomic<int> failures{0};
  // A worker thread: leases (up to 3 units per answer for an evaluator) and
  // hands in every result, with runners of its own, until `stop`.
  auto work = [&](v1::Role role) {
    v1::RegisterRequest reg;
    reg.set_role(role);
    reg.set_name("thread");
    reg.set_numerics_fingerprint("fp-a");
    auto me = hub_->Register(reg, "test");
    if (!me.ok()) return failures.fetch_add(1), void();
    std::map<std::string, std::unique_ptr<UnitRunner>> runners;
    while (!stop.load()) {
      v1::LeaseUnitRequest lreq;
      lreq.set_worker_id(me->worker_id());
      lreq.set_wait_ms(50);
      lreq.set_max_units(3);
      auto lease = hub_->LeaseUnit(lreq);
      if (!lease.ok()) return failures.fetch_add(1), void();
      if (!lease->has_unit()) continue;
      std::vector<std::pair<WorkUnit, int64_t>> units = {
          {lease->unit(), lease->lease_id()}};
      for (const v1::LeasedUnit& m : lease->more())
        units.emplace_back(m.unit(), m.lease_id());
      for (const auto& [u, lease_id] : units) {
        std::unique_ptr<UnitRunner>& runner = runners[u.job_id()];
        if (!runner) runner = std::make_unique<UnitRunner>();
        v1::CompleteUnitRequest req;
        req.set_worker_id(me->worker_id());
        req.set_lease_id(lease_id);
        req.mutable_result()->set_job_id(u.job_id());
        req.mutable_result()->set_unit_id(u.unit_id());
        if (u.has_train()) {
          auto t = runner->RunTrain(u.train());
          if (!t.ok()) return failures.fetch_add(1), void();
          *req.mutable_result()->mutable_train() = *t;
        } else {
          v1::GetModelRequest m;
          m.set_job_id(u.job_id());
          m.set_version(u.eval().model_version());
          auto model = hub_->GetModel(m);
          if (!model.ok()) return failures.fetch_add(1), void();
          auto e = runner->RunEval(u.eval(), model->model());
          if (!e.ok()) return failures.fetch_add(1), void();
          *req.mutable_result()->mutable_eval() = *e;
        }
        auto done = hub_->CompleteUnit(req);
        if (!done.ok() || !done->accepted()) failures.fetch_add(1);
      }
    }
  };
  std::vector<std::thread> threads;
  threads.emplace_back(work, v1::ROLE_LEARNER);
  for (int i = 0; i < kEvaluators; ++i)
    threads.emplace_back(work, v1::ROLE_EVALUATOR);
  threads.emplace_back([&]() {
    int64_t seq = 0;
    while (!stop.load()) {
      (void)hub_->WaitForChange(jobs[0], &seq, absl::Milliseconds(20));
      (void)hub_->List();
      for (const std::string& j : jobs) (void)hub_->Progress(j);
    }
  });
  // Each job's changes, until it has ended (at most 120 s in all).
  const absl::Time deadline = absl::Now() + absl::Seconds(120);
  for (const std::string& j : jobs) {
    int64_t seq = 0;
    while (absl::Now() < deadline) {
      auto st = hub_->WaitForChange(j, &seq, deadline - absl::Now());
      if (!st.ok() || st->state() != v1::JOB_STATE_RUNNING) break;
    }
  }
  stop = true;
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(failures.load(), 0);
  for (int j = 0; j < kJobs; ++j) {
    ASSERT_EQ(Status(jobs[j]).state(), v1::JOB_STATE_SUCCEEDED)
        << jobs[j] << ": " << Status(jobs[j]).error();
    JobSpec spec = TinySpec();
    spec.set_seed(100 + j);
    ExpectSameAsInProcess(jobs[j], spec);
  }
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

// A job whose files cannot be written (its directory replaced by a plain
// file: every write fails with ENOTDIR, without root) stalls: no unit of it
// is leased while the other job runs to its end, its status names the file
// and the error; once its directory is back the retry goes through and it
// ends with the bytes of the job run in-process. The Hub runs on a fake
// clock that the test moves on 100 ms (one reaper period) at each step, so
// the stall is seen, and retried, after the same units on any machine.
class HubDurability : public HubNumerics {
 protected:
  FakeClock clock_;
};

TEST_F(HubDurability, AJobThatCannotPersistGetsNoUnitsUntilItCan) {
  options_.write_retry = RetryPolicy::Every(absl::Milliseconds(20));
  options_.clock = &clock_;
  Restart();
  const std::string a = Submit(), b = Submit();
  const std::string jobs = dir_ + "/data/jobs/";
  ASSERT_EQ(::rename((jobs + a).c_str(), (jobs + a + ".away").c_str()), 0);
  ASSERT_TRUE(WriteFileAtomic(jobs + a, "not a directory").ok());
  const std::string learner = Register(v1::ROLE_LEARNER, "fp");
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  // Runs every unit leased, then lets the writer try what they queued and
  // the reaper copy its stalls (and the retries fall due), until `done`.
  auto drive = [&](const std::function<bool()>& done, int* of_a) {
    for (int i = 0; i < 10000 && !done(); ++i) {
      for (const std::string& w : {learner, eval}) {
        v1::LeaseUnitResponse lease = Lease(w);
        if (!lease.has_unit()) continue;
        if (lease.unit().job_id() != a) {
          RunAndComplete(w, lease);
          continue;
        }
        ++*of_a;
        // Accepted, but its log record cannot be written: not acknowledged
        // (the record is retried with the job's other writes).
        std::unique_ptr<UnitRunner>& runner = runners_[a];
        if (!runner) runner = std::make_unique<UnitRunner>();
        auto r = testing::RunAndComplete(*hub_, *runner, w, lease);
        if (!r.ok()) {
          EXPECT_EQ(r.status().code(), absl::StatusCode::kUnavailable)
              << r.status();
          EXPECT_THAT(std::string(r.status().message()),
                      HasSubstr("accepted but not durable"));
        }
      }
      (void)hub_->WaitForWrites();  // DataLoss while `a` is stalled
      if (!clock_.Advance(absl::Milliseconds(100))) return false;
    }
    return done();
  };
  int of_a = 0;
  ASSERT_TRUE(drive([&] { return Status(a).has_persist_stall(); }, &of_a));
  const v1::JobStatus st = Status(a);
  EXPECT_EQ(st.state(), v1::JOB_STATE_RUNNING);
  EXPECT_THAT(st.persist_stall().file(), HasSubstr("/jobs/" + a + "/"));
  EXPECT_THAT(st.persist_stall().error(), HasSubstr("Not a directory"));
  EXPECT_EQ(st.persist_stall().since_unix(),
            absl::ToUnixSeconds(clock_.Now() - absl::Milliseconds(100)));
  EXPECT_EQ(st.units_leased(), 0);
  of_a = 0;
  ASSERT_TRUE(
      drive([&] { return Status(b).state() != v1::JOB_STATE_RUNNING; }, &of_a));
  EXPECT_EQ(Status(b).state(), v1::JOB_STATE_SUCCEEDED);
  EXPECT_EQ(of_a, 0) << "units of the stalled job were leased";
  EXPECT_TRUE(Status(a).has_persist_stall());
  EXPECT_GE(Status(a).persist_stall().attempts(), 2);

  ASSERT_EQ(::unlink((jobs + a).c_str()), 0);
  ASSERT_EQ(::rename((jobs + a + ".away").c_str(), (jobs + a).c_str()), 0);
  ASSERT_TRUE(
      drive([&] { return Status(a).state() != v1::JOB_STATE_RUNNING; }, &of_a));
  ASSERT_EQ(Status(a).state(), v1::JOB_STATE_SUCCEEDED) << Status(a).error();
  EXPECT_FALSE(Status(a).has_persist_stall());
  EXPECT_GT(of_a, 0);
  auto reference = RunJob(TinySpec(), 1, nullptr);
  ASSERT_TRUE(reference.ok()) << reference.status();
  ASSERT_TRUE(WriteResults(**reference, dir_ + "/reference").ok());
  for (const std::string& job : {a, b}) {
    auto results = hub_->FetchResults(job);
    ASSERT_TRUE(results.ok()) << results.status();
    for (const v1::ResultFile& f : results->files()) {
      if (f.name() != "model.pb" && f.name() != "hardest.csv") continue;
      EXPECT_EQ(f.content(), *ReadFile(dir_ + "/reference/" + f.name()))
          << job << " " << f.name();
    }
  }
}

// The result log through the Hub (server/result_log.h): with checkpoints
// far apart, a restart replays the results accepted after the last one
// through the restored coordinator (a completion of one of them is then a
// duplicate) and the job ends with the bytes of the job run in-process; a
// corrupt record in the middle of the log fails the job's restore naming
// the file and the offset; the cadence options are checked.
class HubResultLog : public HubNumerics {
 protected:
  void SetUp() override {
    options_.checkpoint_every = absl::Hours(1);
    options_.checkpoint_every_units = 1000000;
    HubNumerics::SetUp();
  }
  // Leases and completes units (learner and evaluator in turn) until
  // `units` results were accepted or the job ended; returns the leases.
  std::vector<v1::LeaseUnitResponse> Run(const std::string& job, int units) {
    const std::string learner = Register(v1::ROLE_LEARNER, "fp");
    const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
    std::vector<v1::LeaseUnitResponse> done;
    for (int i = 0; i < 10000 && static_cast<int>(done.size()) < units &&
                    Status(job).state() == v1::JOB_STATE_RUNNING;
         ++i) {
      for (const std::string& w : {learner, eval}) {
        v1::LeaseUnitResponse lease = Lease(w);
        if (!lease.has_unit()) continue;
        RunAndComplete(w, lease);
        done.push_back(lease);
        if (static_cast<int>(done.size()) == units) break;
      }
    }
    return done;
  }
  std::string JobDir(const std::string& job) {
    return dir_ + "/data/jobs/" + job;
  }
  int64_t CheckpointLogSeq(const std::string& job) {
    JobCheckpoint cp;
    EXPECT_TRUE(ReadSealedProto(JobDir(job) + "/checkpoint.pb", &cp).ok());
    return cp.log_seq();
  }
};

TEST_F(HubResultLog,
       ARestartBetweenCheckpointsReplaysTheLogAndEndsAsInProcess) {
  const std::string job = Submit();
  const std::vector<v1::LeaseUnitResponse> before = Run(job, 7);
  ASSERT_EQ(before.size(), 7u);
  // Several phases in: the checkpoint is still the first one, the results
  // are in the log.
  EXPECT_EQ(CheckpointLogSeq(job), 0);
  auto log = ReadResultLog(JobDir(job));
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->size(), 7u);
  for (size_t i = 0; i < log->size(); ++i) {
    EXPECT_EQ((*log)[i].seq, static_cast<int64_t>(i) + 1);
    EXPECT_EQ((*log)[i].result.unit_id(), before[i].unit().unit_id());
  }
  // A training result's record leaves its learner state out and names the
  // learner file, written before it (the checkpoint does not write it again).
  int trained = 0;
  for (const LoggedResult& r : *log) {
    if (!r.result.has_train()) {
      EXPECT_EQ(r.learner_version, 0);
      continue;
    }
    ++trained;
    EXPECT_FALSE(r.result.train().has_learner());
    ASSERT_GT(r.learner_version, 0);
    LearnerState state;
    EXPECT_TRUE(ReadSealedProto(absl::StrCat(JobDir(job), "/learner-",
                                             r.learner_version, ".pb"),
                                &state)
                    .ok());
    EXPECT_GT(state.ByteSizeLong(), 1000u);
  }
  EXPECT_GT(trained, 0);
  Restart();
  EXPECT_EQ(Status(job).state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(Status(job).restarts(), 1);
  // Replayed, not issued again: a worker of the old run handing one in is
  // told it is a duplicate.
  const std::string old = Register(v1::ROLE_EVALUATOR, "fp");
  UnitRunner runner;
  auto again = testing::RunAndComplete(*hub_, runner, old, before.back());
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(again->accepted());
  Run(job, 1 << 20);
  ASSERT_EQ(Status(job).state(), v1::JOB_STATE_SUCCEEDED)
      << Status(job).error();
  ExpectSameAsInProcess(job, TinySpec());
  // The job's end checkpoints every result; the segments before it are
  // removed.
  EXPECT_GT(CheckpointLogSeq(job), 7);
  EXPECT_THAT(ResultLogSegments(JobDir(job)), IsEmpty());
}

TEST_F(HubResultLog,
       ACorruptRecordInTheMiddleFailsTheRestoreNamingFileAndOffset) {
  const std::string job = Submit();
  ASSERT_EQ(Run(job, 4).size(), 4u);
  hub_.reset();  // drains the writer
  const std::vector<std::string> segments = ResultLogSegments(JobDir(job));
  ASSERT_THAT(segments, ElementsAre(ResultLogName(1)));
  const std::string path = JobDir(job) + "/" + segments[0];
  std::string data = *ReadFile(path);
  data[20] ^= 0x10;  // in the first record
  ASSERT_TRUE(WriteFileAtomic(path, data).ok());
  StartHub();
  const v1::JobStatus st = Status(job);
  EXPECT_EQ(st.state(), v1::JOB_STATE_FAILED);
  EXPECT_THAT(st.error(), HasSubstr("cannot resume"));
  EXPECT_THAT(st.error(),
              HasSubstr(absl::StrCat("'", path, "' is damaged at byte 0")));
}

TEST_F(HubResultLog, AMissingLearnerFileOfALoggedTrainingFailsTheRestore) {
  const std::string job = Submit();
  ASSERT_EQ(Run(job, 7).size(), 7u);
  hub_.reset();  // drains the writer
  auto log = ReadResultLog(JobDir(job));
  ASSERT_TRUE(log.ok()) << log.status();
  int64_t version = 0;
  for (const LoggedResult& r : *log)
    if (r.learner_version > 0) version = r.learner_version;
  ASSERT_GT(version, 0) << "no training result among the first 7";
  const std::string file =
      absl::StrCat(JobDir(job), "/learner-", version, ".pb");
  ASSERT_EQ(::unlink(file.c_str()), 0);
  StartHub();
  const v1::JobStatus st = Status(job);
  EXPECT_EQ(st.state(), v1::JOB_STATE_FAILED);
  EXPECT_THAT(st.error(), HasSubstr("cannot resume"));
  EXPECT_THAT(st.error(),
              HasSubstr(absl::StrCat("names learner version ", version,
                                     ", which cannot be read")));
  EXPECT_THAT(st.error(), HasSubstr(file));
}

TEST(HubOptionsTest, CheckpointCadenceIsCheckedNamingTheFlagAndTheRange) {
  HubOptions o;
  o.data_dir = "unused";
  EXPECT_TRUE(ValidateHubOptions(o).ok());
  o.checkpoint_every = absl::Seconds(-1);
  EXPECT_EQ(
      ValidateHubOptions(o).message(),
      "checkpoint_every (--checkpoint-seconds) is -1 s: must be 0..86400");
  o.checkpoint_every = absl::Seconds(86401);
  EXPECT_THAT(std::string(ValidateHubOptions(o).message()),
              HasSubstr("must be 0..86400"));
  o.checkpoint_every = absl::ZeroDuration();
  o.checkpoint_every_units = -5;
  EXPECT_EQ(ValidateHubOptions(o).message(),
            "checkpoint_every_units (--checkpoint-units) is -5: must be "
            "0..100000000");
  Hub hub(o);
  EXPECT_EQ(hub.Start().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

// LeaseUnit's long poll without a waiting thread (Hub::StartLease, what the
// callback service calls): StartLease returns at once, and the answer comes
// from the Hub's poller when work is queued, when the wait runs out on the
// Hub's clock, at shutdown, or (CANCELLED) when the call goes away; exactly
// once. A training unit's answer lends the job's learner state.
class HubLongPoll : public HubNumerics {
 protected:
  void UseFakeClock() {
    options_.clock = &clock_;
    Restart();
  }
  // Starts a long poll of `worker` waiting up to `wait_ms`.
  int64_t Start(const std::string& worker, int wait_ms) {
    v1::LeaseUnitRequest req;
    req.set_worker_id(worker);
    req.set_wait_ms(wait_ms);
    return hub_->StartLease(req, &answer_, [this](absl::Status s) {
      status_ = std::move(s);
      ++answers_;
      answered_.Notify();
    });
  }
  bool Answered() {
    return answered_.WaitForNotificationWithTimeout(absl::Seconds(60));
  }

  FakeClock clock_;
  LeaseAnswer answer_;
  absl::Notification answered_;
  absl::Status status_ = absl::UnknownError("not answered");
  std::atomic<int> answers_{0};
};

TEST_F(HubLongPoll, AWaitingPollIsAnsweredWhenWorkIsQueued) {
  UseFakeClock();
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  const int64_t ticket = Start(eval, 10000);
  // Nothing to lease: StartLease returned without waiting, the poll waits.
  EXPECT_NE(ticket, 0);
  absl::SleepFor(absl::Milliseconds(20));
  EXPECT_FALSE(answered_.HasBeenNotified());
  const std::string job = Submit();  // queues its test set's units
  ASSERT_TRUE(Answered());
  ASSERT_TRUE(status_.ok()) << status_;
  EXPECT_EQ(answer_.response().unit().job_id(), job);
  EXPECT_TRUE(answer_.response().unit().has_eval());
  EXPECT_GT(answer_.response().lease_id(), 0);
  EXPECT_EQ(answers_.load(), 1);
}

// Three idle evaluators of one kind and a job whose test set is two units:
// two polls get a unit each, the third waits on (the poller passes once for
// the kind, not once per poll) and ends empty when its wait runs out.
TEST_F(HubLongPoll, IdlePollsOfOneKindShareAPassAndEachIsAnsweredOnce) {
  UseFakeClock();
  struct Poll {
    LeaseAnswer answer;
    absl::Notification answered;
    absl::Status status = absl::UnknownError("not answered");
    std::atomic<int> answers{0};
  };
  Poll polls[3];
  for (Poll& p : polls) {
    v1::LeaseUnitRequest req;
    req.set_worker_id(Register(v1::ROLE_EVALUATOR, "fp"));
    req.set_wait_ms(1000);
    ASSERT_NE(hub_->StartLease(req, &p.answer,
                               [&p](absl::Status s) {
                                 p.status = std::move(s);
                                 ++p.answers;
                                 p.answered.Notify();
                               }),
              0);
  }
  const std::string job = Submit();  // 4 test scenarios in units of 2
  int with_unit = 0;
  for (Poll& p : polls) {
    if (!p.answered.WaitForNotificationWithTimeout(absl::Seconds(1))) continue;
    ASSERT_TRUE(p.status.ok()) << p.status;
    ASSERT_TRUE(p.answer.response().has_unit());
    EXPECT_EQ(p.answer.response().unit().job_id(), job);
    ++with_unit;
  }
  EXPECT_EQ(with_unit, 2);
  ASSERT_TRUE(clock_.Advance(absl::Milliseconds(1000)));
  for (Poll& p : polls) {
    ASSERT_TRUE(p.answered.WaitForNotificationWithTimeout(absl::Seconds(60)));
    EXPECT_EQ(p.answers.load(), 1);
  }
}

TEST_F(HubLongPoll, AWaitingPollEndsEmptyWhenItsWaitRunsOut) {
  UseFakeClock();
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  ASSERT_NE(Start(eval, 1000), 0);
  ASSERT_TRUE(clock_.Advance(absl::Milliseconds(999)));
  absl::SleepFor(absl::Milliseconds(20));
  EXPECT_FALSE(answered_.HasBeenNotified())
      << "answered before its wait ran out";
  ASSERT_TRUE(clock_.Advance(absl::Milliseconds(1)));
  ASSERT_TRUE(Answered());
  ASSERT_TRUE(status_.ok()) << status_;
  EXPECT_FALSE(answer_.response().has_unit());
  EXPECT_EQ(answers_.load(), 1);
}

// A worker refused by a job's numerics is told why at once, on the fake
// clock (not at the end of its 10 s wait); once told, its next poll waits.
TEST_F(HubLongPoll, ANewRefusalIsAnsweredAtOnceAndThenThePollWaits) {
  UseFakeClock();
  const std::string job = Submit();
  Register(v1::ROLE_LEARNER, "fp-a");  // no connected learner has fp-b
  const std::string rogue = Register(v1::ROLE_EVALUATOR, "fp-b");
  EXPECT_EQ(Start(rogue, 10000), 0) << "waited although refused";
  ASSERT_TRUE(Answered());
  ASSERT_TRUE(status_.ok()) << status_;
  EXPECT_FALSE(answer_.response().has_unit());
  ASSERT_EQ(answer_.response().refusals_size(), 1);
  EXPECT_THAT(answer_.response().refusals(0), HasSubstr(job));

  LeaseAnswer again;
  absl::Notification answered;
  v1::LeaseUnitRequest req;
  req.set_worker_id(rogue);
  req.set_wait_ms(10000);
  EXPECT_NE(
      hub_->StartLease(req, &again, [&](absl::Status) { answered.Notify(); }),
      0);
  absl::SleepFor(absl::Milliseconds(20));
  EXPECT_FALSE(answered.HasBeenNotified()) << "a refusal it knows, at once";
  ASSERT_TRUE(clock_.Advance(absl::Milliseconds(10000)));
  ASSERT_TRUE(answered.WaitForNotificationWithTimeout(absl::Seconds(60)));
  EXPECT_EQ(again.response().refusals_size(), 1);
}

TEST_F(HubLongPoll, ACancelledPollIsAnsweredOnceWithCancelled) {
  UseFakeClock();
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  const int64_t ticket = Start(eval, 10000);
  ASSERT_NE(ticket, 0);
  hub_->CancelLease(ticket);
  ASSERT_TRUE(answered_.HasBeenNotified());
  EXPECT_EQ(status_.code(), absl::StatusCode::kCancelled) << status_;
  hub_->CancelLease(ticket);  // answered already: nothing
  (void)Submit();             // work for nobody: the poll is gone
  absl::SleepFor(absl::Milliseconds(20));
  EXPECT_EQ(answers_.load(), 1);
}

TEST_F(HubLongPoll, ShutdownAnswersAWaitingPoll) {
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  ASSERT_NE(Start(eval, 30000), 0);
  hub_->Shutdown();
  ASSERT_TRUE(Answered());
  EXPECT_TRUE(status_.ok()) << status_;
  EXPECT_FALSE(answer_.response().has_unit());
}

TEST_F(HubLongPoll, ABadRequestIsAnsweredAtOnce) {
  EXPECT_EQ(Start("nobody", 1000), 0);
  ASSERT_TRUE(answered_.HasBeenNotified());
  EXPECT_EQ(status_.code(), absl::StatusCode::kNotFound) << status_;
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  LeaseAnswer answer;
  v1::LeaseUnitRequest req;
  req.set_worker_id(eval);
  req.set_wait_ms(-1);
  EXPECT_EQ(hub_->Lease(req, &answer).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(HubLongPoll, ATrainingUnitLendsTheJobsLearnerState) {
  (void)Submit();
  const std::string learner = Register(v1::ROLE_LEARNER, "fp");
  const std::string eval = Register(v1::ROLE_EVALUATOR, "fp");
  v1::LeaseUnitRequest req;
  req.set_worker_id(learner);
  req.set_wait_ms(0);
  LeaseAnswer lent;
  // The test set first, until the training unit is queued.
  for (int i = 0; i < 100; ++i) {
    ASSERT_TRUE(hub_->Lease(req, &lent).ok());
    if (lent.response().has_unit()) break;
    lent.Clear();
    const v1::LeaseUnitResponse e = Lease(eval);
    ASSERT_TRUE(e.has_unit());
    RunAndComplete(eval, e);
  }
  ASSERT_TRUE(lent.response().unit().has_train());
  EXPECT_TRUE(lent.lends());
  // What is sent is what a copy of the whole unit would send.
  const v1::LeaseUnitResponse copy = lent.Copy();
  EXPECT_GT(copy.unit().train().learner().online_size(), 0);
  EXPECT_EQ(lent.response().SerializeAsString(), copy.SerializeAsString());
  // The job moves on to the trained state; the lent one lives on while the
  // answer (a response being sent) holds it.
  RunAndComplete(learner, copy);
  EXPECT_EQ(lent.response().unit().train().learner().SerializeAsString(),
            copy.unit().train().learner().SerializeAsString());
}

}  // namespace
}  // namespace scoe
