#include "common/evolution/coordinator.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/eval/evaluation.h"
#include "common/eval/failure_atlas.h"
#include "common/evolution/job_spec.h"
#include "common/learner/dqn.h"

namespace scoe {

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
    case Phase::kScore:
      return "score";
    case Phase::kCertify:
      return "certify";
    case Phase::kAudit:
      return "audit";
  }
  return "?";
}

Coordinator::Coordinator(const JobSpec& spec, const FactoryLayout& layout)
    : spec_(spec), layout_(layout), scoe_mode_(spec.mode() == "scoe") {
  // The spec is resolved: its kind and score parse.
  kind_ = *ParseCurriculumKind(spec_.curriculum().kind());
  ga_mode_ = scoe_mode_ && kind_ == CurriculumKind::kGa;
  if (kind_ != CurriculumKind::kGa) {
    score_kind_ = *ParseScore(spec_.curriculum().score(), "curriculum.score");
  }
  space_ = std::make_unique<ScenarioSpace>(layout_);
  ops_ = std::make_unique<GeneticOps>(*space_, spec_.ga());
  round_episodes_ = std::max<int>(
      1, static_cast<int>(std::lround(spec_.curriculum().population_share() *
                                      spec_.ga().mu())));
}

absl::Status Coordinator::Init() {
  auto fitness = MakeFitness(spec_.ga().fitness(), layout_);
  if (!fitness.ok()) return fitness.status();
  fitness_fn_ = std::move(*fitness);
  if (fitness_fn_->needs_optimum() ||
      (kind_ != CurriculumKind::kGa && NeedsOptimum(score_kind_))) {
    optima_ = std::make_unique<SolvedOptima>(layout_);
  }
  test_set_ =
      TestSet(layout_, spec_.eval().test_seed(), spec_.eval().test_count());
  auto optimum = OptimalScores(layout_, test_set_);
  if (!optimum.ok()) return optimum.status();
  test_optimum_ = *optimum;
  if (spec_.eval().certify_every() > 0) {
    // Solved outside any lock (the server creates coordinators unlocked),
    // once per job unless the optima cache has them.
    auto whole = LoadWholeSpace(
        layout_, DefaultCacheDir(),
        std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
    if (!whole.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("eval.certify_every: ", whole.status().message()));
    }
    whole_space_ = std::make_unique<WholeSpace>(std::move(*whole));
  }
  if (spec_.eval().audit_every() > 0) DrawAuditSample();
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
  c->curriculum_rng_ = Rng::Derive(spec->seed(), "curriculum");
  if (c->kind_ != CurriculumKind::kGa) {
    c->cur_.set_last_refresh(-1);
    SaveRng(Rng::Derive(spec->seed(), c->kind_ == CurriculumKind::kSfl
                                          ? "sfl-samples"
                                          : "accel-edits"),
            c->cur_.mutable_rng());
  }
  if (c->ga_mode_) {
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
  if (cp.phase() < 0 || cp.phase() > static_cast<int>(Phase::kAudit) ||
      (cp.phase() == static_cast<int>(Phase::kCertify) &&
       spec->eval().certify_every() <= 0) ||
      (cp.phase() == static_cast<int>(Phase::kAudit) &&
       spec->eval().audit_every() <= 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint.phase: ", cp.phase()));
  }
  std::unique_ptr<Coordinator> c(new Coordinator(*spec, *layout));
  if (auto s = c->Init(); !s.ok()) return s;
  c->episodes_ = cp.episodes();
  c->round_position_ = cp.round_position();
  // Before curricula existed every SCoE episode replayed a member.
  c->replay_position_ =
      cp.has_curriculum_rng() ? cp.replay_position() : cp.round_position();
  if (c->ga_mode_ &&
      (cp.population_size() != spec->ga().mu() || c->replay_position_ < 0 ||
       c->replay_position_ > c->round_position_ ||
       c->round_position_ > c->round_episodes_)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "checkpoint: a population of ", cp.population_size(), " (ga.mu ",
        spec->ga().mu(), "), replay_position ", c->replay_position_,
        " and round_position ", c->round_position_, " (rounds of ",
        c->round_episodes_, " episodes) do not fit together"));
  }
  c->generation_ = cp.generation();
  c->model_version_ = cp.model_version();
  c->next_unit_id_ = cp.next_unit_id();
  c->population_.assign(cp.population().begin(), cp.population().end());
  c->fitness_.assign(cp.fitness().begin(), cp.fitness().end());
  c->ga_rng_ = LoadRng(cp.ga_rng());
  c->train_rng_ = LoadRng(cp.train_rng());
  // A checkpoint from before curricula existed resolves to replay fraction
  // 1, where the stream decides nothing.
  c->curriculum_rng_ = cp.has_curriculum_rng()
                           ? LoadRng(cp.curriculum_rng())
                           : Rng::Derive(spec->seed(), "curriculum");
  c->curve_.assign(cp.curve().begin(), cp.curve().end());
  c->rounds_.assign(cp.rounds().begin(), cp.rounds().end());
  c->hardest_.assign(cp.hardest().begin(), cp.hardest().end());
  c->last_certify_ = cp.last_certify();
  c->audit_.assign(cp.audit().begin(), cp.audit().end());
  c->time_ = cp.time();
  if (cp.has_cache_version()) {
    c->cache_version_ = cp.cache_version();
    for (const CachedOutcome& o : cp.cache()) {
      if (!c->cache_.emplace(o.scenario(), o.outcome()).second) {
        return absl::InvalidArgumentError(
            absl::StrCat("checkpoint.cache: scenario ", o.scenario(),
                         " appears twice (each scenario is cached once)"));
      }
      c->cache_order_.push_back(o.scenario());
    }
  }
  c->train_episodes_.assign(cp.train_episodes().begin(),
                            cp.train_episodes().end());
  c->learner_ = cp.learner();
  if (c->kind_ != CurriculumKind::kGa) {
    c->cur_ = cp.curriculum_state();
    if (!cp.has_curriculum_state() || !c->cur_.has_rng()) {
      return absl::InvalidArgumentError(
          "checkpoint.curriculum_state: missing (the job's curriculum.kind "
          "needs it)");
    }
    c->SyncPopulation();
  }
  if (c->learner_.online_size() == 0) {
    return absl::InvalidArgumentError("checkpoint.learner: missing");
  }
  c->SetModelFromLearner();
  c->Enter(static_cast<Phase>(cp.phase()));
  c->Advance();
  return c;
}

