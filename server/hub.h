// The state of scoe-server: every job (its Coordinator, its work queue and
// outstanding units, its model), routed between the parts that own the rest:
// the data directory (JobStore, job_store.h), the workers and their leases
// (LeaseTable, lease_table.h) and the sweeps with their queue of jobs waiting
// to start (SweepScheduler, sweep_scheduler.h). The gRPC services
// (services.h) are thin wrappers that check the token and convert statuses.
// The definition is in three files: hub.cc (startup, threads, job
// lifecycle), hub_workers.cc (WorkerService), hub_jobs.cc (JobService).
//
// Threading: every public method may be called from any thread. Each job
// (Job, job.h) is behind its own mutex, Job::mu, so that jobs do not wait on
// each other: a completion, a lease or a checkpoint of one job never holds a
// lock another job needs. mu_ guards only the job map, the submission order
// and the id counters, and is held only to find a job or to add one (and, for
// the rare sweep submissions and the starter's choice, while they look at
// every job). A checkpoint is taken under its job's lock alone and never
// copies the learner state (the store's writer serialises the shared one);
// a job's end writes its results directory with the job's lock released
// (EndJob). Learner states and models are held once, immutable, and lent to
// the responses that send them (LeaseAnswer). Lock order: mu_
// before any Job::mu (one at a time) before work_mu_ and the mutex of any
// part; nothing holding a Job::mu takes mu_; a part never calls into the Hub
// with its own mutex held. A lease pass looks at the jobs round-robin, one
// job lock at a time (a job whose lock is busy last); LeaseUnit waits for new
// work on work_cv_ (work_mu_, with a counter bumped whenever a unit enters
// some queue, so that no wakeup is lost between its pass and its wait), and
// StartLease's waiting polls are passed again by the poller thread when the
// counter moves; WaitForChange waits on the job's own Job::changed.
// Threads: the reaper (ReapLoop: every 100 ms, expires leases into their
// jobs' queues and updates the server metrics; it stays here, not in the
// lease table, because it works on the jobs' queues), the poller
// (PollLoop), the store's writer, and the scheduler's starter (which calls
// StartNext). Shutdown wakes them all; the destructor joins the threads
// (reaper, poller, starter, then writer, so that the writer drains the
// starter's last writes).
//
// Time: the Hub and its parts read the time and wait only on
// HubOptions.clock (common/base/clock.h): the reaper's and the starter's
// periods, lease deadlines, write retries, long polls and wall seconds.
// Tests pass a FakeClock and move it on themselves.
//
// Sweep jobs are named by a hash of their resolved spec
// (common/experiment/sweep.h), other jobs "j1", "j2", ...; a sweep job waits in
// state QUEUED until fewer jobs run than learners are connected
// (SweepScheduler::NextToStart).
#ifndef SCOE_SERVER_HUB_H_
#define SCOE_SERVER_HUB_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/base/clock.h"
#include "common/base/retry_policy.h"
#include "proto/scoe_service.pb.h"
#include "proto/sweep.pb.h"
#include "server/job.h"
#include "server/job_store.h"
#include "server/lease_answer.h"
#include "server/lease_table.h"
#include "server/metrics.h"
#include "server/sweep_scheduler.h"

namespace scoe {

struct HubOptions {
  // Where jobs are persisted. Required.
  std::string data_dir;
  // How long a lease lasts without ExtendLease. Default 30 s.
  absl::Duration lease = absl::Seconds(30);
  // When a failed write of the data directory (disk full, I/O error) is
  // tried again. Default every 1 s.
  RetryPolicy write_retry;
  // How often a running job's whole state is checkpointed: at the first
  // phase boundary once `checkpoint_every` has passed or
  // `checkpoint_every_units` results were logged since its last checkpoint,
  // and always at the job's end. Between checkpoints every accepted result
  // is in the job's result log (server/result_log.h), which a restart
  // replays. 0 (either): at every phase boundary. Defaults 10 s, 2,000
  // units; ValidateHubOptions checks the ranges.
  absl::Duration checkpoint_every = absl::Seconds(10);
  int64_t checkpoint_every_units = 2000;
  // What every part measures time on (leases, retries, the reaper's and the
  // starter's periods, waits); not owned, outlives the Hub. Null: the system
  // clock (Clock::Real()). Tests pass a FakeClock.
  Clock* clock = nullptr;
};

// InvalidArgument naming the field (and the server flag) and its range:
// checkpoint_every 0..86400 s (--checkpoint-seconds), checkpoint_every_units
// 0..100,000,000 (--checkpoint-units).
absl::Status ValidateHubOptions(const HubOptions& options);

class Hub final {
 public:
  explicit Hub(HubOptions options);
  ~Hub();
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  // Loads the data directory (resuming every unfinished job) and starts the
  // lease reaper.
  absl::Status Start();
  // Wakes every waiting LeaseUnit / Watch and stops the reaper.
  void Shutdown();

