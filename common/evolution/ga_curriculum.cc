// The GA curriculum (mode scoe, curriculum.kind "ga" or unset; SPEC section
// 5): a population of mu levels; each round trains population_share * mu
// episodes, each replaying the next member with probability
// replay_fraction (else a fresh random level), then re-evaluates the
// population against the new model and runs ga.generations generations
// (breed, evaluate what is not cached, select). Draws: the population from
// "population", breeding from the job's ga stream, the replay coins from its
// curriculum stream and fresh levels from its train stream.
#include <algorithm>
#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/ga.h"

namespace scoe {
namespace {

class GaCurriculum final : public LevelCurriculum {
 public:
  explicit GaCurriculum(const JobSpec& spec)
      : round_episodes_(std::max<int>(
            1, static_cast<int>(std::lround(
                   spec.curriculum().population_share() * spec.ga().mu())))),
        reevaluate_(this),
        generation_phase_(this) {}

  std::vector<Phase> phases() const override {
    return {Phase::kReevaluate, Phase::kGeneration};
  }
  JobPhase* GetPhase(Phase p) override {
    if (p == Phase::kReevaluate) return &reevaluate_;
    if (p == Phase::kGeneration) return &generation_phase_;
    return nullptr;
  }
  Phase After(Phase p, JobState& job) override {
    if (p == Phase::kReevaluate && job.spec.ga().generations() > 0) {
      return Phase::kGeneration;
    }
    if (p == Phase::kGeneration && generation_ < job.spec.ga().generations()) {
      return Phase::kGeneration;
    }
    round_position_ = 0;
    replay_position_ = 0;
    return Phase::kTrain;
  }
  Phase AfterTraining(JobState& job) override {
    const bool end = job.episodes >= job.spec.episodes();
    if (round_position_ > 0 && (RoundDone() || end)) EndRound(job);
    if (RoundDone()) return end ? Phase::kFinal : Phase::kReevaluate;
    return end ? Phase::kFinal : Phase::kTrain;
  }

  void Start(JobState& job) override {
    Rng pop = Rng::Derive(job.spec.seed(), "population");
    for (int i = 0; i < job.spec.ga().mu(); ++i) {
      job.members.push_back(job.levels.Sample(pop));
    }
  }
  absl::Status Restore(const JobCheckpoint& cp, JobState& job) override {
    round_position_ = cp.round_position();
    // Before curricula existed every SCoE episode replayed a member.
    replay_position_ =
        cp.has_curriculum_rng() ? cp.replay_position() : cp.round_position();
    generation_ = cp.generation();
    if (cp.population_size() != job.spec.ga().mu() || replay_position_ < 0 ||
        replay_position_ > round_position_ ||
        round_position_ > round_episodes_) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpoint: a population of ", cp.population_size(), " (ga.mu ",
          job.spec.ga().mu(), "), replay_position ", replay_position_,
          " and round_position ", round_position_, " (rounds of ",
          round_episodes_, " episodes) do not fit together"));
    }
    return absl::OkStatus();
  }
  void Save(JobCheckpoint* out) const override {
    out->set_round_position(round_position_);
    out->set_replay_position(replay_position_);
    out->set_generation(generation_);
  }

  void FillTraining(JobState& job, TrainUnit* t) override {
    const int64_t chunk = std::min<int64_t>(job.EpisodesToSnapshot(),
                                            round_episodes_ - round_position_);
    train_replays_ = 0;
    const double replay = job.spec.curriculum().replay_fraction();
    for (int64_t i = 0; i < chunk; ++i) {
      // The coin is drawn for every episode, so the stream's position
      // depends only on the episode count.
      if (job.curriculum_rng.Bernoulli(replay)) {
        t->add_scenarios(job.members[replay_position_ + train_replays_++]);
      } else {
        t->add_scenarios(job.levels.Sample(job.train_rng));
      }
    }
  }
  void Trained(JobState& job, const TrainUnit& t) override {
    round_position_ += t.scenarios_size();
    replay_position_ += train_replays_;
  }

  int generation() const override { return generation_; }
  int round_episodes() const override { return round_episodes_; }