void Coordinator::Save(JobCheckpoint* out) const { Save(out, true); }

void Coordinator::Save(JobCheckpoint* out, bool with_learner) const {
  out->Clear();
  *out->mutable_spec() = spec_;
  out->set_phase(static_cast<int>(phase_));
  out->set_episodes(episodes_);
  out->set_round_position(round_position_);
  out->set_replay_position(replay_position_);
  out->set_generation(generation_);
  out->set_model_version(model_version_);
  out->set_next_unit_id(entry_next_unit_id_);
  out->mutable_population()->Add(population_.begin(), population_.end());
  out->mutable_fitness()->Add(fitness_.begin(), fitness_.end());
  SaveRng(entry_ga_rng_, out->mutable_ga_rng());
  SaveRng(entry_train_rng_, out->mutable_train_rng());
  SaveRng(entry_curriculum_rng_, out->mutable_curriculum_rng());
  for (const auto& p : curve_) *out->add_curve() = p;
  for (const auto& r : rounds_) *out->add_rounds() = r;
  for (const auto& h : hardest_) *out->add_hardest() = h;
  if (last_certify_.scenarios() > 0)
    *out->mutable_last_certify() = last_certify_;
  *out->mutable_time() = entry_time_;
  if (cache_version_ == entry_cache_version_ && entry_cache_count_ > 0) {
    out->set_cache_version(cache_version_);
    for (size_t i = 0; i < entry_cache_count_; ++i) {
      CachedOutcome* c = out->add_cache();
      c->set_scenario(cache_order_[i]);
      *c->mutable_outcome() = cache_.at(cache_order_[i]);
    }
  }
  for (const auto& e : train_episodes_) *out->add_train_episodes() = e;
  if (with_learner) *out->mutable_learner() = learner_;
  if (kind_ != CurriculumKind::kGa)
    *out->mutable_curriculum_state() = entry_cur_;
  for (const auto& a : audit_) *out->add_audit() = a;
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
  return ga_mode_ && round_position_ >= round_episodes_;
}

void Coordinator::EndRound() {
  const Diversity d = MeasureDiversity(population_);
  RoundPoint r;
  r.set_round(static_cast<int>(rounds_.size()));
  r.set_first_episode(episodes_ - round_position_);
  r.set_episodes(round_position_);
  r.set_replayed(replay_position_);
  r.set_distinct(d.distinct);
  r.set_mean_distance(d.mean_distance);
  rounds_.push_back(r);
}

