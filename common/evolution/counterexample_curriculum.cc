// The counterexample curriculum (curriculum.kind "counterexample"; docs/
// coevolution.md, "The counterexample curriculum"): the job certifies its
// own agent and trains on what certification finds. At 0 and every
// cex_pass_every training episodes a pass plays every level the job may
// train on (the training half with eval.sealed_split) in certify units over
// the evaluators; between passes, before every chunk, a re-check plays the
// buffer's levels and cex_fresh fresh ones again. Either way the buffer
// becomes the failures (lowest score first, at most cex_max_failures) and
// the cex_near successes with the lowest scores, and each training episode
// is a failure with probability cex_failure_share, a near failure with
// cex_near_share, else a fresh level.
//
// Draws: the episode's coin and the buffer pick from the job's curriculum
// stream, fresh training levels from its train stream, the re-checks' fresh
// levels from the curriculum's own "counterexample" stream (saved in
// CurriculumState.rng). The buffer is rebuilt only when a pass or a re-check
// finishes, so a checkpoint (the state at a phase's start) re-issues the
// same units.
#include <algorithm>
#include <memory>
#include <numeric>
#include <optional>
#include <vector>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/field_checker.h"
#include "common/eval/certify_units.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/ga.h"

namespace scoe {
namespace {

// One played level: what the buffer is rebuilt from.
struct Played {
  uint64_t level;
  int score;
  bool success;
};

class CounterexampleCurriculum final : public LevelCurriculum {
 public:
  explicit CounterexampleCurriculum(const JobSpec& spec)
      : config_(spec.curriculum()), pass_(this), recheck_(this) {}

  std::vector<Phase> phases() const override {
    return {Phase::kCexPass, Phase::kCexCheck};
  }
  JobPhase* GetPhase(Phase p) override {
    if (p == Phase::kCexPass) return &pass_;
    if (p == Phase::kCexCheck) return &recheck_;
    return nullptr;
  }
  Phase After(Phase, JobState&) override { return Phase::kTrain; }
  Phase AfterTraining(JobState& job) override {
    if (job.episodes >= job.spec.episodes()) return Phase::kFinal;
    if (PassDue(job)) return Phase::kCexPass;
    return Phase::kCexCheck;
  }

  void Start(JobState& job) override {
    state_.set_last_refresh(-1);
    SaveRng(Rng::Derive(job.spec.seed(), "counterexample"),
            state_.mutable_rng());
  }
  absl::Status Restore(const JobCheckpoint& cp, JobState& job) override {
    if (!cp.has_curriculum_state() || !cp.curriculum_state().has_rng()) {
      return absl::InvalidArgumentError(
          "checkpoint.curriculum_state: missing (curriculum.kind "
          "counterexample needs it)");
    }
    state_ = cp.curriculum_state();
    for (const CurriculumLevel& l : state_.buffer()) {
      if (!job.levels.IsValid(l.scenario())) {
        return absl::InvalidArgumentError(
            absl::StrCat("checkpoint.curriculum_state: buffer level ",
                         job.levels.Format(l.scenario()),
                         " is not a level this job may train on"));
      }
    }
    SyncMembers(job);
    return absl::OkStatus();
  }
  void MarkEntry() override { entry_state_ = state_; }
  void Save(JobCheckpoint* out) const override {
    *out->mutable_curriculum_state() = entry_state_;
  }

  void FillTraining(JobState& job, TrainUnit* t) override {
    int64_t chunk =
        std::min<int64_t>(job.EpisodesToSnapshot(), config_.chunk_episodes());
    // A pass falls on a multiple of cex_pass_every.
    if (state_.last_refresh() >= 0) {
      chunk =
          std::min<int64_t>(chunk, state_.last_refresh() +
                                       config_.cex_pass_every() - job.episodes);
    }
    chunk = std::max<int64_t>(chunk, 1);
    std::vector<uint64_t> failures, near;
    for (const CurriculumLevel& l : state_.buffer()) {
      (l.failed() ? failures : near).push_back(l.scenario());
    }
    replayed_ = 0;
    for (int64_t i = 0; i < chunk; ++i) {
      // One coin per episode, so the stream's position depends only on the
      // episode count (and the buffer's sizes).
      const double u = job.curriculum_rng.UniformDouble();
      const std::vector<uint64_t>* from = nullptr;
      if (u < config_.cex_failure_share()) {
        from = &failures;
      } else if (u < config_.cex_failure_share() + config_.cex_near_share()) {
        from = &near;
      }
      if (from != nullptr && !from->empty()) {
        t->add_scenarios((*from)[job.curriculum_rng.Uniform(from->size())]);
        ++replayed_;
      } else {
        t->add_scenarios(job.levels.Sample(job.train_rng));
      }
    }
  }
  void ChunkDone(JobState& job) override {
    const Diversity d = MeasureDiversity(job.members);
    RoundPoint r;
    const int n = static_cast<int>(job.episodes - chunk_start_);
    r.set_round(static_cast<int>(job.rounds.size()));
    r.set_first_episode(chunk_start_);
    r.set_episodes(n);
    r.set_replayed(replayed_);
    r.set_distinct(d.distinct);
    r.set_mean_distance(d.mean_distance);
    job.rounds.push_back(r);
  }
  void Trained(JobState& job, const TrainUnit& t) override {
    chunk_start_ = job.episodes - t.scenarios_size();
  }

