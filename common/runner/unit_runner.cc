#include "common/runner/unit_runner.h"

#include "absl/strings/str_cat.h"
#include "common/learner/dqn.h"

namespace scoe {

absl::StatusOr<TrainResult> UnitRunner::RunTrain(const TrainUnit& unit) {
  auto learner = DqnLearner::FromState(unit.learner());
  if (!learner.ok()) return learner.status();
  DqnLearner& l = **learner;
  l.set_parallel(parallel_training_);
  ScenarioSpace space(l.layout());
  TrainResult out;
  for (uint64_t mask : unit.scenarios()) {
    const Scenario s = ScenarioFromMask(mask);
    if (auto st = space.Check(s); !st.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("train unit scenario ", FormatScenario(l.layout(), s),
                       ": ", st.message()));
    }
    const TrainEpisodeResult r = l.TrainEpisode(s);
    EpisodeSummary* e = out.add_episodes();
    e->set_score(r.score);
    e->set_success(r.success);
    e->set_steps(r.steps);
  }
  l.set_model_version(unit.new_model_version());
  l.SaveState(out.mutable_learner());
  return out;
}

absl::StatusOr<EvalResult> UnitRunner::RunEval(const EvalUnit& unit,
                                               const Model& model) {
  if (model.version() != unit.model_version()) {
    return absl::FailedPreconditionError(
        absl::StrCat("eval unit wants model version ", unit.model_version(),
                     ", got ", model.version()));
  }
  const std::string key = model.layout().SerializeAsString();
  if (!layout_ || key != layout_key_) {
    auto layout = LayoutFromProto(model.layout());
    if (!layout.ok()) return layout.status();
    layout_ = std::make_unique<FactoryLayout>(*layout);
    layout_key_ = key;
    net_.reset();
    evaluator_.reset();
  }
  // Versions repeat across jobs, so the weights themselves decide whether the
  // cached network is this model's.
  const bool same_net =
      net_ && net_version_ == model.version() &&
      static_cast<int>(net_->params().size()) == model.params_size() &&
      std::memcmp(net_->params().data(), model.params().data(),
                  net_->params().size() * sizeof(float)) == 0;
  if (!same_net) {
    auto net = NetworkFromModel(model, *layout_);
    if (!net.ok()) return net.status();
    net_ = std::make_unique<nn::Network>(std::move(*net));
    net_version_ = model.version();
  }
  ScenarioSpace space(*layout_);
  std::vector<uint64_t> masks(unit.scenarios().begin(), unit.scenarios().end());
  for (uint64_t m : masks) {
    const Scenario s = ScenarioFromMask(m);
    if ((m & ~layout_->AllCells()) != 0 || !space.IsValid(s)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "eval unit scenario mask ", m, " is not a valid scenario"));
    }
  }
  const int batch = std::max<int>(1, std::min<int>(masks.size(), 500));
  if (!evaluator_ || evaluator_->batch() < batch) {
    evaluator_ =
        std::make_unique<LockstepEvaluator>(*layout_, std::max(batch, 500));
  }
  std::vector<EpisodeOutcome> outcomes;
  const int64_t cuts_before = evaluator_->stats().loop_cuts;
  evaluator_->Evaluate(*net_, masks, &outcomes);
  EvalResult out;
  for (const EpisodeOutcome& o : outcomes) {
    EpisodeSummary* e = out.add_outcomes();
    e->set_score(o.score);
    e->set_success(o.success);
    e->set_steps(o.steps);
  }
  out.set_loop_cuts(
      static_cast<int>(evaluator_->stats().loop_cuts - cuts_before));
  return out;
}

}  // namespace scoe