  // WorkerService.
  absl::StatusOr<v1::RegisterResponse> Register(const v1::RegisterRequest& req,
                                                const std::string& peer);
  // Long-polls up to req.wait_ms; the answer owns its bytes (a training
  // unit's learner state is copied into it).
  absl::StatusOr<v1::LeaseUnitResponse> LeaseUnit(
      const v1::LeaseUnitRequest& req);
  // The same into `answer`, whose training unit borrows the job's learner
  // state (LeaseAnswer): nothing copied.
  absl::Status Lease(const v1::LeaseUnitRequest& req, LeaseAnswer* answer);
  // LeaseUnit without a thread of the caller's waiting: `done` runs exactly
  // once, with OK and `answer` filled (units, or none when req.wait_ms ran
  // out or the Hub shut down) or with the request's error; from this thread
  // before StartLease returns when there is nothing to wait for, else later
  // from the Hub's poller thread (one thread for every waiting long poll).
  // `answer` must stay valid, and untouched, until `done` runs. Returns a
  // ticket for CancelLease.
  using LeaseDone = std::function<void(absl::Status)>;
  int64_t StartLease(const v1::LeaseUnitRequest& req, LeaseAnswer* answer,
                     LeaseDone done);
  // The call of a waiting StartLease went away: its `done` runs now, with
  // CANCELLED, unless it has already run or is running.
  void CancelLease(int64_t ticket);
  absl::StatusOr<v1::ExtendLeaseResponse> ExtendLease(
      const v1::ExtendLeaseRequest& req);
  absl::StatusOr<v1::CompleteUnitResponse> CompleteUnit(
      const v1::CompleteUnitRequest& req);
  // The same; an accepted training result's learner state is moved out of
  // `req` into the job instead of copied.
  absl::StatusOr<v1::CompleteUnitResponse> CompleteUnit(
      v1::CompleteUnitRequest&& req);
  // CompleteUnit without waiting: an accepted result is answered once its
  // record of the job's result log is durable (`done` then runs on the
  // store's writer thread, with no lock held; UNAVAILABLE if the append
  // fails, the result staying accepted and its write retried); anything
  // else is answered from this thread before it returns. The learner state
  // of an accepted training result is moved out of `req`.
  using CompleteDone =
      std::function<void(absl::StatusOr<v1::CompleteUnitResponse>)>;
  void StartComplete(v1::CompleteUnitRequest&& req, CompleteDone done);
  absl::StatusOr<v1::GetModelResponse> GetModel(const v1::GetModelRequest& req);
  // GetModel's model itself, shared (never copied): FAILED_PRECONDITION if
  // req.version() is not the job's current one.
  absl::StatusOr<std::shared_ptr<const Model>> ModelAt(
      const v1::GetModelRequest& req);

  // JobService.
  absl::StatusOr<v1::SubmitResponse> Submit(const v1::SubmitRequest& req);
  absl::StatusOr<v1::JobStatus> Get(const std::string& job_id);
  // Waits until the job has moved past `*seq` (or `timeout`), then returns
  // its status and stores the new sequence number in `*seq`.
  absl::StatusOr<v1::JobStatus> WaitForChange(const std::string& job_id,
                                              int64_t* seq,
                                              absl::Duration timeout);
  v1::ListResponse List();
  absl::StatusOr<v1::JobStatus> Cancel(const std::string& job_id);
  absl::StatusOr<v1::FetchResultsResponse> FetchResults(
      const std::string& job_id);
  absl::StatusOr<v1::SubmitSweepResponse> SubmitSweep(
      const v1::SubmitSweepRequest& req);
  absl::StatusOr<v1::SweepStatus> GetSweep(const std::string& sweep_id);
  v1::ListSweepsResponse ListSweeps();

