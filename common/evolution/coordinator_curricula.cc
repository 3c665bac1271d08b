// The coordinator's plr, accel and sfl curricula (curriculum.kind): the
// kScore phase and the training chunks it decides. The buffer rules are in
// common/evolution/curriculum.h; docs/coevolution.md, "Curricula", gives the
// algorithms as this file runs them.
#include <algorithm>
#include <cmath>
#include <limits>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/evolution/coordinator.h"

namespace scoe {

// Defined in coordinator.cc.
void SaveRng(const Rng& rng, RngState* out);
Rng LoadRng(const RngState& r);

void Coordinator::SyncPopulation() {
  population_.clear();
  for (const CurriculumLevel& l : cur_.buffer())
    population_.push_back(l.scenario());
}

int64_t Coordinator::NextChunk() const {
  const int64_t every = spec_.eval().snapshot_every();
  int64_t chunk = std::min<int64_t>(
      {every - episodes_ % every, spec_.episodes() - episodes_,
       static_cast<int64_t>(spec_.curriculum().chunk_episodes())});
  if (kind_ == CurriculumKind::kSfl) {
    chunk = std::min<int64_t>(
        chunk, cur_.last_refresh() + spec_.curriculum().sfl_refresh_every() -
                   episodes_);
  }
  return std::max<int64_t>(chunk, 1);
}

void Coordinator::QueueScoring(const std::vector<uint64_t>& masks) {
  if (terms_version_ != model_version_) {
    terms_.clear();
    terms_version_ = model_version_;
  }
  absl::flat_hash_set<uint64_t> queued;
  std::vector<uint64_t> todo;
  for (uint64_t m : masks) {
    if (terms_.contains(m) || !queued.insert(m).second) {
      time_.set_cache_hits(time_.cache_hits() + 1);
    } else {
      todo.push_back(m);
    }
  }
  // The rollouts' seed is a function of the job and the model version, and
  // each scenario's streams of (seed, scenario): the terms do not depend on
  // how the scenarios are cut into units.
  const uint64_t rollout_seed =
      Rng::Derive(spec_.seed(), "rollouts",
                  static_cast<uint64_t>(model_version_))
          .Next();
  EmitEvalUnits(todo, [&](EvalUnit* e) {
    RequestScoreTerms(score_kind_, spec_.curriculum(), spec_.dqn(),
                      rollout_seed, e);
  });
}

bool Coordinator::CurriculumScore(uint64_t mask, double* score, double* ret) {
  ScoreInputs in = terms_.at(mask);
  if (NeedsOptimum(score_kind_)) {
    auto o = optima_->Get(mask);
    if (!o.ok()) {
      status_ = absl::FailedPreconditionError(absl::StrCat(
          "curriculum.score 'regret' needs the exact optimum of every "
          "scenario the curriculum scores, and scenario ",
          FormatScenario(layout_, ScenarioFromMask(mask)),
          " has none: ", o.status().message(),
          " (raise layout.max_steps, or use another curriculum.score)"));
      return false;
    }
    in.optimum = *o;
  }
  in.max_return = in.greedy_return;
  const int at = FindLevel(cur_, mask);
  if (at >= 0)
    in.max_return = std::max(in.max_return, cur_.buffer(at).max_return());
  *score = ScoreOf(score_kind_, in);
  *ret = in.max_return;
  return true;
}

void Coordinator::EnterScore() {
  score_rescore_.clear();
  score_edits_.clear();
  score_fresh_.clear();
  score_replays_ = 0;
  const Curriculum& cfg = spec_.curriculum();
  if (kind_ == CurriculumKind::kSfl) {
    if (cur_.last_refresh() < 0 ||
        episodes_ - cur_.last_refresh() >= cfg.sfl_refresh_every()) {
      Rng rng = LoadRng(cur_.rng());
      for (int i = 0; i < cfg.sfl_samples(); ++i)
        score_fresh_.push_back(space_->Sample(rng).Mask());
      SaveRng(rng, cur_.mutable_rng());
    }
  } else {
    score_rescore_.assign(cur_.to_rescore().begin(), cur_.to_rescore().end());
    if (kind_ == CurriculumKind::kAccel) {
      Rng rng = LoadRng(cur_.rng());
      for (uint64_t m : score_rescore_) {
        Scenario s = ScenarioFromMask(m);
        for (int k = 0; k < cfg.edits(); ++k) ops_->Mutate(s, rng);
        if (s.Mask() != m) score_edits_.push_back(s.Mask());
      }
      SaveRng(rng, cur_.mutable_rng());
    }
    if (cur_.decisions() == 0) {
      // The first fill: min_fill of the buffer in fresh levels, nothing
      // replayed yet.
      const int n = std::max(
          1, static_cast<int>(std::ceil(cfg.min_fill() * cfg.buffer_size())));
      for (int i = 0; i < n; ++i)
        score_fresh_.push_back(space_->Sample(train_rng_).Mask());
    } else {
      // One coin per decision until the chunk has its replays; the fresh
      // levels are scored, never trained on (PLR-perp).
      const int64_t chunk = NextChunk();
      while (score_replays_ < chunk) {
        if (curriculum_rng_.Bernoulli(cfg.replay_prob())) {
          ++score_replays_;
        } else {
          score_fresh_.push_back(space_->Sample(train_rng_).Mask());
        }
      }
    }
  }
  std::vector<uint64_t> all = score_rescore_;
  all.insert(all.end(), score_edits_.begin(), score_edits_.end());
  all.insert(all.end(), score_fresh_.begin(), score_fresh_.end());
  QueueScoring(all);
}

void Coordinator::FinishScore() {
  const Curriculum& cfg = spec_.curriculum();
  if (terms_version_ != model_version_) {
    terms_.clear();
    terms_version_ = model_version_;
  }
  cur_.clear_next_train();
  cur_.set_next_replayed(0);
  if (kind_ == CurriculumKind::kSfl) {
    if (!score_fresh_.empty()) {
      // The buffer is replaced: a sample's R_max is its own return.
      cur_.clear_buffer();
      std::vector<double> scores;
      for (uint64_t m : score_fresh_) {
        double score = 0, ret = 0;
        if (!CurriculumScore(m, &score, &ret)) return;
        scores.push_back(score);
      }
      for (CurriculumLevel& l :
           TopLevels(score_fresh_, scores, cfg.sfl_keep())) {
        *cur_.add_buffer() = std::move(l);
      }
      cur_.set_last_refresh(episodes_);
    }
    const int64_t chunk = NextChunk();
    int replayed = 0;
    for (int64_t i = 0; i < chunk; ++i) {
      if (curriculum_rng_.Bernoulli(cfg.sfl_buffer_fraction()) &&
          cur_.buffer_size() > 0) {
        cur_.add_next_train(
            cur_.buffer(curriculum_rng_.Uniform(cur_.buffer_size()))
                .scenario());
        ++replayed;
      } else {
        cur_.add_next_train(space_->Sample(train_rng_).Mask());
      }
    }
    cur_.set_next_replayed(replayed);
    SyncPopulation();
    Enter(Phase::kTrain);
    return;
  }
  // plr / accel: rescored levels first, then edits, then fresh levels (each
  // fresh level is one decision of the staleness clock), then the replays.
  for (uint64_t m : score_rescore_) {
    const int at = FindLevel(cur_, m);
    if (at < 0) continue;  // replaced since it was replayed
    double score = 0, ret = 0;
    if (!CurriculumScore(m, &score, &ret)) return;
    cur_.mutable_buffer(at)->set_score(score);
    cur_.mutable_buffer(at)->set_max_return(ret);
  }
  int64_t clock = cur_.decisions();
  for (uint64_t m : score_edits_) {
    double score = 0, ret = 0;
    if (!CurriculumScore(m, &score, &ret)) return;
    InsertLevel(&cur_, cfg.buffer_size(), m, score, ret, clock);
  }
  for (uint64_t m : score_fresh_) {
    double score = 0, ret = 0;
    if (!CurriculumScore(m, &score, &ret)) return;
    InsertLevel(&cur_, cfg.buffer_size(), m, score, ret, clock);
    ++clock;
  }
  cur_.clear_to_rescore();
  for (int r = 0; r < score_replays_; ++r) {
    cur_.set_decisions(clock);
    const std::vector<double> p =
        ReplayDistribution(cur_, cfg.temperature(), cfg.staleness());
    const int i = SampleIndex(p, curriculum_rng_);
    cur_.add_next_train(cur_.buffer(i).scenario());
    cur_.mutable_buffer(i)->set_last_sampled(clock);
    ++clock;
  }
  cur_.set_decisions(clock);
  cur_.set_next_replayed(score_replays_);
  SyncPopulation();
  // The first fill trains nothing: the next scoring phase draws the chunk.
  Enter(score_replays_ > 0 ? Phase::kTrain : Phase::kScore);
}

void Coordinator::FinishChunk() {
  const int n = cur_.next_train_size();
  const Diversity d = MeasureDiversity(population_);
  RoundPoint r;
  r.set_round(static_cast<int>(rounds_.size()));
  r.set_first_episode(episodes_ - n);
  r.set_episodes(n);
  r.set_replayed(cur_.next_replayed());
  r.set_distinct(d.distinct);
  r.set_mean_distance(d.mean_distance);
  rounds_.push_back(r);
  if (kind_ != CurriculumKind::kSfl) {
    // Each distinct level is rescored once after the chunk (however often it
    // was replayed in it).
    absl::flat_hash_set<uint64_t> seen;
    for (uint64_t m : cur_.next_train()) {
      if (seen.insert(m).second) cur_.add_to_rescore(m);
    }
  }
  cur_.clear_next_train();
  cur_.set_next_replayed(0);
}

}  // namespace scoe
