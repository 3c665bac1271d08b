// The sweeps the server knows and the queue of sweep jobs waiting to run: the
// records (loaded at startup, added on SubmitSweep), the rule that picks the
// next queued job to start, and the thread that starts them.
//
// Threading: every method may be called from any thread. The records and the
// start loop's wake-up state are behind the scheduler's own mutex, held only
// for the length of a call; the Hub calls in with its jobs mutex held
// (Hub::mu_ before SweepScheduler::mu_, never the reverse). The starter
// thread (StartThread until Shutdown; Join waits for it) calls `start_next`
// with the scheduler's mutex released, as soon as it is woken (Wake) or
// every 200 ms of its clock otherwise (to notice learners that went quiet),
// and again at once whenever `start_next` started (or dropped) a job. The
// jobs themselves belong to the Hub: `start_next` decides with NextToStart
// and starts the job under the Hub's lock.
#ifndef SCOE_SERVER_SWEEP_SCHEDULER_H_
#define SCOE_SERVER_SWEEP_SCHEDULER_H_

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "common/base/clock.h"
#include "common/experiment/sweep.h"
#include "proto/scoe_service.pb.h"
#include "proto/sweep.pb.h"

namespace scoe {

class SweepScheduler final {
 public:
  // The starter's 200 ms are measured on `clock` (not owned; it outlives
  // the scheduler).
  explicit SweepScheduler(Clock* clock = Clock::Real()) : clock_(clock) {}
  // Shuts the starter down and joins it.
  ~SweepScheduler();
  SweepScheduler(const SweepScheduler&) = delete;
  SweepScheduler& operator=(const SweepScheduler&) = delete;

  // One job, in submission order, as NextToStart sees it.
  struct Slot {
    v1::JobState state = v1::JOB_STATE_UNSPECIFIED;
    // A queued job whose coordinator is being created.
    bool starting = false;
  };
  // The index of the queued job to start now, if fewer jobs run (or are
  // starting) than `learners` are connected (at least one may always run);
  // else nullopt. The first queued job in submission order goes first.
  static std::optional<size_t> NextToStart(const std::vector<Slot>& jobs,
                                           int learners);

  // A record read at startup; DATA_LOSS if its id is empty or already known.
  absl::Status AddLoaded(const std::string& path, SweepRecord rec);
  // Orders the loaded records by submission time (then id).
  void SortLoaded();
  // Records a submission of `sweep` (as submitted: `spec`) at `now_unix`: a
  // new record, or one more resubmission of a known one (`*known`). Returns
  // the record to persist.
  SweepRecord Record(const ExpandedSweep& sweep, const SweepSpec& spec,
                     int64_t now_unix, bool* known);
  std::optional<SweepRecord> Find(const std::string& sweep_id);
  // Every record, oldest first.
  std::vector<SweepRecord> All();

  void StartThread(std::function<bool()> start_next);
  // A job may start: a job was queued or finished, or a learner registered.
  void Wake();
  void Shutdown();
  void Join();

 private:
  void StartLoop(const std::function<bool()>& start_next);

  Clock* const clock_;
  absl::Mutex mu_;
  std::map<std::string, SweepRecord> sweeps_ ABSL_GUARDED_BY(mu_);
  std::vector<std::string> order_ ABSL_GUARDED_BY(mu_);
  absl::CondVar start_cv_;  // Wake or Shutdown
  bool woken_ ABSL_GUARDED_BY(mu_) = false;
  bool shutdown_ ABSL_GUARDED_BY(mu_) = false;
  std::thread starter_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_SWEEP_SCHEDULER_H_
