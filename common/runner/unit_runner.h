// What a worker does with a unit: learner units train their episodes and
// return the new learner state; evaluator units run greedy episodes in
// lockstep. Used by scoe-worker and by the in-process runner.
#ifndef SCOE_COMMON_RUNNER_UNIT_RUNNER_H_
#define SCOE_COMMON_RUNNER_UNIT_RUNNER_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "common/domain/layout.h"
#include "common/eval/evaluator.h"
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
  // Either of the above, as the unit says, with the unit's id: what the
  // coordinator's Complete() takes. `model` is used by eval units only.
  absl::StatusOr<UnitResult> Run(const WorkUnit& unit, const Model& model);

 private:
  bool parallel_training_ = false;
  std::unique_ptr<FactoryLayout> layout_;
  std::string layout_key_;
  std::unique_ptr<nn::Network> net_;
  int64_t net_version_ = -1;
  std::unique_ptr<LockstepEvaluator> evaluator_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_RUNNER_UNIT_RUNNER_H_
