#include "common/coordinator.h"

#include <algorithm>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/dqn.h"
#include "common/evaluation.h"
#include "common/job_spec.h"

namespace scoe {
namespace {

void SaveRng(const Rng& rng, RngState* out) {
  const Rng::State s = rng.Save();
  out->set_state_hi(s.state_hi);
  out->set_state_lo(s.state_lo);
  out->set_inc_hi(s.inc_hi);
  out->set_inc_lo(s.inc_lo);
}

Rng LoadRng(const RngState& r) {
  Rng rng;
  rng.Restore({r.state_hi(), r.state_lo(), r.inc_hi(), r.inc_lo()});
  return rng;
}

}  // namespace

const char* Coordinator::PhaseName(Phase p) {
  switch (p) {
    case Phase::kSnapshot:
      return "snapshot";
    case Phase::kTrain:
      return "train";
    case Phase::kReevaluate:
      return "reevaluate";
    case Phase::kGeneration:
      return "generation";
    case Phase::kFinal:
      return "final";
    case Phase::kDone:
      return "done";
  }
  return "?";
}

Coordinator::Coordinator(const JobSpec& spec, const FactoryLayout& layout)
    : spec_(spec), layout_(layout), scoe_mode_(spec.mode() == "scoe") {
  space_ = std::make_unique<ScenarioSpace>(layout_);
  ops_ = std::make_unique<GeneticOps>(*space_, spec_.ga());
}

absl::Status Coordinator::Init() {
  test_set_ =
      TestSet(layout_, spec_.eval().test_seed(), spec_.eval().test_count());
  auto optimum = OptimalScores(layout_, test_set_);
  if (!optimum.ok()) return optimum.status();
  test_optimum_ = *optimum;
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Coordinator>> Coordinator::Create(
    const JobSpec& in) {
  auto spec = ResolveJobSpec(in);
  if (!spec.ok()) return spec.status();
  auto layout = LayoutFromProto(spec->layout());
  if (!layout.ok()) return layout.status();
  std::unique_ptr<Coordinator> c(new Coordinator(*spec, *layout));
  if (auto s = c->Init(); !s.ok()) return s;
  auto learner = DqnLearner::Create(
      spec->dqn(), c->layout_, Rng::Derive(spec->seed(), "learner").Next());
  if (!learner.ok()) return learner.status();
  (*learner)->SaveState(&c->learner_);
  c->SetModelFromLearner();
  c->ga_rng_ = Rng::Derive(spec->seed(), "ga");
  c->train_rng_ = Rng::Derive(spec->seed(), "train-scenarios");
  if (c->scoe_mode_) {
    Rng pop = Rng::Derive(spec->seed(), "population");
    for (int i = 0; i < spec->ga().mu(); ++i) {
      c->population_.push_back(c->space_->Sample(pop).Mask());
    }
  }
  c->Enter(Phase::kSnapshot);
  c->Advance();
  return c;
}

absl::StatusOr<std::unique_ptr<Coordinator>> Coordinator::Restore(
    const JobCheckpoint& cp) {
  auto spec = ResolveJobSpec(cp.spec());
  if (!spec.ok()) return spec.status();
  auto layout = LayoutFromProto(spec->layout());
  if (!layout.ok()) return layout.status();
  if (cp.phase() < 0 || cp.phase() > static_cast<int>(Phase::kDone)) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint.phase: ", cp.phase()));
  }
  std::unique_ptr<Coordinator> c(new Coordinator(*spec, *layout));
  if (auto s = c->Init(); !s.ok()) return s;
  c->episodes_ = cp.episodes();
  c->round_position_ = cp.round_position();
  c->generation_ = cp.generation();
  c->model_version_ = cp.model_version();
  c->next_unit_id_ = cp.next_unit_id();
  c->population_.assign(cp.population().begin(), cp.population().end());
  c->fitness_.assign(cp.fitness().begin(), cp.fitness().end());
  c->ga_rng_ = LoadRng(cp.ga_rng());
  c->train_rng_ = LoadRng(cp.train_rng());
  c->curve_.assign(cp.curve().begin(), cp.curve().end());
  c->hardest_.assign(cp.hardest().begin(), cp.hardest().end());
  c->time_ = cp.time();
  c->train_episodes_.assign(cp.train_episodes().begin(),
                            cp.train_episodes().end());
  c->learner_ = cp.learner();
  if (c->learner_.online_size() == 0) {
    return absl::InvalidArgumentError("checkpoint.learner: missing");
  }
  c->SetModelFromLearner();
  c->Enter(static_cast<Phase>(cp.phase()));
  c->Advance();
  return c;
}

void Coordinator::Save(JobCheckpoint* out) const {
  out->Clear();
  *out->mutable_spec() = spec_;
  out->set_phase(static_cast<int>(phase_));
  out->set_episodes(episodes_);
  out->set_round_position(round_position_);
  out->set_generation(generation_);
  out->set_model_version(model_version_);
  out->set_next_unit_id(entry_next_unit_id_);
  out->mutable_population()->Add(population_.begin(), population_.end());
  out->mutable_fitness()->Add(fitness_.begin(), fitness_.end());
  SaveRng(entry_ga_rng_, out->mutable_ga_rng());
  SaveRng(entry_train_rng_, out->mutable_train_rng());
  for (const auto& p : curve_) *out->add_curve() = p;
  for (const auto& h : hardest_) *out->add_hardest() = h;
  *out->mutable_time() = time_;
  for (const auto& e : train_episodes_) *out->add_train_episodes() = e;
  *out->mutable_learner() = learner_;
}

void Coordinator::SetModelFromLearner() {
  model_.Clear();
  model_.set_version(model_version_);
  *model_.mutable_network() = learner_.config().network();
  *model_.mutable_layout() = learner_.layout();
  // A dueling head is folded into a plain output layer, as ExportModel does.
  ExportParams(learner_.config(), learner_.online(), model_.mutable_params());
  model_.set_episodes(learner_.episodes());
}

bool Coordinator::RoundDone() const {
  return scoe_mode_ && round_position_ >= spec_.ga().mu();
}

void Coordinator::QueueEvaluations(const std::vector<uint64_t>& masks) {
  if (cache_version_ != model_version_) {
    cache_.clear();
    cache_version_ = model_version_;
  }
  absl::flat_hash_set<uint64_t> queued;
  std::vector<uint64_t> todo;
  for (uint64_t m : masks) {
    if (cache_.contains(m)) {
      time_.set_cache_hits(time_.cache_hits() + 1);
    } else if (queued.insert(m).second) {
      todo.push_back(m);
    } else {
      time_.set_cache_hits(time_.cache_hits() + 1);
    }
  }
  const size_t unit = spec_.eval_unit_size();
  for (size_t i = 0; i < todo.size(); i += unit) {
    WorkUnit u;
    u.set_unit_id(next_unit_id_++);
    EvalUnit* e = u.mutable_eval();
    e->set_model_version(model_version_);
    for (size_t j = i; j < std::min(todo.size(), i + unit); ++j)
      e->add_scenarios(todo[j]);
    ready_.push_back(std::move(u));
  }
}

void Coordinator::Enter(Phase p) {
  phase_ = p;
  ++boundaries_;
  phase_start_ = absl::Now();
  entry_ga_rng_ = ga_rng_;
  entry_train_rng_ = train_rng_;
  entry_next_unit_id_ = next_unit_id_;
  ready_.clear();
  pending_.clear();
  switch (p) {
    case Phase::kSnapshot:
      QueueEvaluations(test_set_);
      break;
    case Phase::kTrain: {
      const int64_t every = spec_.eval().snapshot_every();
      int64_t chunk =
          std::min(every - episodes_ % every, spec_.episodes() - episodes_);
      if (scoe_mode_)
        chunk = std::min<int64_t>(chunk, spec_.ga().mu() - round_position_);
      train_chunk_ = chunk;
      WorkUnit u;
      u.set_unit_id(next_unit_id_++);
      TrainUnit* t = u.mutable_train();
      t->set_new_model_version(model_version_ + 1);
      for (int64_t i = 0; i < chunk; ++i) {
        t->add_scenarios(scoe_mode_ ? population_[round_position_ + i]
                                    : space_->Sample(train_rng_).Mask());
      }
      *t->mutable_learner() = learner_;
      ready_.push_back(std::move(u));
      break;
    }
    case Phase::kReevaluate:
      QueueEvaluations(population_);
      break;
    case Phase::kGeneration: {
      candidates_ = ops_->Breed(population_, fitness_, ga_rng_);
      const std::vector<uint64_t> migrants = ops_->Migrants(ga_rng_);
      candidates_.insert(candidates_.end(), migrants.begin(), migrants.end());
      QueueEvaluations(candidates_);
      break;
    }
    case Phase::kFinal:
      if (scoe_mode_) QueueEvaluations(population_);
      break;
    case Phase::kDone:
      break;
  }
}

void Coordinator::Advance() {
  while (phase_ != Phase::kDone && ready_.empty() && pending_.empty()) {
    FinishPhase();
  }
}

void Coordinator::NextAfterTraining() {
  if (RoundDone()) {
    Enter(episodes_ >= spec_.episodes() ? Phase::kFinal : Phase::kReevaluate);
  } else if (episodes_ >= spec_.episodes()) {
    Enter(Phase::kFinal);
  } else {
    Enter(Phase::kTrain);
  }
}

void Coordinator::FinishPhase() {
  const double secs = absl::ToDoubleSeconds(absl::Now() - phase_start_);
  auto fitness_of = [&](uint64_t m) { return cache_.at(m).score(); };
  switch (phase_) {
    case Phase::kSnapshot: {
      time_.set_snapshot_seconds(time_.snapshot_seconds() + secs);
      CurvePoint p;
      p.set_episodes(episodes_);
      p.set_train_seconds(time_.train_seconds() + time_.reevaluate_seconds() +
                          time_.generation_seconds());
      p.set_model_version(model_version_);
      const double n = static_cast<double>(test_set_.size());
      double score = 0, success = 0, gap = 0;
      for (size_t i = 0; i < test_set_.size(); ++i) {
        const EpisodeSummary& o = cache_.at(test_set_[i]);
        score += o.score() / n;
        success += o.success() / n;
        gap += (test_optimum_[i] - o.score()) / n;
      }
      p.set_mean_score(score);
      p.set_success_rate(success);
      p.set_mean_gap(gap);
      curve_.push_back(p);
      NextAfterTraining();
      break;
    }
    case Phase::kTrain:
      time_.set_train_seconds(time_.train_seconds() + secs);
      if (episodes_ % spec_.eval().snapshot_every() == 0 ||
          episodes_ >= spec_.episodes()) {
        Enter(Phase::kSnapshot);
      } else {
        NextAfterTraining();
      }
      break;
    case Phase::kReevaluate:
      time_.set_reevaluate_seconds(time_.reevaluate_seconds() + secs);
      fitness_.clear();
      for (uint64_t m : population_) fitness_.push_back(fitness_of(m));
      generation_ = 0;
      if (spec_.ga().generations() == 0) {
        round_position_ = 0;
        Enter(Phase::kTrain);
      } else {
        Enter(Phase::kGeneration);
      }
      break;
    case Phase::kGeneration: {
      time_.set_generation_seconds(time_.generation_seconds() + secs);
      std::vector<uint64_t> all = population_;
      all.insert(all.end(), candidates_.begin(), candidates_.end());
      std::vector<int> fit = fitness_;
      for (uint64_t m : candidates_) fit.push_back(fitness_of(m));
      const std::vector<int> best =
          ops_->SelectSurvivors(all, fit, spec_.ga().mu());
      population_.clear();
      fitness_.clear();
      for (int i : best) {
        population_.push_back(all[i]);
        fitness_.push_back(fit[i]);
      }
      candidates_.clear();
      ++generation_;
      time_.set_generations(time_.generations() + 1);
      if (generation_ >= spec_.ga().generations()) {
        round_position_ = 0;
        Enter(Phase::kTrain);
      } else {
        Enter(Phase::kGeneration);
      }
      break;
    }
    case Phase::kFinal: {
      time_.set_reevaluate_seconds(time_.reevaluate_seconds() + secs);
      if (scoe_mode_) {
        fitness_.clear();
        for (uint64_t m : population_) fitness_.push_back(fitness_of(m));
        const std::vector<int> order =
            ops_->SelectBest(fitness_, population_.size());
        absl::flat_hash_set<uint64_t> seen;
        for (int i : order) {
          if (static_cast<int>(hardest_.size()) >= spec_.eval().hardest_count())
            break;
          if (!seen.insert(population_[i]).second) continue;
          ScoredScenario s;
          s.set_scenario(population_[i]);
          s.set_fitness(fitness_[i]);
          s.set_success(cache_.at(population_[i]).success());
          hardest_.push_back(s);
        }
      }
      Enter(Phase::kDone);
      break;
    }
    case Phase::kDone:
      break;
  }
}

std::vector<WorkUnit> Coordinator::TakeUnits() {
  std::vector<WorkUnit> out;
  for (WorkUnit& u : ready_) {
    pending_.emplace(u.unit_id(), u);
    out.push_back(std::move(u));
  }
  ready_.clear();
  return out;
}

absl::Status Coordinator::Complete(const UnitResult& r) {
  auto it = pending_.find(r.unit_id());
  if (it == pending_.end()) {
    return absl::NotFoundError(
        absl::StrCat("unit ", r.unit_id(),
                     " is not outstanding (already completed, from an "
                     "earlier phase, or never issued)"));
  }
  const WorkUnit& u = it->second;
  if (u.has_eval()) {
    if (!r.has_eval()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", r.unit_id(), " is an evaluation unit; the result is not"));
    }
    const EvalUnit& e = u.eval();
    if (r.eval().outcomes_size() != e.scenarios_size()) {
      return absl::InvalidArgumentError(
          absl::StrCat("unit ", r.unit_id(), ": ", r.eval().outcomes_size(),
                       " outcomes for ", e.scenarios_size(), " scenarios"));
    }
    const int max_score = layout_.total_valid_actions * layout_.reward_valid;
    const int min_score =
        layout_.max_steps *
        std::min({layout_.reward_move, layout_.reward_collision,
                  layout_.reward_invalid});
    for (int i = 0; i < e.scenarios_size(); ++i) {
      const EpisodeSummary& o = r.eval().outcomes(i);
      if (o.steps() < 1 || o.steps() > layout_.max_steps ||
          o.score() > max_score || o.score() < min_score ||
          (!o.success() && o.steps() != layout_.max_steps)) {
        return absl::InvalidArgumentError(absl::StrCat(
            "unit ", r.unit_id(), ": outcome ", i, " (score ", o.score(),
            ", steps ", o.steps(), ", success ", o.success(),
            ") is impossible (score in ", min_score, "..", max_score,
            ", steps 1..", layout_.max_steps, ", a failure lasts max_steps)"));
      }
    }
    for (int i = 0; i < e.scenarios_size(); ++i) {
      cache_[e.scenarios(i)] = r.eval().outcomes(i);
    }
    time_.set_evaluations(time_.evaluations() + e.scenarios_size());
    time_.set_loop_cuts(time_.loop_cuts() + r.eval().loop_cuts());
  } else {
    if (!r.has_train()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", r.unit_id(), " is a training unit; the result is not"));
    }
    const TrainUnit& t = u.train();
    const LearnerState& l = r.train().learner();
    if (r.train().episodes_size() != t.scenarios_size() ||
        l.episodes() != t.learner().episodes() + t.scenarios_size() ||
        l.online_size() != t.learner().online_size() ||
        l.target_size() != t.learner().online_size() ||
        l.adam_m_size() != t.learner().online_size() ||
        l.adam_v_size() != t.learner().online_size()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", r.unit_id(), ": the learner state does not match the unit (",
          r.train().episodes_size(), " episodes reported for ",
          t.scenarios_size(), ", learner episodes ", l.episodes(),
          ", expected ", t.learner().episodes() + t.scenarios_size(), ")"));
    }
    learner_ = l;
    learner_.set_model_version(t.new_model_version());
    model_version_ = t.new_model_version();
    SetModelFromLearner();
    episodes_ += t.scenarios_size();
    if (scoe_mode_) round_position_ += t.scenarios_size();
    for (const auto& e : r.train().episodes()) train_episodes_.push_back(e);
  }
  pending_.erase(it);
  Advance();
  return absl::OkStatus();
}

}  // namespace scoe
