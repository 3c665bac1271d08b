// The co-evolution coordinator: one job's loop (SPEC section 5) with the
// evaluation protocol of section 6, as a state machine that emits work units
// and consumes their results. The in-process runner and the server both
// drive this same class. It drives phases and units and knows no curriculum
// by name: the phases every job runs are its own (common/evolution/
// job_phases.h, certify_phase.h, audit_phase.h), the ones between training
// chunks and the choice of levels belong to the curriculum the spec selects
// (common/evolution/curriculum.h). No threads and nothing heavy: the whole
// space that certify_every needs comes from a provider (by default the
// process's shared copy).
//
// The phase graph: kSnapshot (the greedy agent on the test set) -> [kCertify
// when due] -> [kAudit when due] -> the curriculum's choice: kTrain, one of
// its own phases (the GA's kReevaluate and kGeneration, the buffers' kScore)
// or kFinal. kTrain -> kSnapshot when due, else the curriculum's choice.
// kFinal (the curriculum's levels against the final model: the hardest
// scenarios) -> kDone. A job of mode "certify" (JobSpec.certify_model) has
// no learner and trains nothing: kCertify of the uploaded model -> kDone.
//
// Every phase draws its randomness when it starts, so Save() at any moment
// records the state as of the start of the current phase; a restored
// coordinator re-issues that phase's units and ends with the same result.
// Exact optima are not saved: they are a function of the scenario, so a
// restored coordinator solves (or loads) them again and computes the same
// fitness; a restore in kCertify re-issues all of its units.
//
// Not thread-safe; the owner serialises calls.
#ifndef SCOE_COMMON_EVOLUTION_COORDINATOR_H_
#define SCOE_COMMON_EVOLUTION_COORDINATOR_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "common/domain/layout.h"
#include "common/eval/certify_units.h"
#include "common/evolution/audit_phase.h"
#include "common/evolution/certify_phase.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/job_phases.h"
#include "common/evolution/job_state.h"
#include "common/evolution/phase.h"
#include "proto/job.pb.h"

namespace scoe {

// Scenarios the report of a certify job lists (what `scoe certify` lists by
// default).
inline constexpr int kCertifyJobWorst = 10;

// A unit as Coordinator::TakeSharedUnits hands it out. A training unit's
// learner state is not in `unit` (its TrainUnit.learner is unset) but in
// `learner`: the job's own, immutable and shared, so that issuing, keeping
// and sending the unit copies none of its megabytes. Null for other units.
struct SharedUnit {
  WorkUnit unit;
  std::shared_ptr<const LearnerState> learner;
};

struct CoordinatorOptions {
  // Where a job that certifies during training gets the whole space of its
  // layout. Default: SharedWholeSpace with the default optima cache.
  WholeSpaceProvider whole_space = DefaultWholeSpace();
};

class Coordinator {
 public:
  using Phase = ::scoe::Phase;
  static const char* PhaseName(Phase p) { return ::scoe::PhaseName(p); }

  // `spec` is resolved here (ResolveJobSpec); the initial learner is created.
  static absl::StatusOr<std::unique_ptr<Coordinator>> Create(
      const JobSpec& spec, const CoordinatorOptions& options = {});
  static absl::StatusOr<std::unique_ptr<Coordinator>> Restore(
      const JobCheckpoint& checkpoint, const CoordinatorOptions& options = {});
  Coordinator(const Coordinator&) = delete;
  Coordinator& operator=(const Coordinator&) = delete;

  // Units of the current phase not yet handed out (each exactly once; a
  // caller that loses one re-runs the same unit), training units with the
  // learner state beside them (the server's way: nothing copied).
  std::vector<SharedUnit> TakeSharedUnits();
  // The same with the learner state copied into each training unit: what an
  // in-process runner runs.
  std::vector<WorkUnit> TakeUnits();
  // Consumes a result. Unknown, already completed or mismatching results are
  // rejected with a status naming the problem (CheckUnitResult), and change
  // nothing.
  absl::Status Complete(const UnitResult& result);
  // The same; a training result's learner state is taken out of `result`
  // (moved, not copied) when it is accepted.
  absl::Status Complete(UnitResult&& result);

  bool done() const { return phase_ == Phase::kDone; }
  // Mode "certify": the job certifies spec().certify_model() and nothing
  // else; last_certify() is its result.
  bool certify_only() const { return job_->spec.mode() == "certify"; }
  // Not OK once the job cannot go on (the fitness function met a scenario
  // without an exact optimum): no further units, never done.
  const absl::Status& status() const { return job_->status; }
  Phase phase() const { return phase_; }
  // Bumped at every phase boundary: the moments worth checkpointing.
  int64_t boundaries() const { return boundaries_; }
  int outstanding() const { return static_cast<int>(pending_.size()); }

