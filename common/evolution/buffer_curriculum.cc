#include "common/evolution/buffer_curriculum.h"

#include <algorithm>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/evolution/ga.h"

namespace scoe {

BufferCurriculum::BufferCurriculum(const JobSpec& spec, const char* rng_stream)
    : config_(spec.curriculum()),
      score_kind_(*ParseScore(spec.curriculum().score(), "curriculum.score")),
      rng_stream_(rng_stream),
      score_(this) {}

void BufferCurriculum::Start(JobState& job) {
  state_.set_last_refresh(-1);
  SaveRng(Rng::Derive(job.spec.seed(), rng_stream_), state_.mutable_rng());
}

absl::Status BufferCurriculum::Restore(const JobCheckpoint& cp, JobState& job) {
  state_ = cp.curriculum_state();
  if (!cp.has_curriculum_state() || !state_.has_rng()) {
    return absl::InvalidArgumentError(
        "checkpoint.curriculum_state: missing (the job's curriculum.kind "
        "needs it)");
  }
  SyncMembers(job);
  return absl::OkStatus();
}

void BufferCurriculum::Save(JobCheckpoint* out) const {
  *out->mutable_curriculum_state() = entry_state_;
}

void BufferCurriculum::SyncMembers(JobState& job) const {
  job.members.clear();
  for (const CurriculumLevel& l : state_.buffer())
    job.members.push_back(l.scenario());
}

int64_t BufferCurriculum::NextChunk(const JobState& job) const {
  return std::max<int64_t>(
      std::min<int64_t>(job.EpisodesToSnapshot(), config_.chunk_episodes()), 1);
}

void BufferCurriculum::FillTraining(JobState& job, TrainUnit* t) {
  t->mutable_scenarios()->CopyFrom(state_.next_train());
}

void BufferCurriculum::ChunkDone(JobState& job) {
  const int n = state_.next_train_size();
  const Diversity d = MeasureDiversity(job.members);
  RoundPoint r;
  r.set_round(static_cast<int>(job.rounds.size()));
  r.set_first_episode(job.episodes - n);
  r.set_episodes(n);
  r.set_replayed(state_.next_replayed());
  r.set_distinct(d.distinct);
  r.set_mean_distance(d.mean_distance);
  job.rounds.push_back(r);
  if (rescores()) {
    // Each distinct level is rescored once after the chunk (however often it
    // was replayed in it).
    absl::flat_hash_set<uint64_t> seen;
    for (uint64_t m : state_.next_train()) {
      if (seen.insert(m).second) state_.add_to_rescore(m);
    }
  }
  state_.clear_next_train();
  state_.set_next_replayed(0);
}

void BufferCurriculum::QueueScoring(JobState& job,
                                    const std::vector<uint64_t>& levels) {
  job.cache.UseTermsVersion(job.model_version);
  absl::flat_hash_set<uint64_t> queued;
  std::vector<uint64_t> todo;
  for (uint64_t m : levels) {
    if (job.cache.HasTerms(m) || !queued.insert(m).second) {
      job.time.set_cache_hits(job.time.cache_hits() + 1);
    } else {
      todo.push_back(m);
    }
  }
  // The rollouts' seed is a function of the job and the model version, and
  // each scenario's streams of (seed, scenario): the terms do not depend on
  // how the scenarios are cut into units.
  const uint64_t rollout_seed =
      Rng::Derive(job.spec.seed(), "rollouts",
                  static_cast<uint64_t>(job.model_version))
          .Next();
  job.EmitEvalUnits(todo, [&](EvalUnit* e) {
    RequestScoreTerms(score_kind_, config_, job.spec.dqn(), rollout_seed, e);
  });
}

bool BufferCurriculum::ScoreOf(JobState& job, uint64_t level, double* score,
                               double* ret) {
  ScoreInputs in = job.cache.Terms(level);
  if (NeedsOptimum(score_kind_)) {
    auto o = job.optima->Get(level);
    if (!o.ok()) {
      job.status = absl::FailedPreconditionError(absl::StrCat(
          "curriculum.score 'regret' needs the exact optimum of every "
          "scenario the curriculum scores, and scenario ",
          job.levels.Format(level), " has none: ", o.status().message(),
          " (raise layout.max_steps, or use another curriculum.score)"));
      return false;
    }
    in.optimum = *o;
  }
  in.max_return = in.greedy_return;
  const int at = FindLevel(state_, level);
  if (at >= 0)
    in.max_return = std::max(in.max_return, state_.buffer(at).max_return());
  *score = scoe::ScoreOf(score_kind_, in);
  *ret = in.max_return;
  return true;
}

void BufferCurriculum::ScorePhase::Enter(JobState& job) {
  c_->draw_ = Draw();
  c_->DrawScoring(job, &c_->draw_);
  const Draw& d = c_->draw_;
  std::vector<uint64_t> all = d.rescore;
  all.insert(all.end(), d.edits.begin(), d.edits.end());
  all.insert(all.end(), d.fresh.begin(), d.fresh.end());
  c_->QueueScoring(job, all);
}

void BufferCurriculum::ScorePhase::Finish(JobState& job, double seconds) {
  job.time.set_reevaluate_seconds(job.time.reevaluate_seconds() + seconds);
  job.cache.UseTermsVersion(job.model_version);
  c_->state_.clear_next_train();
  c_->state_.set_next_replayed(0);
  Phase next = Phase::kTrain;
  if (!c_->Update(job, c_->draw_, &next)) return;
  c_->SyncMembers(job);
  c_->after_score_ = next;
}

}  // namespace scoe