  const CurriculumState* buffer() const override { return &state_; }
  int round_episodes() const override { return 0; }

 private:
  bool PassDue(const JobState& job) const {
    return state_.last_refresh() < 0 ||
           job.episodes - state_.last_refresh() >= config_.cex_pass_every();
  }

  // The buffer from the levels just played: the failures, lowest score
  // first (equal scores in play order), then the near failures.
  void Rebuild(JobState& job, std::vector<Played> played) {
    std::stable_sort(
        played.begin(), played.end(),
        [](const Played& a, const Played& b) { return a.score < b.score; });
    state_.clear_buffer();
    int failures = 0;
    for (const Played& p : played) {
      if (p.success || failures >= config_.cex_max_failures()) continue;
      CurriculumLevel* l = state_.add_buffer();
      l->set_scenario(p.level);
      l->set_score(p.score);
      l->set_failed(true);
      ++failures;
    }
    int near = 0;
    for (const Played& p : played) {
      if (!p.success || near >= config_.cex_near()) continue;
      CurriculumLevel* l = state_.add_buffer();
      l->set_scenario(p.level);
      l->set_score(p.score);
      ++near;
    }
    SyncMembers(job);
  }
  void SyncMembers(JobState& job) const {
    job.members.clear();
    for (const CurriculumLevel& l : state_.buffer())
      job.members.push_back(l.scenario());
  }

  // Every level the job may train on, in certify units.
  class Pass final : public JobPhase {
   public:
    explicit Pass(CounterexampleCurriculum* c) : c_(c) {}
    void Enter(JobState& job) override {
      if (levels_ == nullptr) {
        auto all = job.levels.Enumerate();
        if (!all.ok()) {
          job.status = absl::InvalidArgumentError(absl::StrCat(
              "curriculum.kind counterexample needs an enumerable space: ",
              all.status().message()));
          return;
        }
        levels_ =
            std::make_shared<const std::vector<uint64_t>>(*std::move(all));
      }
      run_.emplace(*levels_, CertifyUnitSize(job.spec.eval()),
                   job.model_version, &job.next_unit_id, &job.ready);
    }
    absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                        JobState& job) override {
      return run_->Add(unit.unit_id(), result.eval(), "counterexample pass");
    }
    void Finish(JobState& job, double seconds) override {
      const std::vector<EpisodeOutcome>& o = run_->reducer().outcomes();
      std::vector<Played> played;
      played.reserve(o.size());
      for (size_t i = 0; i < o.size(); ++i) {
        played.push_back({(*levels_)[i], o[i].score, o[i].success});
      }
      TimeBreakdown& t = job.time;
      t.set_counterexample_seconds(t.counterexample_seconds() + seconds);
      t.set_counterexample_evaluations(t.counterexample_evaluations() +
                                       static_cast<int64_t>(o.size()));
      c_->state_.set_last_refresh(job.episodes);
      c_->Rebuild(job, std::move(played));
      run_.reset();
    }

   private:
    CounterexampleCurriculum* c_;
    std::shared_ptr<const std::vector<uint64_t>> levels_;
    std::optional<CertifyRun> run_;
  };

