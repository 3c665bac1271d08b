// The co-evolution coordinator: the loop of SPEC section 5 (SCoE and random
// modes) with the evaluation protocol of section 6, as an explicit state
// machine that emits work units and consumes their results. It knows nothing
// of threads or sockets: the in-process runner and the server both drive this
// same class. Not thread-safe; the owner serialises calls.
//
// Phases: kSnapshot (greedy agent on the test set) -> kTrain (a chunk of
// training episodes, up to the next snapshot or the end of the round) ->
// [SCoE, round done] kReevaluate (the population against the new model) ->
// kGeneration x G -> kTrain ... -> kFinal (the final population against the
// final model: the hardest scenarios) -> kDone. With curriculum.kind plr,
// accel or sfl, kScore (scenarios scored for the curriculum, in evaluation
// units) takes the place of re-evaluation and generations: kSnapshot ->
// kScore -> kTrain -> [kSnapshot] -> kScore ... -> kFinal (the final buffer)
// -> kDone; common/evolution/curriculum.h holds the buffer rules.
// With eval.certify_every, a snapshot at a multiple of it (or the last
// one) is followed by kCertify: the model on every valid scenario
// (common/eval/certify_units.h), whose figures complete that snapshot's
// curve point; then the job goes on as after the snapshot.
// With eval.audit_every, a snapshot at a multiple of it (or the last one) is
// followed (after kCertify, when that is due too) by kAudit: the buffer (GA:
// population) and a fixed sample scored with every term, each approximate
// score compared with exact regret (common/evolution/audit.h) into audit().
// The audit is observation only: it draws from its own streams and keeps
// its terms, optima and counters apart, so a job trains the same with it
// as without it.
//
// Every phase draws its randomness when it starts, so Save() at any moment
// records the state as of the start of the current phase; a restored
// coordinator re-issues that phase's units and ends with the same result.
// The exact optima that the regret and failure fitness functions need are
// cached per job but not saved: they are a function of the scenario, so a
// restored coordinator solves them again and computes the same fitness. The
// same holds for the whole space's optima (certify_every), which Create and
// Restore load from the optima cache or solve: a restore in kCertify
// re-issues all of its units.
#ifndef SCOE_COMMON_EVOLUTION_COORDINATOR_H_
#define SCOE_COMMON_EVOLUTION_COORDINATOR_H_

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/time/clock.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/eval/certify_units.h"
#include "common/eval/optima_cache.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/fitness.h"
#include "common/evolution/ga.h"
#include "common/evolution/scores.h"
#include "proto/job.pb.h"

namespace scoe {

class Coordinator {
 public:
  enum class Phase : int {
    kSnapshot = 0,
    kTrain = 1,
    kReevaluate = 2,
    kGeneration = 3,
    kFinal = 4,
    kDone = 5,
    kScore = 6,
    kCertify = 7,
    kAudit = 8,
  };
  static const char* PhaseName(Phase p);

  // `spec` is resolved here (ResolveJobSpec); the initial learner is created.
  static absl::StatusOr<std::unique_ptr<Coordinator>> Create(
      const JobSpec& spec);
  static absl::StatusOr<std::unique_ptr<Coordinator>> Restore(
      const JobCheckpoint& checkpoint);

  // Units of the current phase not yet handed out (each exactly once; a
  // caller that loses one re-runs the same WorkUnit).
  std::vector<WorkUnit> TakeUnits();
  // Consumes a result. Unknown, already completed or mismatching results are
  // rejected with a status naming the problem, and change nothing.
  absl::Status Complete(const UnitResult& result);

  bool done() const { return phase_ == Phase::kDone; }
  // Not OK once the job cannot go on (the fitness function met a scenario
  // without an exact optimum): no further units, never done.
  const absl::Status& status() const { return status_; }
  Phase phase() const { return phase_; }
  // Bumped at every phase boundary: the moments worth checkpointing.
  int64_t boundaries() const { return boundaries_; }
  int outstanding() const { return static_cast<int>(pending_.size()); }

  void Save(JobCheckpoint* out) const;
  // Without the learner state (~3.5 MB) when `with_learner` is false: for a
  // caller that has already saved the learner of this model version (the
  // server's checkpoints at phase boundaries that did not train).
  void Save(JobCheckpoint* out, bool with_learner) const;