void Coordinator::StartRound() {
  round_position_ = 0;
  replay_position_ = 0;
}

bool Coordinator::FitnessOf(const std::vector<uint64_t>& masks,
                            std::vector<int>* out) {
  out->clear();
  for (uint64_t m : masks) {
    int optimum = 0;
    if (optima_ != nullptr) {
      auto o = optima_->Get(m);
      if (!o.ok()) {
        status_ = absl::FailedPreconditionError(absl::StrCat(
            "ga.fitness '", fitness_fn_->name(),
            "' needs the exact optimum of "
            "every scenario the GA meets, and scenario ",
            FormatScenario(layout_, ScenarioFromMask(m)),
            " has none: ", o.status().message(),
            " (raise layout.max_steps, or use ga.fitness 'score')"));
        return false;
      }
      optimum = *o;
    }
    out->push_back(fitness_fn_->Of(cache_.at(m), optimum));
  }
  return true;
}

void Coordinator::QueueEvaluations(const std::vector<uint64_t>& masks) {
  if (cache_version_ != model_version_) {
    cache_.clear();
    cache_order_.clear();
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
  EmitEvalUnits(todo, nullptr);
}

void Coordinator::EmitEvalUnits(const std::vector<uint64_t>& todo,
                                const std::function<void(EvalUnit*)>& ask) {
  const size_t unit = spec_.eval_unit_size();
  for (size_t i = 0; i < todo.size(); i += unit) {
    WorkUnit u;
    u.set_unit_id(next_unit_id_++);
    EvalUnit* e = u.mutable_eval();
    e->set_model_version(model_version_);
    for (size_t j = i; j < std::min(todo.size(), i + unit); ++j)
      e->add_scenarios(todo[j]);
    if (ask) ask(e);
    ready_.push_back(std::move(u));
  }
}

void Coordinator::Enter(Phase p) {
  phase_ = p;
  ++boundaries_;
  phase_start_ = absl::Now();
  entry_ga_rng_ = ga_rng_;
  entry_train_rng_ = train_rng_;
  entry_curriculum_rng_ = curriculum_rng_;
  entry_next_unit_id_ = next_unit_id_;
  entry_cur_ = cur_;
  entry_time_ = time_;
  entry_cache_version_ = cache_version_;
  entry_cache_count_ = cache_order_.size();
  ready_.clear();
  pending_.clear();
  switch (p) {
    case Phase::kSnapshot:
      QueueEvaluations(test_set_);
      break;
    case Phase::kTrain: {
      if (kind_ != CurriculumKind::kGa) {
        WorkUnit u;
        u.set_unit_id(next_unit_id_++);
        TrainUnit* t = u.mutable_train();
        t->set_new_model_version(model_version_ + 1);
        t->mutable_scenarios()->CopyFrom(cur_.next_train());
        train_chunk_ = t->scenarios_size();
        *t->mutable_learner() = learner_;
        ready_.push_back(std::move(u));
        break;
      }
      const int64_t every = spec_.eval().snapshot_every();
      int64_t chunk =
          std::min(every - episodes_ % every, spec_.episodes() - episodes_);
      if (ga_mode_)
        chunk = std::min<int64_t>(chunk, round_episodes_ - round_position_);
      train_chunk_ = chunk;
      train_replays_ = 0;
      WorkUnit u;
      u.set_unit_id(next_unit_id_++);
      TrainUnit* t = u.mutable_train();
      t->set_new_model_version(model_version_ + 1);
      const double replay = spec_.curriculum().replay_fraction();
      for (int64_t i = 0; i < chunk; ++i) {
        // The coin is drawn for every SCoE episode, so the stream's position
        // depends only on the episode count.
        if (ga_mode_ && curriculum_rng_.Bernoulli(replay)) {
          t->add_scenarios(population_[replay_position_ + train_replays_++]);
        } else {
          t->add_scenarios(space_->Sample(train_rng_).Mask());
        }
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
    case Phase::kScore:
      EnterScore();
      break;
    case Phase::kDone:
      break;
    case Phase::kCertify:
      QueueCertify();
      break;
    case Phase::kAudit:
      QueueAudit();
      break;
  }
}

void Coordinator::Advance() {
  while (phase_ != Phase::kDone && status_.ok() && ready_.empty() &&
         pending_.empty()) {
    FinishPhase();
  }
}

void Coordinator::NextAfterTraining() {
  if (kind_ != CurriculumKind::kGa) {
    Enter(episodes_ >= spec_.episodes() ? Phase::kFinal : Phase::kScore);
    return;
  }
  if (ga_mode_ && round_position_ > 0 &&
      (RoundDone() || episodes_ >= spec_.episodes())) {
    EndRound();
  }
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
      if (scoe_mode_) {
        const Diversity d = MeasureDiversity(population_);
        p.set_distinct(d.distinct);
        p.set_mean_distance(d.mean_distance);
      }
      curve_.push_back(p);
      if (CertifyDue()) {
        Enter(Phase::kCertify);
      } else {
        AfterSnapshot();
      }
      break;
    }
    case Phase::kCertify:
      FinishCertify(secs);
      AfterSnapshot();
      break;
    case Phase::kAudit:
      FinishAudit(secs);
      NextAfterTraining();
      break;
    case Phase::kTrain:
      time_.set_train_seconds(time_.train_seconds() + secs);
      if (kind_ != CurriculumKind::kGa) FinishChunk();
      if (episodes_ % spec_.eval().snapshot_every() == 0 ||
          episodes_ >= spec_.episodes()) {
        Enter(Phase::kSnapshot);
      } else {
        NextAfterTraining();
      }
      break;
    case Phase::kReevaluate:
      time_.set_reevaluate_seconds(time_.reevaluate_seconds() + secs);
      if (!FitnessOf(population_, &fitness_)) return;
      generation_ = 0;
      if (spec_.ga().generations() == 0) {
        StartRound();
        Enter(Phase::kTrain);
      } else {
        Enter(Phase::kGeneration);
      }
      break;
    case Phase::kGeneration: {
      time_.set_generation_seconds(time_.generation_seconds() + secs);
      std::vector<uint64_t> all = population_;
      all.insert(all.end(), candidates_.begin(), candidates_.end());
      std::vector<int> fit;
      if (!FitnessOf(candidates_, &fit)) return;
      fit.insert(fit.begin(), fitness_.begin(), fitness_.end());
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
        StartRound();
        Enter(Phase::kTrain);
      } else {
        Enter(Phase::kGeneration);
      }
      break;
    }
    case Phase::kFinal: {
      time_.set_reevaluate_seconds(time_.reevaluate_seconds() + secs);
      if (scoe_mode_) {
        if (!FitnessOf(population_, &fitness_)) return;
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
          s.set_score(cache_.at(population_[i]).score());
          hardest_.push_back(s);
        }
      }
      Enter(Phase::kDone);
      break;
    }
    case Phase::kScore:
      time_.set_reevaluate_seconds(time_.reevaluate_seconds() + secs);
      FinishScore();
      break;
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
    const ScoreBounds bounds = ScoreBoundsOf(layout_);
    const int64_t max_score = bounds.hi, min_score = bounds.lo;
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
    const EvalResult& er = r.eval();
    const int n = e.scenarios_size();
    if ((e.rollouts() > 0 ? er.rollout_successes_size() != n
                          : er.rollout_successes_size() != 0) ||
        (e.value_terms()
             ? er.pvl_size() != n || er.mean_value_size() != n ||
                   er.greedy_return_size() != n
             : er.pvl_size() + er.mean_value_size() + er.greedy_return_size() !=
                   0)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", r.unit_id(), ": the score terms (",
          er.rollout_successes_size(), " rollout counts, ", er.pvl_size(),
          " pvl) do not match the unit's ", n, " scenarios and its request"));
    }
    for (int i = 0; i < er.rollout_successes_size(); ++i) {
      if (er.rollout_successes(i) < 0 ||
          er.rollout_successes(i) > e.rollouts()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "unit ", r.unit_id(), ": rollout_successes ", i, " is ",
            er.rollout_successes(i), " (allowed 0..", e.rollouts(), ")"));
      }
    }
    for (int i = 0; i < er.pvl_size(); ++i) {
      if (!(er.pvl(i) >= 0) || !std::isfinite(er.pvl(i)) ||
          !std::isfinite(er.mean_value(i)) ||
          !std::isfinite(er.greedy_return(i))) {
        return absl::InvalidArgumentError(
            absl::StrCat("unit ", r.unit_id(), ": value terms of scenario ", i,
                         " are not finite (or pvl is negative)"));
      }
    }
    if (phase_ == Phase::kCertify) {
      if (auto s = CompleteCertify(r.unit_id(), r.eval()); !s.ok()) return s;
    } else if (phase_ == Phase::kAudit) {
      CompleteAudit(e, er);
    } else {
      for (int i = 0; i < n; ++i) {
        if (cache_.insert_or_assign(e.scenarios(i), r.eval().outcomes(i))
                .second) {
          cache_order_.push_back(e.scenarios(i));
        }
      }
      if (phase_ == Phase::kScore) {
        for (int i = 0; i < n; ++i) {
          ScoreInputs& in = terms_[e.scenarios(i)];
          in.outcome = er.outcomes(i);
          in.rollouts = e.rollouts();
          if (e.rollouts() > 0) in.rollout_successes = er.rollout_successes(i);
          if (e.value_terms()) {
            in.pvl = er.pvl(i);
            in.mean_value = er.mean_value(i);
            in.greedy_return = er.greedy_return(i);
          }
        }
      }
      time_.set_evaluations(time_.evaluations() + e.scenarios_size());
      time_.set_loop_cuts(time_.loop_cuts() + r.eval().loop_cuts());
    }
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
    if (ga_mode_) {
      round_position_ += t.scenarios_size();
      replay_position_ += train_replays_;
    }
    for (const auto& e : r.train().episodes()) train_episodes_.push_back(e);
  }
  pending_.erase(it);
  Advance();
  return absl::OkStatus();
}

