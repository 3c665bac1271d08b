// What a worker does with a leased unit: a training unit goes to its job's
// UnitRunner as it is (the learner state travels with the unit); an
// evaluation unit first gets its model from the ModelCache. UnitRunner caches
// its network by model version only, and versions of different jobs collide,
// so there is one runner per job (the last four jobs).
//
// Threading: one thread (the worker's runner) calls Run.
#ifndef SCOE_WORKER_UNIT_EXECUTOR_H_
#define SCOE_WORKER_UNIT_EXECUTOR_H_

#include <deque>
#include <map>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/runner/unit_runner.h"
#include "proto/job.pb.h"
#include "worker/model_cache.h"

namespace scoe::worker {

class UnitExecutor {
 public:
  // `models` must outlive the executor. `parallel_training`: see
  // UnitRunner::set_parallel_training.
  UnitExecutor(ModelCache* models, bool parallel_training);
  UnitExecutor(const UnitExecutor&) = delete;
  UnitExecutor& operator=(const UnitExecutor&) = delete;

  // The unit's result (without its job and unit ids), or why it could not be
  // run: its model is gone (the job moved on) or the unit is malformed.
  absl::StatusOr<UnitResult> Run(const WorkUnit& unit);

 private:
  UnitRunner& RunnerFor(const std::string& job);

  ModelCache* const models_;
  const bool parallel_training_;
  std::map<std::string, std::unique_ptr<UnitRunner>> runners_;
  std::deque<std::string> runner_order_;  // oldest first
};

}  // namespace scoe::worker

#endif  // SCOE_WORKER_UNIT_EXECUTOR_H_