  void Save(JobCheckpoint* out) const { Save(out, true); }
  // Without the learner state (~3.5 MB) when `with_learner` is false: for a
  // caller that has already saved the learner of this model version (the
  // server's checkpoints at phase boundaries that did not train).
  void Save(JobCheckpoint* out, bool with_learner) const;

  const JobSpec& spec() const { return job_->spec; }
  const FactoryLayout& layout() const { return job_->layout; }
  int64_t episodes() const { return job_->episodes; }
  int generation() const { return curriculum_->generation(); }
  int64_t model_version() const { return job_->model_version; }
  // The model of the current version (what eval units name).
  const Model& model() const { return *job_->model; }
  const LearnerState& learner() const { return *job_->learner; }
  // The same objects, shared: they never change; a new version is a new
  // object.
  const std::shared_ptr<const Model>& shared_model() const {
    return job_->model;
  }
  const std::shared_ptr<const LearnerState>& shared_learner() const {
    return job_->learner;
  }
  const std::vector<CurvePoint>& curve() const { return job_->curve; }
  const std::vector<ScoredScenario>& hardest() const { return job_->hardest; }
  const TimeBreakdown& time() const { return job_->time; }
  const std::vector<EpisodeSummary>& train_episodes() const {
    return job_->train_episodes;
  }
  const std::vector<uint64_t>& test_set() const { return snapshot_.test_set(); }
  // The curriculum's levels (GA: the population; plr, accel, sfl: the
  // buffer's), in order, and every finished round (GA) or training chunk.
  const std::vector<uint64_t>& population() const { return job_->members; }
  const std::vector<RoundPoint>& rounds() const { return job_->rounds; }
  // Each member's GA fitness, in order, against the model it was last
  // evaluated with (empty before the first evaluation).
  const std::vector<int>& fitness() const { return job_->fitness; }
  // GA: training episodes per round (curriculum.population_share of mu);
  // 0 for the others.
  int round_episodes() const { return curriculum_->round_episodes(); }
  // The registered name of the job's curriculum ("ga", "random", "plr",
  // ...): curriculum_registry.cc.
  const std::string& curriculum_name() const { return curriculum_name_; }
  // plr, accel, sfl: the buffer; empty for the others.
  bool has_buffer() const { return curriculum_->buffer() != nullptr; }
  const CurriculumState& curriculum_state() const;
  // eval.certify_every: the latest certification's report with its failure
  // atlas (common/eval/failure_atlas.h); empty before the first.
  const CertifyReport& last_certify() const { return certify_.last(); }
  // eval.certify_every > 0: the whole space and its optima; else null.
  const WholeSpace* whole_space() const { return certify_.space(); }
  // eval.audit_every > 0: every comparison so far, and the fixed sample
  // (distinct scenarios in draw order); else empty.
  const std::vector<AuditRow>& audit() const { return audit_.rows(); }
  const std::vector<uint64_t>& audit_sample() const { return audit_.sample(); }

 private:
  Coordinator(const JobSpec& spec, const FactoryLayout& layout,
              std::unique_ptr<LevelCurriculum> curriculum);
  absl::Status Init(const CoordinatorOptions& options);
  JobPhase* PhaseOf(Phase p);
  // Enters `p`: marks what a checkpoint holds and lets the phase queue its
  // units.
  void Enter(Phase p);
  // With eval.sealed_split, fails the job when the phase just entered is
  // training or the curriculum's and queued a sealed-half scenario: the
  // split is checked where units are made, whatever drew the levels.
  void CheckSealedSplit();
  // Where the job goes once phase `p` is finished.
  Phase Next(Phase p);
  // Finishes phases whose units are all done (or that had none).
  void Advance();
  // Complete's body; `taking` (null, or `result` itself): the training
  // result's learner state may be moved out of it.
  absl::Status CompleteUnit(const UnitResult& result, UnitResult* taking);

  std::unique_ptr<JobState> job_;
  std::unique_ptr<LevelCurriculum> curriculum_;
  std::string curriculum_name_;
  SnapshotPhase snapshot_;
  TrainingPhase training_;
  FinalPhase final_;
  CertifyPhase certify_;
  AuditPhase audit_;
  Phase phase_ = Phase::kSnapshot;
  int64_t boundaries_ = 0;
  absl::Time phase_start_;
  // Units handed out and not completed, by id (training units without their
  // learner state: it is job_->learner until the result is accepted).
  std::map<int64_t, WorkUnit> pending_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_COORDINATOR_H_
