// The phases every job runs whatever its curriculum: the snapshot (the
// greedy agent on the fixed test set, one curve point), training (one
// learner unit of the levels the curriculum chose) and the final
// evaluation (the curriculum's levels against the final model: the job's
// hardest scenarios). Certify and audit, which only some jobs run, have
// their own files.
#ifndef SCOE_COMMON_EVOLUTION_JOB_PHASES_H_
#define SCOE_COMMON_EVOLUTION_JOB_PHASES_H_

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/job_state.h"
#include "common/evolution/phase.h"

namespace scoe {

class SnapshotPhase final : public EvaluationPhase {
 public:
  // `diversity`: curve points measure the diversity of job.members.
  explicit SnapshotPhase(bool diversity) : diversity_(diversity) {}
  // Draws the test set (eval.test_seed, eval.test_count) and solves its
  // optima.
  absl::Status Init(const JobState& job);
  void Enter(JobState& job) override;
  // Appends the curve point of the test set's outcomes.
  void Finish(JobState& job, double seconds) override;
  // Whether a snapshot is due now (a multiple of eval.snapshot_every, or
  // the end of the job).
  static bool Due(const JobState& job);

  const std::vector<uint64_t>& test_set() const { return test_set_; }

 private:
  bool diversity_;
  std::vector<uint64_t> test_set_;
  std::vector<int> test_optimum_;
};

class TrainingPhase final : public JobPhase {
 public:
  // `curriculum` chooses the levels and must outlive this.
  explicit TrainingPhase(LevelCurriculum* curriculum)
      : curriculum_(curriculum) {}
  // The unit names the levels; it does not carry the learner state, which
  // is the job's (Coordinator::TakeUnits adds it).
  void Enter(JobState& job) override;
  // A copy of the new learner state becomes the job's, at the unit's model
  // version.
  absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                      JobState& job) override;
  // The same, taking the learner state out of `result` (left without one)
  // instead of copying its megabytes.
  absl::Status AcceptTaking(const WorkUnit& unit, UnitResult& result,
                            JobState& job);
  void Finish(JobState& job, double seconds) override;

 private:
  void Adopt(const WorkUnit& unit, const UnitResult& result,
             LearnerState learner, JobState& job);
  LevelCurriculum* curriculum_;
};

class FinalPhase final : public EvaluationPhase {
 public:
  // `members`: the curriculum keeps levels (job.members) to rank.
  explicit FinalPhase(bool members) : members_(members) {}
  void Enter(JobState& job) override;
  // job.fitness of every member at the final model, and job.hardest: the
  // eval.hardest_count fittest distinct members.
  void Finish(JobState& job, double seconds) override;

 private:
  bool members_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_JOB_PHASES_H_
