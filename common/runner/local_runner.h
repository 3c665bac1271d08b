// Running work units, and whole jobs in one process. `UnitRunner` is what a
// worker does with a unit (learner units: train the episodes and return the
// new learner state; evaluator units: greedy episodes in lockstep). `RunJob`
// drives a Coordinator with an in-process executor: the embedded default of
// `scoe run`, no server needed. `WriteResults` writes the results directory
// (the same layout `scoe results` fetches from a server).
#ifndef SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_
#define SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_

#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/evolution/coordinator.h"
#include "common/evolution/evaluator.h"
#include "common/nn/network.h"
#include "proto/dqn.pb.h"
#include "proto/job.pb.h"

namespace scoe {

// Keeps the network of the last model it saw and the evaluator's buffers.
// One per thread.
class UnitRunner {
 public:
  UnitRunner() = default;
  UnitRunner(const UnitRunner&) = delete;
  UnitRunner& operator=(const UnitRunner&) = delete;

  absl::StatusOr<TrainResult> RunTrain(const TrainUnit& unit);
  // Training units use a second core for the target network's forward pass
  // (DqnLearner::set_parallel); results are identical.
  void set_parallel_training(bool on) { parallel_training_ = on; }
  // `model` must be the unit's model version.
  absl::StatusOr<EvalResult> RunEval(const EvalUnit& unit, const Model& model);

 private:
  bool parallel_training_ = false;
  std::unique_ptr<FactoryLayout> layout_;
  std::string layout_key_;
  std::unique_ptr<nn::Network> net_;
  int64_t net_version_ = -1;
  std::unique_ptr<LockstepEvaluator> evaluator_;
};

// Called after every completed unit (from the driving thread).
using ProgressFn = std::function<void(const Coordinator&)>;

// Runs `spec` to the end on `threads` threads (evaluation units in parallel).
absl::StatusOr<std::unique_ptr<Coordinator>> RunJob(const JobSpec& spec,
                                                    int threads,
                                                    const ProgressFn& progress);

// Results directory: spec.textproto (resolved), curve.csv, train.csv,
// hardest.csv and hardest.txt, rounds.csv and suite.textproto (SCoE mode),
// model.pb, learner.pb, summary.txt.
absl::Status WriteResults(const Coordinator& job, const std::string& dir);

}  // namespace scoe

#endif  // SCOE_COMMON_RUNNER_LOCAL_RUNNER_H_