  const JobSpec& spec() const { return spec_; }
  const FactoryLayout& layout() const { return layout_; }
  int64_t episodes() const { return episodes_; }
  int generation() const { return generation_; }
  int64_t model_version() const { return model_version_; }
  // The model of the current version (what eval units name).
  const Model& model() const { return model_; }
  const LearnerState& learner() const { return learner_; }
  const std::vector<CurvePoint>& curve() const { return curve_; }
  const std::vector<ScoredScenario>& hardest() const { return hardest_; }
  const TimeBreakdown& time() const { return time_; }
  const std::vector<EpisodeSummary>& train_episodes() const {
    return train_episodes_;
  }
  const std::vector<uint64_t>& test_set() const { return test_set_; }
  // SCoE: the current population, in order, and every finished round.
  const std::vector<uint64_t>& population() const { return population_; }
  const std::vector<RoundPoint>& rounds() const { return rounds_; }
  // SCoE (GA): each member's fitness, in population order, against the model
  // it was last evaluated with (empty before the first evaluation).
  const std::vector<int>& fitness() const { return fitness_; }
  // Training episodes per round (curriculum.population_share of mu).
  int round_episodes() const { return round_episodes_; }
  // plr, accel, sfl: the curriculum and its buffer (rounds() then holds one
  // point per training chunk, population() the buffer's scenarios).
  CurriculumKind curriculum_kind() const { return kind_; }
  const CurriculumState& curriculum_state() const { return cur_; }
  // eval.certify_every: the latest certification's report with its failure
  // atlas (common/eval/failure_atlas.h); empty before the first.
  const CertifyReport& last_certify() const { return last_certify_; }
  // eval.certify_every > 0: the whole space and its optima; else null.
  const WholeSpace* whole_space() const { return whole_space_.get(); }
  // eval.audit_every > 0: every comparison so far, and the fixed sample
  // (distinct scenarios in draw order); else empty.
  const std::vector<AuditRow>& audit() const { return audit_; }
  const std::vector<uint64_t>& audit_sample() const { return audit_sample_; }

 private:
  Coordinator(const JobSpec& spec, const FactoryLayout& layout);
  absl::Status Init();
  // Enters `p` and prepares its units; phases with nothing to do complete at
  // once, so this may run several phases.
  void Enter(Phase p);
  void FinishPhase();
  // Finishes phases whose units are all done (or that had none).
  void Advance();
  // After training or a snapshot: train on, re-evaluate, or finish.
  void NextAfterTraining();
  // Queues eval units for the masks whose fitness is not cached.
  void QueueEvaluations(const std::vector<uint64_t>& masks);
  // Cuts `todo` into eval units of eval_unit_size at the current model;
  // `ask`, if set, adds a score request to each.
  void EmitEvalUnits(const std::vector<uint64_t>& todo,
                     const std::function<void(EvalUnit*)>& ask);
  void SetModelFromLearner();
  bool RoundDone() const;
  // Records the round that just finished training (SCoE).
  void EndRound();
  void StartRound();
  // The fitness of each mask (whose outcome is in cache_); false, with
  // status_ set, if an exact optimum it needs cannot be had.
  bool FitnessOf(const std::vector<uint64_t>& masks, std::vector<int>* out);

  // ---- plr, accel, sfl (coordinator_curricula.cc) ----
  // Queues eval units, with the score request, for the masks whose terms at
  // this model version are not known yet.
  void QueueScoring(const std::vector<uint64_t>& masks);
  // The score of `mask` (terms known) for the curriculum; R_max of maxmc is
  // the buffer's if it holds the mask. False, with status_ set, when an
  // exact optimum it needs cannot be had.
  bool CurriculumScore(uint64_t mask, double* score, double* ret);
  void EnterScore();
  void FinishScore();
  // After a training chunk: the chunk's round point; plr/accel remember its
  // levels for rescoring.
  void FinishChunk();
  void SyncPopulation();
  // Training episodes the next chunk may take.
  int64_t NextChunk() const;
  // Certify during training (eval.certify_every), kept apart from the rest:
  // whether the snapshot just taken is followed by kCertify; its units; one
  // unit's result (already checked against the unit's scenarios); the
  // reduction into the last curve point.
  bool CertifyDue() const;
  void QueueCertify();
  absl::Status CompleteCertify(int64_t unit_id, const EvalResult& result);
  void FinishCertify(double seconds);
  // The audit (eval.audit_every; coordinator_audit.cc): whether it follows
  // the snapshot just taken (and its certification); drawing the fixed
  // sample (Init); its units; one unit's result; the comparisons; the share
  // of the certified worst 1% the buffer holds (FinishCertify).
  bool AuditDue() const;
  void DrawAuditSample();
  void QueueAudit();
  void CompleteAudit(const EvalUnit& unit, const EvalResult& result);
  void FinishAudit(double seconds);
  void RecordWorst1(const std::vector<EpisodeOutcome>& outcomes);
  // The phase after a snapshot and its certification: kAudit when due.
  void AfterSnapshot();

