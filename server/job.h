// One job as the Hub keeps it: its meta, its Coordinator while it runs, the
// units taken from the coordinator and not yet completed (queued or leased),
// its live counters and metrics; and the JobStatus it reports.
//
// Threading: every field but `id` and `metrics` (set before the job is
// published in Hub::jobs_, never changed after) is guarded by the job's own
// `mu`, so that jobs do not wait on each other; the functions below are
// called with it held. Lock order: Hub::mu_ (the job map) before Job::mu
// before the mutex of any of the Hub's parts (job store, lease table,
// scheduler) and Hub::work_mu_; nothing that holds a Job::mu takes Hub::mu_
// or another job's mu. A Job is never destroyed before the Hub, so a Job*
// found under Hub::mu_ stays valid after it is released.
#ifndef SCOE_SERVER_JOB_H_
#define SCOE_SERVER_JOB_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_set.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "common/evolution/coordinator.h"
#include "proto/scoe_service.pb.h"
#include "server/metrics.h"

namespace scoe {

struct Job {
  struct Outstanding {
    // A training unit without its learner state, which is `learner` (the
    // coordinator's, shared): a lease sends it without copying it.
    WorkUnit unit;
    std::shared_ptr<const LearnerState> learner;
    int64_t lease_id = 0;  // 0: in the queue
  };

  std::string id;
  ServerMetrics::JobSeries metrics;

  absl::Mutex mu;
  // Signalled whenever seq moves (and at shutdown), for WaitForChange.
  absl::CondVar changed;
  v1::JobMeta meta ABSL_GUARDED_BY(mu);
  // Null while queued and once finished. Shared so that the job's end can
  // write its results from it without holding `mu` (a finished coordinator
  // no longer changes) while a Cancel may drop it.
  std::shared_ptr<Coordinator> coord ABSL_GUARDED_BY(mu);
  // A queued job whose coordinator the starter is creating.
  bool starting ABSL_GUARDED_BY(mu) = false;
  // The job ran in this server process: its live counters (completed,
  // duplicates, expired) are the ones to report.
  bool ran_here ABSL_GUARDED_BY(mu) = false;
  // Unit ids waiting for a worker.
  std::deque<int64_t> queue ABSL_GUARDED_BY(mu);
  // Taken from coord, not yet completed.
  std::map<int64_t, Outstanding> out ABSL_GUARDED_BY(mu);
  // Every unit id seen in this run.
  absl::flat_hash_set<int64_t> issued ABSL_GUARDED_BY(mu);
  int64_t boundary_saved ABSL_GUARDED_BY(mu) = -1;
  // The seq of the next accepted result in the job's result log, the
  // results logged since the last checkpoint and when that was queued.
  int64_t next_seq ABSL_GUARDED_BY(mu) = 1;
  int64_t logged_since_checkpoint ABSL_GUARDED_BY(mu) = 0;
  absl::Time checkpoint_at ABSL_GUARDED_BY(mu);
  int64_t learner_saved ABSL_GUARDED_BY(mu) = -1;
  // The newest version whose learner file a training result's completion
  // queued (JobStore::SaveLearner; -1: none): a checkpoint of that version
  // does not write it again.
  int64_t learner_on_disk ABSL_GUARDED_BY(mu) = -1;
  int64_t seq ABSL_GUARDED_BY(mu) = 0;  // bumped on every change, for Watch
  absl::Time run_start ABSL_GUARDED_BY(mu);
  int64_t completed ABSL_GUARDED_BY(mu) = 0;
  int64_t duplicates ABSL_GUARDED_BY(mu) = 0;
  int64_t expired ABSL_GUARDED_BY(mu) = 0;
  int64_t leased ABSL_GUARDED_BY(mu) = 0;
  // Guards `model` alone, so that a model fetch (GetModel, on one of gRPC's
  // callback threads) never waits for `mu`, which a completion holds while
  // it breeds or checkpoints. Taken after `mu`, never before.
  absl::Mutex model_mu ABSL_ACQUIRED_AFTER(mu);
  // The current model version.
  std::shared_ptr<const Model> model ABSL_GUARDED_BY(model_mu);
  // Progress already counted in metrics.episodes / metrics.evaluations.
  int64_t episodes_counted ABSL_GUARDED_BY(mu) = 0;
  int64_t evals_counted ABSL_GUARDED_BY(mu) = 0;
  // Set (file non-empty) while a write of the job keeps failing: the store's
  // stall (JobStore::Stalls, copied by the reaper) or, once the coordinator
  // is done, the results directory's. No unit of a stalled job is leased.
  v1::PersistStall stall ABSL_GUARDED_BY(mu);
  // The results directory could not be written; Pump tries again from the
  // reaper at results_retry.
  bool results_pending ABSL_GUARDED_BY(mu) = false;
  // A thread is writing the results directory (with `mu` released): no other
  // starts the job's end.
  bool results_writing ABSL_GUARDED_BY(mu) = false;
  absl::Time results_retry ABSL_GUARDED_BY(mu);
};

// Whether the job's latest state is not durable (JobStatus.persist_stall).
inline bool Stalled(const Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu) {
  return !job.stall.file().empty();
}

// The job's status: live from its coordinator, else from its meta.
// `now`: the Hub's clock's time, for a running job's wall seconds.
v1::JobStatus StatusOf(const Job& job, absl::Time now)
    ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
// Brings the job's episode, evaluation and cache-hit series up to date.
void UpdateJobMetrics(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);
// The job's queue_depth and units_leased gauges, counted over its
// outstanding units.
void UpdateQueueGauges(Job& job) ABSL_EXCLUSIVE_LOCKS_REQUIRED(job.mu);

}  // namespace scoe

#endif  // SCOE_SERVER_JOB_H_
