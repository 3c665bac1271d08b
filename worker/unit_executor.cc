#include "worker/unit_executor.h"

#include <utility>

namespace scoe::worker {

UnitExecutor::UnitExecutor(ModelCache* models, bool parallel_training)
    : models_(models), parallel_training_(parallel_training) {}

absl::StatusOr<UnitResult> UnitExecutor::Run(const WorkUnit& u) {
  UnitResult result;
  if (u.has_train()) {
    auto t = RunnerFor(u.job_id()).RunTrain(u.train());
    if (!t.ok()) return t.status();
    *result.mutable_train() = std::move(*t);
    return result;
  }
  auto model = models_->Get(u.job_id(), u.eval().model_version());
  if (!model.ok()) return model.status();
  auto e = RunnerFor(u.job_id()).RunEval(u.eval(), **model);
  if (!e.ok()) return e.status();
  *result.mutable_eval() = std::move(*e);
  return result;
}

UnitRunner& UnitExecutor::RunnerFor(const std::string& job) {
  auto it = runners_.find(job);
  if (it != runners_.end()) return *it->second;
  if (runners_.size() >= 4) {
    runners_.erase(runner_order_.front());
    runner_order_.pop_front();
  }
  runner_order_.push_back(job);
  auto& r = runners_[job] = std::make_unique<UnitRunner>();
  r->set_parallel_training(parallel_training_);
  return *r;
}

}  // namespace scoe::worker
