#include "common/evolution/job_state.h"

#include <algorithm>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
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

JobState::JobState(const JobSpec& spec, const FactoryLayout& layout)
    : spec(spec),
      layout(layout),
      levels(this->layout, spec.ga(),
             spec.eval().sealed_split() ? std::optional<Half>(Half::kTraining)
                                        : std::nullopt) {}

void JobState::EmitEvalUnits(const std::vector<uint64_t>& todo,
                             const std::function<void(EvalUnit*)>& ask) {
  const size_t unit = spec.eval_unit_size();
  for (size_t i = 0; i < todo.size(); i += unit) {
    WorkUnit u;
    u.set_unit_id(next_unit_id++);
    EvalUnit* e = u.mutable_eval();
    e->set_model_version(model_version);
    for (size_t j = i; j < std::min(todo.size(), i + unit); ++j)
      e->add_scenarios(todo[j]);
    if (ask) ask(e);
    ready.push_back(std::move(u));
  }
}

void JobState::Evaluate(const std::vector<uint64_t>& masks) {
  cache.UseVersion(model_version);
  absl::flat_hash_set<uint64_t> queued;
  std::vector<uint64_t> todo;
  for (uint64_t m : masks) {
    if (!cache.Contains(m) && queued.insert(m).second) {
      todo.push_back(m);
    } else {
      time.set_cache_hits(time.cache_hits() + 1);
    }
  }
  EmitEvalUnits(todo, nullptr);
}

void JobState::AcceptEval(const EvalUnit& e, const EvalResult& r, bool terms) {
  const int n = e.scenarios_size();
  for (int i = 0; i < n; ++i) cache.Put(e.scenarios(i), r.outcomes(i));
  if (terms) {
    for (int i = 0; i < n; ++i) {
      ScoreInputs& in = cache.MutableTerms(e.scenarios(i));
      in.outcome = r.outcomes(i);
      in.rollouts = e.rollouts();
      if (e.rollouts() > 0) in.rollout_successes = r.rollout_successes(i);
      if (e.value_terms()) {
        in.pvl = r.pvl(i);
        in.mean_value = r.mean_value(i);
        in.greedy_return = r.greedy_return(i);
      }
    }
  }
  time.set_evaluations(time.evaluations() + n);
  time.set_loop_cuts(time.loop_cuts() + r.loop_cuts());
}

bool JobState::FitnessOf(const std::vector<uint64_t>& masks,
                         std::vector<int>* out) {
  out->clear();
  for (uint64_t m : masks) {
    int optimum = 0;
    if (optima != nullptr) {
      auto o = optima->Get(m);
      if (!o.ok()) {
        status = absl::FailedPreconditionError(absl::StrCat(
            "ga.fitness '", fitness_fn->name(),
            "' needs the exact optimum of "
            "every scenario the GA meets, and scenario ",
            levels.Format(m), " has none: ", o.status().message(),
            " (raise layout.max_steps, or use ga.fitness 'score')"));
        return false;
      }
      optimum = *o;
    }
    out->push_back(fitness_fn->Of(cache.Outcome(m), optimum));
  }
  return true;
}

void JobState::SetModelFromLearner() {
  auto m = std::make_shared<Model>();
  m->set_version(model_version);
  *m->mutable_network() = learner->config().network();
  *m->mutable_layout() = learner->layout();
  // A dueling head is folded into a plain output layer, as ExportModel does.
  ExportParams(learner->config(), learner->online(), m->mutable_params());
  m->set_episodes(learner->episodes());
  model = std::move(m);
}

void JobState::SetModel(const Model& m) {
  model = std::make_shared<const Model>(m);
  model_version = m.version();
  episodes = m.episodes();
}

int64_t JobState::EpisodesToSnapshot() const {
  const int64_t every = spec.eval().snapshot_every();
  return std::min(every - episodes % every, spec.episodes() - episodes);
}

void JobState::MarkEntry() {
  entry_ga_rng_ = ga_rng;
  entry_train_rng_ = train_rng;
  entry_curriculum_rng_ = curriculum_rng;
  entry_next_unit_id_ = next_unit_id;
  entry_time_ = time;
  cache.MarkEntry();
}

void JobState::Save(JobCheckpoint* out, bool with_learner) const {
  *out->mutable_spec() = spec;
  out->set_episodes(episodes);
  out->set_model_version(model_version);
  out->set_next_unit_id(entry_next_unit_id_);
  out->mutable_population()->Add(members.begin(), members.end());
  out->mutable_fitness()->Add(fitness.begin(), fitness.end());
  SaveRng(entry_ga_rng_, out->mutable_ga_rng());
  SaveRng(entry_train_rng_, out->mutable_train_rng());
  SaveRng(entry_curriculum_rng_, out->mutable_curriculum_rng());
  for (const auto& p : curve) *out->add_curve() = p;
  for (const auto& r : rounds) *out->add_rounds() = r;
  for (const auto& h : hardest) *out->add_hardest() = h;
  *out->mutable_time() = entry_time_;
  cache.Save(out);
  for (const auto& e : train_episodes) *out->add_train_episodes() = e;
  if (with_learner) *out->mutable_learner() = *learner;
}

absl::Status JobState::Restore(const JobCheckpoint& cp) {
  episodes = cp.episodes();
  model_version = cp.model_version();
  next_unit_id = cp.next_unit_id();
  members.assign(cp.population().begin(), cp.population().end());
  fitness.assign(cp.fitness().begin(), cp.fitness().end());
  ga_rng = LoadRng(cp.ga_rng());
  train_rng = LoadRng(cp.train_rng());
  // A checkpoint from before curricula existed resolves to replay fraction
  // 1, where the stream decides nothing.
  curriculum_rng = cp.has_curriculum_rng()
                       ? LoadRng(cp.curriculum_rng())
                       : Rng::Derive(spec.seed(), "curriculum");
  curve.assign(cp.curve().begin(), cp.curve().end());
  rounds.assign(cp.rounds().begin(), cp.rounds().end());
  hardest.assign(cp.hardest().begin(), cp.hardest().end());
  time = cp.time();
  if (auto s = cache.Restore(cp); !s.ok()) return s;
  train_episodes.assign(cp.train_episodes().begin(), cp.train_episodes().end());
  learner = std::make_shared<const LearnerState>(cp.learner());
  return absl::OkStatus();
}

}  // namespace scoe