  // Read-only views for the Lab (server/lab/).
  // A JobCheckpoint holding only the job's spec (resolved: its layout is
  // filled in), curve, hardest, rounds and population: live from the
  // coordinator (copied with the job's lock held) while the job runs; from its
  // last checkpoint on disk once it has finished (read without the lock, after
  // the store's writer has written what was queued until then, the final
  // checkpoint included: a finished job's files no longer change);
  // only the spec (for a sweep job) while it is queued or when it ended
  // before its first checkpoint. NOT_FOUND for an unknown job.
  // Also the model version, episodes, GA fitness, the curriculum's buffer
  // and the latest certification (last_certify) when there is one.
  absl::StatusOr<JobCheckpoint> Progress(const std::string& job_id);
  // The job's current model (shared, never copied under the lock): the live
  // one while it runs or since it finished in this server run; for a job that
  // succeeded in an earlier run, its results directory's model.pb.
  // FAILED_PRECONDITION for a job with no model (queued, or ended without
  // results), NOT_FOUND for an unknown job.
  absl::StatusOr<std::shared_ptr<const Model>> CurrentModel(
      const std::string& job_id);
  // Every registered worker; takes only the lease table's lock.
  std::vector<LeaseTable::WorkerView> Workers();

  // Waits until every write queued so far is on disk (OK) or one of them
  // has failed and is stalled (DataLoss naming the file; it is still
  // retried). What a test waits for before it lets the reaper copy the
  // store's stalls into the jobs.
  absl::Status WaitForWrites();

  // The Prometheus metrics (metrics.h), for an exposer to serve.
  std::shared_ptr<prometheus::Registry> metrics_registry() const {
    return metrics_.registry();
  }