 private:
  // The population against the new model: its fitness.
  class Reevaluate final : public EvaluationPhase {
   public:
    explicit Reevaluate(GaCurriculum* ga) : ga_(ga) {}
    void Enter(JobState& job) override { job.Evaluate(job.members); }
    void Finish(JobState& job, double seconds) override {
      job.time.set_reevaluate_seconds(job.time.reevaluate_seconds() + seconds);
      if (!job.FitnessOf(job.members, &job.fitness)) return;
      ga_->generation_ = 0;
    }

   private:
    GaCurriculum* ga_;
  };
  // One generation: lambda children and the migrants, evaluated, then
  // (mu + lambda) survivor selection.
  class Generation final : public EvaluationPhase {
   public:
    explicit Generation(GaCurriculum* ga) : ga_(ga) {}
    void Enter(JobState& job) override {
      const GeneticOps& ops = job.levels.ops();
      candidates_ = ops.Breed(job.members, job.fitness, job.ga_rng);
      const std::vector<uint64_t> migrants = ops.Migrants(job.ga_rng);
      candidates_.insert(candidates_.end(), migrants.begin(), migrants.end());
      job.Evaluate(candidates_);
    }
    void Finish(JobState& job, double seconds) override {
      TimeBreakdown& t = job.time;
      t.set_generation_seconds(t.generation_seconds() + seconds);
      std::vector<uint64_t> all = job.members;
      all.insert(all.end(), candidates_.begin(), candidates_.end());
      std::vector<int> fit;
      if (!job.FitnessOf(candidates_, &fit)) return;
      fit.insert(fit.begin(), job.fitness.begin(), job.fitness.end());
      const std::vector<int> best =
          job.levels.ops().SelectSurvivors(all, fit, job.spec.ga().mu());
      job.members.clear();
      job.fitness.clear();
      for (int i : best) {
        job.members.push_back(all[i]);
        job.fitness.push_back(fit[i]);
      }
      candidates_.clear();
      ++ga_->generation_;
      t.set_generations(t.generations() + 1);
    }

   private:
    GaCurriculum* ga_;
    std::vector<uint64_t> candidates_;
  };

  bool RoundDone() const { return round_position_ >= round_episodes_; }
  // The round that just finished training.
  void EndRound(JobState& job) {
    const Diversity d = MeasureDiversity(job.members);
    RoundPoint r;
    r.set_round(static_cast<int>(job.rounds.size()));
    r.set_first_episode(job.episodes - round_position_);
    r.set_episodes(round_position_);
    r.set_replayed(replay_position_);
    r.set_distinct(d.distinct);
    r.set_mean_distance(d.mean_distance);
    job.rounds.push_back(r);
  }

  const int round_episodes_;
  // Episodes trained in the current round, and how many of them replayed a
  // member (the next one to replay is members[replay_position_]).
  int round_position_ = 0;
  int replay_position_ = 0;
  int generation_ = 0;
  int train_replays_ = 0;  // members in the training unit
  Reevaluate reevaluate_;
  Generation generation_phase_;
};

}  // namespace

// The GA's curriculum fields are replay_fraction and population_share; the
// buffers' fields are refused, and nothing is added, so a GA spec resolves
// to what it was.
absl::Status ResolveGaCurriculum(const std::string& mode, Curriculum* cur) {
  if (cur->has_score() || cur->has_buffer_size() || cur->has_temperature() ||
      cur->has_staleness() || cur->has_replay_prob() || cur->has_min_fill() ||
      cur->has_chunk_episodes() || cur->has_rollouts() ||
      cur->has_rollout_epsilon() || cur->has_edits() ||
      cur->has_sfl_refresh_every() || cur->has_sfl_samples() ||
      cur->has_sfl_keep() || cur->has_sfl_buffer_fraction() ||
      HasCounterexampleFields(*cur)) {
    return absl::InvalidArgumentError(
        "curriculum: score, buffer_size, temperature, staleness, "
        "replay_prob, min_fill, chunk_episodes, rollouts, rollout_epsilon, "
        "edits, sfl_* and cex_* belong to curriculum.kind plr, accel, sfl or "
        "counterexample (the GA uses ga.fitness, replay_fraction and "
        "population_share)");
  }
  return absl::OkStatus();
}

std::unique_ptr<LevelCurriculum> MakeGaCurriculum(const JobSpec& spec) {
  return std::make_unique<GaCurriculum>(spec);
}

}  // namespace scoe