// ---- Certify during training (eval.certify_every) ----

bool Coordinator::CertifyDue() const {
  const int64_t every = spec_.eval().certify_every();
  return every > 0 && (episodes_ % every == 0 || episodes_ >= spec_.episodes());
}

void Coordinator::QueueCertify() {
  const EvalProtocol& ev = spec_.eval();
  std::vector<CertifyRange> plan = PlanCertifyUnits(
      whole_space_->masks.size(),
      ev.has_certify_unit_size() ? ev.certify_unit_size() : kCertifyUnitSize);
  certify_unit_of_.clear();
  for (size_t k = 0; k < plan.size(); ++k) {
    WorkUnit u;
    u.set_unit_id(next_unit_id_++);
    *u.mutable_eval() =
        MakeCertifyUnit(whole_space_->masks, plan[k], model_version_);
    certify_unit_of_[u.unit_id()] = static_cast<int>(k);
    ready_.push_back(std::move(u));
  }
  certify_ = std::make_unique<CertifyReducer>(whole_space_->masks.size(),
                                              std::move(plan));
}

absl::Status Coordinator::CompleteCertify(int64_t unit_id,
                                          const EvalResult& result) {
  auto it = certify_unit_of_.find(unit_id);
  if (it == certify_unit_of_.end()) {
    return absl::InternalError(
        absl::StrCat("unit ", unit_id, " is not a certify unit"));
  }
  return certify_->Add(it->second, result);
}