  // The buffer's levels and fresh ones, played again.
  class Recheck final : public EvaluationPhase {
   public:
    explicit Recheck(CounterexampleCurriculum* c) : c_(c) {}
    void Enter(JobState& job) override {
      levels_.clear();
      absl::flat_hash_set<uint64_t> seen;
      for (const CurriculumLevel& l : c_->state_.buffer()) {
        if (seen.insert(l.scenario()).second) levels_.push_back(l.scenario());
      }
      Rng rng = LoadRng(c_->state_.rng());
      for (int i = 0; i < c_->config_.cex_fresh(); ++i) {
        const uint64_t m = job.levels.Sample(rng);
        if (seen.insert(m).second) levels_.push_back(m);
      }
      SaveRng(rng, c_->state_.mutable_rng());
      job.Evaluate(levels_);
    }
    void Finish(JobState& job, double seconds) override {
      std::vector<Played> played;
      played.reserve(levels_.size());
      for (uint64_t m : levels_) {
        const EpisodeSummary& o = job.cache.Outcome(m);
        played.push_back({m, o.score(), o.success()});
      }
      TimeBreakdown& t = job.time;
      t.set_counterexample_seconds(t.counterexample_seconds() + seconds);
      c_->Rebuild(job, std::move(played));
    }

   private:
    CounterexampleCurriculum* c_;
    std::vector<uint64_t> levels_;
  };

  const Curriculum config_;
  CurriculumState state_, entry_state_;
  Pass pass_;
  Recheck recheck_;
  int replayed_ = 0;
  int64_t chunk_start_ = 0;
};

}  // namespace

bool HasCounterexampleFields(const Curriculum& c) {
  return c.has_cex_pass_every() || c.has_cex_fresh() ||
         c.has_cex_max_failures() || c.has_cex_near() ||
         c.has_cex_failure_share() || c.has_cex_near_share();
}

absl::Status ResolveCounterexampleCurriculum(const std::string& mode,
                                             Curriculum* cur) {
  if (mode != "scoe") {
    return absl::InvalidArgumentError(
        absl::StrCat("curriculum.kind: 'counterexample' needs mode scoe (mode ",
                     mode, " trains on fresh random scenarios only)"));
  }
  if (cur->has_score() || cur->has_buffer_size() || cur->has_temperature() ||
      cur->has_staleness() || cur->has_replay_prob() || cur->has_min_fill() ||
      cur->has_rollouts() || cur->has_rollout_epsilon() || cur->has_edits() ||
      cur->has_sfl_refresh_every() || cur->has_sfl_samples() ||
      cur->has_sfl_keep() || cur->has_sfl_buffer_fraction()) {
    return absl::InvalidArgumentError(
        "curriculum: score, buffer_size, temperature, staleness, replay_prob, "
        "min_fill, rollouts, rollout_epsilon, edits and sfl_* belong to "
        "curriculum.kind plr, accel or sfl (counterexample takes "
        "chunk_episodes and cex_*)");
  }
  if (!cur->has_chunk_episodes()) cur->set_chunk_episodes(50);
  if (!cur->has_cex_pass_every()) cur->set_cex_pass_every(1000);
  if (!cur->has_cex_fresh()) cur->set_cex_fresh(200);
  if (!cur->has_cex_max_failures()) cur->set_cex_max_failures(2000);
  if (!cur->has_cex_near()) cur->set_cex_near(500);
  if (!cur->has_cex_failure_share()) cur->set_cex_failure_share(0.5);
  if (!cur->has_cex_near_share()) cur->set_cex_near_share(0.25);
  FieldChecker check;
  check.Range("curriculum.chunk_episodes", cur->chunk_episodes(), 1, 100000);
  check.Range("curriculum.cex_pass_every", cur->cex_pass_every(), 1, 1e7);
  check.Range("curriculum.cex_fresh", cur->cex_fresh(), 0, 100000);
  check.Range("curriculum.cex_max_failures", cur->cex_max_failures(), 1,
              1000000);
  check.Range("curriculum.cex_near", cur->cex_near(), 0, 1000000);
  check.Range("curriculum.cex_failure_share", cur->cex_failure_share(), 0, 1);
  check.Range("curriculum.cex_near_share", cur->cex_near_share(), 0, 1);
  if (check.status().ok() &&
      cur->cex_failure_share() + cur->cex_near_share() > 1) {
    check.Add(absl::InvalidArgumentError(absl::StrFormat(
        "curriculum.cex_failure_share + cex_near_share: %g + %g is more than "
        "1 (allowed: a sum of at most 1; the rest are fresh levels)",
        cur->cex_failure_share(), cur->cex_near_share())));
  }
  return check.status();
}

std::unique_ptr<LevelCurriculum> MakeCounterexampleCurriculum(
    const JobSpec& spec) {
  return std::make_unique<CounterexampleCurriculum>(spec);
}

}  // namespace scoe