 private:
  Job* FindJob(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<Job*> FindJobOrError(const std::string& id)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // FindJobOrError with mu_ taken and released: the job is then locked by
  // the caller (jobs are never removed, so the pointer stays valid).
  absl::StatusOr<Job*> LookUp(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  // Every job, in submission order (a copy of jobs_in_order_).
  std::vector<Job*> JobsInOrder() ABSL_LOCKS_EXCLUDED(mu_);
  absl::Status LoadJob(const std::string& id)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Moves new units from the coordinator into the queue, checkpoints at a
  // phase boundary when one is due (HubOptions.checkpoint_every), finishes
  // the job when it is done.
  void Pump(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // Pump's first step: the coordinator's new units into the job's queue.
  void Issue(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // A restored job's result log after its checkpoint, through its
  // coordinator (the units each record completes are issued and completed
  // as they were); the next result's seq. An error names the file and the
  // offset of the record that cannot be read or replayed.
  absl::Status ReplayLog(Job& job, int64_t log_seq)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // The end of a done job: its results directory, written with job.mu
  // released (it is held again on return; the job may have changed
  // meanwhile), then Finish. At most one thread at a time; a failed write
  // leaves the job done and results_pending for the reaper's retry.
  void EndJob(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  void SaveCheckpoint(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // The meta, with the wall time of the current run added while it runs.
  void SaveMeta(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  void Finish(Job& job, v1::JobState state, const std::string& error)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  void DropWork(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // Bumps the job's sequence number (waking Watch) and brings its metrics up
  // to date.
  void Touch(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  // A unit entered some queue: wakes the waiting LeaseUnit calls.
  void NotifyWork() ABSL_LOCKS_EXCLUDED(work_mu_);
  // A checked LeaseUnit request with what its passes need.
  struct LeaseRequest {
    v1::LeaseUnitRequest req;
    LeaseTable::WorkerInfo me;
    int max_units = 1;
    absl::Time arrived, give_up;
  };
  // INVALID_ARGUMENT for bad sizes, NOT_FOUND for an unknown worker.
  absl::StatusOr<LeaseRequest> CheckLease(const v1::LeaseUnitRequest& req);
  // One pass over the running jobs, round-robin, one job lock at a time:
  // true once units are leased into `answer`; else false, with one line per
  // job whose numerics refused the worker in `refusals`, and `*news` set
  // (when given) if one of them is new to the worker: a long poll answers
  // it at once rather than at the end of its wait.
  bool LeasePass(const LeaseRequest& r, LeaseAnswer* answer,
                 std::vector<std::string>* refusals, bool* news = nullptr)
      ABSL_LOCKS_EXCLUDED(mu_);
  // The answer without a unit: the refusals of the last pass.
  void AnswerEmpty(const LeaseRequest& r,
                   const std::vector<std::string>& refusals,
                   LeaseAnswer* answer);
  // Leases queued units of `job` that `role` serves to the worker, as many
  // as `max_units` and the request's max_scenarios allow, into `answer`;
  // returns how many.
  int LeaseFrom(Job& job, const std::string& worker_id, v1::Role role,
                int max_units, const v1::LeaseUnitRequest& req,
                LeaseAnswer* answer) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  v1::SweepStatus SweepStatusOf(const SweepRecord& sweep) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // CompleteUnit's body; `taking` (null, or req's result) may be moved from.
  void CompleteUnitImpl(const v1::CompleteUnitRequest& req, UnitResult* taking,
                        CompleteDone done);
  // The poller thread's loop (StartLease); returns at shutdown once every
  // waiter is answered.
  void PollLoop();
  // The starter's step (SweepScheduler::StartThread): starts the queued job
  // NextToStart names, creating its coordinator (which solves the test set)
  // outside every lock. False if there was none to start.
  bool StartNext();
  // A failed or cancelled sweep job, queued to run again from the start.
  void Requeue(Job& job, const JobSpec& spec)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
  void ReapLoop();
  // Puts the units of expired leases back at the front of their queues.
  void ExpireLeases(absl::Time now) ABSL_LOCKS_EXCLUDED(mu_);
  // Copies the store's stalls into the jobs (waking LeaseUnit when one
  // clears) and tries a pending results directory again; from the reaper,
  // every 100 ms.
  void SyncStalls(absl::Time now) ABSL_LOCKS_EXCLUDED(mu_);
  // scoe_jobs{state}, scoe_connected_workers{role} and every job's queue
  // gauges; from the reaper, every 100 ms.
  void UpdateServerMetrics() ABSL_LOCKS_EXCLUDED(mu_);

  const HubOptions options_;
  Clock* const clock_;
  // The parts, each behind its own mutex (taken after mu_ and Job::mu,
  // never before).
  JobStore store_;
  LeaseTable leases_;
  SweepScheduler scheduler_;
  ServerMetrics metrics_;

  std::atomic<bool> shutdown_{false};
  absl::Mutex mu_;
  std::map<std::string, std::unique_ptr<Job>> jobs_ ABSL_GUARDED_BY(mu_);
  // Submission order (JobMeta.order), as ids and as the jobs themselves.
  std::vector<std::string> job_order_ ABSL_GUARDED_BY(mu_);
  std::vector<Job*> jobs_in_order_ ABSL_GUARDED_BY(mu_);
  int64_t next_order_ ABSL_GUARDED_BY(mu_) = 1;
  int64_t next_job_ ABSL_GUARDED_BY(mu_) = 1;
  // Where LeaseUnit's pass over the jobs starts.
  std::atomic<size_t> round_robin_{0};

  absl::Mutex work_mu_;
  absl::CondVar work_cv_;  // a unit entered some queue (work_epoch_ moved)
  absl::CondVar reap_cv_;  // shutdown, for the reaper
  int64_t work_epoch_ ABSL_GUARDED_BY(work_mu_) = 0;
  // Long polls of StartLease waiting for work, by ticket.
  struct Waiter {
    int64_t ticket;
    LeaseRequest r;
    LeaseAnswer* answer;
    LeaseDone done;
    int64_t epoch;  // work_epoch_ read before its last pass
  };
  std::map<int64_t, Waiter> waiters_ ABSL_GUARDED_BY(work_mu_);
  int64_t next_ticket_ ABSL_GUARDED_BY(work_mu_) = 1;
  bool poller_running_ ABSL_GUARDED_BY(work_mu_) = false;
  std::thread reaper_;
  // Runs PollLoop: passes for the waiters whose epoch moved, answers those
  // whose wait ran out.
  std::thread poller_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_HUB_H_
