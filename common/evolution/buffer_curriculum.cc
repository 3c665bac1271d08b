#include "common/evolution/buffer_curriculum.h"

#include <algorithm>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/field_checker.h"
#include "common/evolution/ga.h"

namespace scoe {

// plr, accel and sfl: their defaults and ranges (one function: the three
// share most fields, and each refuses the others' by name).
absl::Status ResolveBufferCurriculum(const std::string& mode, Curriculum* cur) {
  if (mode != "scoe") {
    return absl::InvalidArgumentError(absl::StrCat(
        "curriculum.kind: '", cur->kind(), "' needs mode scoe (mode ", mode,
        " trains on fresh random scenarios only)"));
  }
  const bool plr = cur->kind() != "sfl";
  const bool sfl = cur->kind() == "sfl";
  const bool accel = cur->kind() == "accel";
  FieldChecker check;
  auto only = [&](bool allowed, bool set, const char* field, const char* who) {
    if (!allowed && set) {
      check.Add(absl::InvalidArgumentError(
          absl::StrCat("curriculum.", field, ": only for curriculum.kind ", who,
                       " (this job's kind is ", cur->kind(), ")")));
    }
  };
  only(plr, cur->has_buffer_size(), "buffer_size", "plr or accel");
  only(plr, cur->has_temperature(), "temperature", "plr or accel");
  only(plr, cur->has_staleness(), "staleness", "plr or accel");
  only(plr, cur->has_replay_prob(), "replay_prob", "plr or accel");
  only(plr, cur->has_min_fill(), "min_fill", "plr or accel");
  only(accel, cur->has_edits(), "edits", "accel");
  only(sfl, cur->has_sfl_refresh_every(), "sfl_refresh_every", "sfl");
  only(sfl, cur->has_sfl_samples(), "sfl_samples", "sfl");
  only(sfl, cur->has_sfl_keep(), "sfl_keep", "sfl");
  only(sfl, cur->has_sfl_buffer_fraction(), "sfl_buffer_fraction", "sfl");
  only(false, HasCounterexampleFields(*cur), "cex_*", "counterexample");
  if (!check.status().ok()) return check.status();
  // replay_fraction and population_share are the GA's (a preset may set
  // them); plr, accel and sfl ignore them.
  if (!cur->has_score()) cur->set_score(sfl ? "learnability" : "pvl");
  if (auto k = ParseScore(cur->score(), "curriculum.score"); !k.ok())
    return k.status();
  if (!cur->has_chunk_episodes()) cur->set_chunk_episodes(50);
  if (!cur->has_rollouts()) cur->set_rollouts(8);
  if (!cur->has_rollout_epsilon()) cur->set_rollout_epsilon(0.1);
  if (plr) {
    if (!cur->has_buffer_size()) cur->set_buffer_size(500);
    if (!cur->has_temperature()) cur->set_temperature(0.3);
    if (!cur->has_staleness()) cur->set_staleness(0.3);
    if (!cur->has_replay_prob()) cur->set_replay_prob(0.8);
    if (!cur->has_min_fill()) cur->set_min_fill(0.5);
  }
  if (accel && !cur->has_edits()) cur->set_edits(1);
  if (sfl) {
    if (!cur->has_sfl_refresh_every()) cur->set_sfl_refresh_every(250);
    if (!cur->has_sfl_samples()) cur->set_sfl_samples(2000);
    if (!cur->has_sfl_keep())
      cur->set_sfl_keep(std::min(200, cur->sfl_samples()));
    if (!cur->has_sfl_buffer_fraction()) cur->set_sfl_buffer_fraction(0.5);
  }
  check.Range("curriculum.chunk_episodes", cur->chunk_episodes(), 1, 100000);
  check.Range("curriculum.rollouts", cur->rollouts(), 1, 1000);
  check.Range("curriculum.rollout_epsilon", cur->rollout_epsilon(), 0, 1);
  if (plr) {
    check.Range("curriculum.buffer_size", cur->buffer_size(), 1, 100000);
    if (!(cur->temperature() > 0 && cur->temperature() <= 100)) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "curriculum.temperature: %g is out of range (allowed more than 0, "
          "up to 100)",
          cur->temperature())));
    }
    check.Range("curriculum.staleness", cur->staleness(), 0, 1);
    if (!(cur->replay_prob() > 0 && cur->replay_prob() <= 1)) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "curriculum.replay_prob: %g is out of range (allowed more than 0, "
          "up to 1)",
          cur->replay_prob())));
    }
    if (!(cur->min_fill() > 0 && cur->min_fill() <= 1)) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "curriculum.min_fill: %g is out of range (allowed more than 0, up "
          "to 1)",
          cur->min_fill())));
    }
  }
  if (accel) check.Range("curriculum.edits", cur->edits(), 1, 100);
  if (sfl) {
    check.Range("curriculum.sfl_refresh_every", cur->sfl_refresh_every(), 1,
                1e7);
    check.Range("curriculum.sfl_samples", cur->sfl_samples(), 1, 1000000);
    check.Range("curriculum.sfl_keep", cur->sfl_keep(), 1,
                std::max(1, cur->sfl_samples()));
    check.Range("curriculum.sfl_buffer_fraction", cur->sfl_buffer_fraction(), 0,
                1);
  }
  return check.status();
}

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
