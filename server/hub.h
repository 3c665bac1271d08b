// The state of scoe-server: every job (its Coordinator, its work queue and
// outstanding units), the leases, the model store, the registered workers and
// the data directory. One `final` class with all shared state behind one
// mutex; the gRPC services (services.h) are thin wrappers that check the
// token and convert statuses. Thread-safe.
//
// Data directory layout:
//   jobs/<job id>/meta.pb          JobMeta: state, error, submission time,
//                                  wall seconds, the numerics fingerprint
//                                  the job is pinned to (and the spec of a
//                                  sweep job)
//   jobs/<job id>/checkpoint.pb    JobCheckpoint at the last phase boundary,
//                                  learner removed
//   jobs/<job id>/learner-<v>.pb   the LearnerState of model version v
//                                  (written only when the version changes;
//                                  the checkpoint names v)
//   jobs/<job id>/results/         WriteResults output once the job has
//                                  succeeded
//   sweeps/<sweep id>.pb           SweepRecord: the sweep file, its axes and
//                                  its jobs' ids
// Sweep jobs are named by a hash of their resolved spec
// (common/experiment/sweep.h), other jobs "j1", "j2", ...; a sweep job waits in
// state QUEUED until fewer jobs run than learners are connected (StartLoop).
#ifndef SCOE_SERVER_HUB_H_
#define SCOE_SERVER_HUB_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/evolution/coordinator.h"
#include "proto/scoe_service.pb.h"
#include "proto/sweep.pb.h"
#include "server/metrics.h"

namespace scoe {

struct HubOptions {
  // Where jobs are persisted. Required.
  std::string data_dir;
  // How long a lease lasts without ExtendLease. Default 30 s.
  absl::Duration lease = absl::Seconds(30);
};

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
  absl::StatusOr<v1::LeaseUnitResponse> LeaseUnit(
      const v1::LeaseUnitRequest& req);
  absl::StatusOr<v1::ExtendLeaseResponse> ExtendLease(
      const v1::ExtendLeaseRequest& req);
  absl::StatusOr<v1::CompleteUnitResponse> CompleteUnit(
      const v1::CompleteUnitRequest& req);
  absl::StatusOr<v1::GetModelResponse> GetModel(const v1::GetModelRequest& req);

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

  // The Prometheus metrics (metrics.h), for an exposer to serve.
  std::shared_ptr<prometheus::Registry> metrics_registry() const {
    return metrics_.registry();
  }

 private:
  struct Outstanding {
    WorkUnit unit;
    int64_t lease_id = 0;  // 0: in the queue
  };
  struct Job {
    std::string id;
    std::string dir;
    v1::JobMeta meta;
    // Null while queued and once finished.
    std::unique_ptr<Coordinator> coord;
    // A queued job whose coordinator StartLoop is creating.
    bool starting = false;
    // The job ran in this server process: its live counters (completed,
    // duplicates, expired) are the ones to report.
    bool ran_here = false;
    std::deque<int64_t> queue;            // unit ids waiting for a worker
    std::map<int64_t, Outstanding> out;   // taken from coord, not yet completed
    absl::flat_hash_set<int64_t> issued;  // every unit id seen in this run
    int64_t boundary_saved = -1;
    int64_t learner_saved = -1;
    int64_t seq = 0;  // bumped on every change, for Watch
    absl::Time run_start;
    int64_t completed = 0, duplicates = 0, expired = 0, leased = 0;
    std::shared_ptr<const Model> model;  // the current model version
    ServerMetrics::JobSeries metrics;
    // Progress already counted in metrics.episodes / metrics.evaluations.
    int64_t episodes_counted = 0, evals_counted = 0;
  };
  struct Lease {
    std::string job_id;
    int64_t unit_id = 0;
    std::string worker_id;
    absl::Time deadline;
  };
  struct Worker {
    v1::Role role = v1::ROLE_UNSPECIFIED;
    std::string name;
    // RegisterRequest.numerics_fingerprint; empty for old workers.
    std::string numerics;
    absl::Time last_seen;
    // Jobs whose refusal of this worker the server has logged (once each).
    absl::flat_hash_set<std::string> refusals_logged;
  };

