#include "common/runner/unit_runner.h"

#include <utility>

#include "absl/strings/str_cat.h"
#include "common/eval/score_terms.h"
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
  if (unit.rollouts() != 0 || unit.value_terms()) {
    if (unit.rollouts() < 0 || unit.rollouts() > 1000 ||
        !(unit.rollout_epsilon() >= 0 && unit.rollout_epsilon() <= 1) ||
        (unit.value_terms() && (!(unit.gamma() >= 0 && unit.gamma() <= 1) ||
                                !(unit.reward_scale() > 0)))) {
      return absl::InvalidArgumentError(
          absl::StrCat("eval unit score request: rollouts ", unit.rollouts(),
                       " (allowed 0..1000), rollout_epsilon ",
                       unit.rollout_epsilon(), " (allowed 0..1), gamma ",
                       unit.gamma(), " (allowed 0..1), reward_scale ",
                       unit.reward_scale(), " (allowed more than 0)"));
    }
    ScoreTermsRequest req;
    req.rollouts = unit.rollouts();
    req.epsilon = unit.rollout_epsilon();
    req.seed = unit.rollout_seed();
    req.value_terms = unit.value_terms();
    req.gamma = unit.gamma();
    req.reward_scale = unit.reward_scale();
    std::vector<ScoreTerms> terms;
    ComputeScoreTerms(*net_, *layout_, masks, req, 500, &terms);
    for (const ScoreTerms& t : terms) {
      if (req.rollouts > 0) out.add_rollout_successes(t.rollout_successes);
      if (req.value_terms) {
        out.add_pvl(t.pvl);
        out.add_mean_value(t.mean_value);
        out.add_greedy_return(t.greedy_return);
      }
    }
  }
  return out;
}

absl::StatusOr<UnitResult> UnitRunner::Run(const WorkUnit& unit,
                                           const Model& model) {
  UnitResult r;
  r.set_unit_id(unit.unit_id());
  if (unit.has_train()) {
    absl::StatusOr<TrainResult> t = RunTrain(unit.train());
    if (!t.ok()) return t.status();
    *r.mutable_train() = std::move(*t);
  } else {
    absl::StatusOr<EvalResult> e = RunEval(unit.eval(), model);
    if (!e.ok()) return e.status();
    *r.mutable_eval() = std::move(*e);
  }
  return r;
}

}  // namespace scoe
