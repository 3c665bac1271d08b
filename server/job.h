// One job as the Hub keeps it: its meta, its Coordinator while it runs, the
// units taken from the coordinator and not yet completed (queued or leased),
// its live counters and metrics; and the JobStatus it reports.
//
// Threading: a Job has no lock of its own. Every Job lives in Hub::jobs_ and
// is read and written only with Hub::mu_ held (the functions below are
// called with it held).
#ifndef SCOE_SERVER_JOB_H_
#define SCOE_SERVER_JOB_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>

#include "absl/container/flat_hash_set.h"
#include "absl/time/time.h"
#include "common/evolution/coordinator.h"
#include "proto/scoe_service.pb.h"
#include "server/metrics.h"

namespace scoe {

struct Job {
  struct Outstanding {
    WorkUnit unit;
    int64_t lease_id = 0;  // 0: in the queue
  };

  std::string id;
  v1::JobMeta meta;
  // Null while queued and once finished.
  std::unique_ptr<Coordinator> coord;
  // A queued job whose coordinator the starter is creating.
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
  // Set (file non-empty) while a write of the job keeps failing: the store's
  // stall (JobStore::Stalls, copied by the reaper) or, once the coordinator
  // is done, the results directory's. No unit of a stalled job is leased.
  v1::PersistStall stall;
  // The results directory could not be written; Pump tries again from the
  // reaper at results_retry.
  bool results_pending = false;
  absl::Time results_retry;
};

// Whether the job's latest state is not durable (JobStatus.persist_stall).
inline bool Stalled(const Job& job) { return !job.stall.file().empty(); }

// The job's status: live from its coordinator, else from its meta.
v1::JobStatus StatusOf(const Job& job);
// Brings the job's episode, evaluation and cache-hit series up to date.
void UpdateJobMetrics(Job& job);
// The job's queue_depth and units_leased gauges, counted over its
// outstanding units.
void UpdateQueueGauges(Job& job);

}  // namespace scoe

#endif  // SCOE_SERVER_JOB_H_