void Coordinator::FinishCertify(double seconds) {
  const CertifyReport r = certify_->Report(layout_, whole_space_->masks,
                                           whole_space_->optima, /*worst=*/0);
  last_certify_ = r;
  last_certify_.set_model_version(model_version_);
  last_certify_.set_model_episodes(episodes_);
  // The atlas plays the worst failures again with the certified model: a
  // bounded cost (kAtlasWorst short episodes) beside the space's reduction.
  if (auto net = NetworkFromModel(model_, layout_); net.ok()) {
    *last_certify_.mutable_atlas() = BuildFailureAtlas(
        layout_, *net, whole_space_->masks, whole_space_->optima,
        certify_->outcomes(), kAtlasWorst);
  }
  CurvePoint& p = curve_.back();
  p.set_whole_space_success_rate(r.success_rate());
  p.set_whole_space_failed(r.failed());
  p.set_whole_space_mean_score(r.score().mean());
  p.set_whole_space_mean_gap(r.gap().mean());
  p.set_whole_space_loop_cuts(r.loop_cuts());
  p.set_whole_space_seconds(seconds);
  if (spec_.eval().audit_every() > 0 && scoe_mode_) {
    RecordWorst1(certify_->outcomes());
  }
  certify_.reset();
  certify_unit_of_.clear();
}

}  // namespace scoe