  JobSpec spec_;
  FactoryLayout layout_;
  std::unique_ptr<ScenarioSpace> space_;
  std::unique_ptr<GeneticOps> ops_;
  bool scoe_mode_ = true;
  // mode scoe with the GA curriculum (kind unset or "ga").
  bool ga_mode_ = true;
  CurriculumKind kind_ = CurriculumKind::kGa;
  ScoreKind score_kind_ = ScoreKind::kRegret;
  CurriculumState cur_;
  int round_episodes_ = 0;
  std::unique_ptr<FitnessFunction> fitness_fn_;
  std::unique_ptr<SolvedOptima> optima_;  // only if fitness_fn_ needs it
  absl::Status status_;

  Phase phase_ = Phase::kSnapshot;
  int64_t boundaries_ = 0;
  int64_t episodes_ = 0;
  // Episodes trained in the current round, and how many of them replayed a
  // population member (the next one to replay is
  // population_[replay_position_]).
  int round_position_ = 0;
  int replay_position_ = 0;
  int generation_ = 0;
  int64_t model_version_ = 0;
  int64_t next_unit_id_ = 1;
  std::vector<uint64_t> population_;
  std::vector<int> fitness_;
  Rng ga_rng_;
  Rng train_rng_;
  Rng curriculum_rng_;
  std::vector<CurvePoint> curve_;
  std::vector<RoundPoint> rounds_;
  std::vector<ScoredScenario> hardest_;
  TimeBreakdown time_;
  std::vector<EpisodeSummary> train_episodes_;
  LearnerState learner_;
  Model model_;

  std::vector<uint64_t> test_set_;
  std::vector<int> test_optimum_;

  // Phase-local: candidates being evaluated this generation, units not yet
  // handed out, units out and not completed, the fitness cache of the
  // current model version.
  std::vector<uint64_t> candidates_;
  std::vector<WorkUnit> ready_;
  std::map<int64_t, WorkUnit> pending_;
  int64_t train_chunk_ = 0;
  int train_replays_ = 0;  // population members in the training unit
  absl::flat_hash_map<uint64_t, EpisodeSummary> cache_;
  std::vector<uint64_t> cache_order_;  // cache_'s keys, as they came
  int64_t cache_version_ = -1;
  absl::Time phase_start_;
  std::unique_ptr<WholeSpace> whole_space_;  // only with certify_every
  // Phase-local to kCertify: the reducer and each unit id's index in it.
  std::unique_ptr<CertifyReducer> certify_;
  absl::flat_hash_map<int64_t, int> certify_unit_of_;
  CertifyReport last_certify_;
  // The state that changes when a phase starts, as it was before: Save()
  // writes these so a restore redraws the same units (and counts the same
  // work: the counters, and the first entry_cache_count_ entries of
  // cache_order_ while the cache is still of entry_cache_version_).
  Rng entry_ga_rng_;
  Rng entry_train_rng_;
  Rng entry_curriculum_rng_;
  CurriculumState entry_cur_;
  TimeBreakdown entry_time_;
  int64_t entry_cache_version_ = -1;
  size_t entry_cache_count_ = 0;
  // kScore: what is being scored, and the replays the chunk will take.
  std::vector<uint64_t> score_rescore_, score_edits_, score_fresh_;
  int score_replays_ = 0;
  // Score terms of the current model version.
  absl::flat_hash_map<uint64_t, ScoreInputs> terms_;
  int64_t terms_version_ = -1;
  int64_t entry_next_unit_id_ = 1;
  // The audit: the fixed sample, the rows so far, the distinct buffer
  // members being audited and the terms of the current kAudit (its own map,
  // never terms_ or cache_), and the optima it has needed.
  std::vector<uint64_t> audit_sample_;
  std::vector<AuditRow> audit_;
  std::vector<uint64_t> audit_buffer_;
  absl::flat_hash_map<uint64_t, ScoreInputs> audit_terms_;
  std::unique_ptr<SolvedOptima> audit_optima_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_COORDINATOR_H_