  Job* FindJob(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::StatusOr<Job*> FindJobOrError(const std::string& id)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Moves new units from the coordinator into the queue, checkpoints at a
  // phase boundary, finishes the job when it is done.
  void Pump(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status SaveCheckpoint(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status SaveMeta(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void Finish(Job& job, v1::JobState state, const std::string& error)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void DropWork(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  v1::JobStatus StatusOf(const Job& job) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The status of a job without a coordinator, from its meta.
  v1::JobStatus StatusFromMeta(const Job& job) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  v1::SweepStatus SweepStatusOf(const SweepRecord& sweep) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Workers of `role` seen within the last lease period + 10 s.
  int ConnectedWorkers(v1::Role role, absl::Time now) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The queued job to start now, if fewer jobs run (or are starting) than
  // learners are connected (at least one may always run); else null.
  Job* NextToStart(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Starts queued jobs as learners free up; creating a coordinator solves
  // the test set, so that happens outside the lock.
  void StartLoop();
  // A failed or cancelled sweep job, queued to run again from the start.
  void Requeue(Job& job, const JobSpec& spec)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Bumps the job's sequence number (waking Watch) and brings its metrics up
  // to date.
  void Touch(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void UpdateJobMetrics(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // scoe_jobs{state}, scoe_connected_workers{role} and every job's queue
  // gauges; from the reaper, every 100 ms.
  void UpdateServerMetrics() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status LoadJob(const std::string& id)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status LoadSweep(const std::string& path)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void ReapLoop();
  // Files are written by one thread, in order, outside the lock.
  void QueueWrite(std::string path, std::string data,
                  std::string unlink_after = "")
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void WriteLoop();
  // Waits (releasing mu_) until everything queued so far is on disk.
  void WaitForWrites() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  void ExpireLeases(absl::Time now) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Whether the worker has called in recently enough to count as connected.
  bool Connected(const Worker& w, absl::Time now) const;
  // Why `w` may not take units of the running `job` because of its numerics
  // fingerprint (docs/distributed.md, "Mixed fleets"), or "" if it may: a
  // pinned job takes only its own fingerprint; a job not pinned yet takes
  // learners, old workers without a fingerprint, and evaluators unless
  // learners are connected and none shares the evaluator's fingerprint (a
  // job is not pinned to numerics the connected learners lack).
  std::string NumericsRefusal(const Job& job, const Worker& w,
                              absl::Time now) const
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const HubOptions options_;
  absl::Mutex mu_;
  absl::CondVar work_cv_;      // a unit entered some queue
  absl::CondVar progress_cv_;  // some job changed
  bool shutdown_ ABSL_GUARDED_BY(mu_) = false;
  std::map<std::string, std::unique_ptr<Job>> jobs_ ABSL_GUARDED_BY(mu_);
  // Submission order (JobMeta.order).
  std::vector<std::string> job_order_ ABSL_GUARDED_BY(mu_);
  int64_t next_order_ ABSL_GUARDED_BY(mu_) = 1;
  std::map<std::string, SweepRecord> sweeps_ ABSL_GUARDED_BY(mu_);
  std::vector<std::string> sweep_order_ ABSL_GUARDED_BY(mu_);
  absl::CondVar start_cv_;  // a job may start (queued, finished, learner)
  size_t round_robin_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t next_job_ ABSL_GUARDED_BY(mu_) = 1;
  std::map<int64_t, Lease> leases_ ABSL_GUARDED_BY(mu_);
  int64_t next_lease_ ABSL_GUARDED_BY(mu_) = 1;
  std::map<std::string, Worker> workers_ ABSL_GUARDED_BY(mu_);
  int64_t next_worker_ ABSL_GUARDED_BY(mu_) = 1;
  ServerMetrics metrics_;
  absl::Time started_;
  // Distinguishes this server process from earlier ones on the same data
  // directory, so a worker id handed out before a restart never names a
  // worker registered after it.
  const std::string incarnation_;
  struct Write {
    std::string path, data, unlink_after;
  };
  std::deque<Write> writes_ ABSL_GUARDED_BY(mu_);
  int64_t writes_queued_ ABSL_GUARDED_BY(mu_) = 0;
  int64_t writes_done_ ABSL_GUARDED_BY(mu_) = 0;
  absl::CondVar write_cv_;
  std::thread reaper_;
  std::thread writer_;
  std::thread starter_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_HUB_H_
