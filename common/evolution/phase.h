// A job's phases: the numbers a checkpoint records, and the interface each
// phase implements. The Coordinator owns the phases every job has
// (snapshot, train, certify, audit, final); a curriculum owns the ones it
// runs between training chunks (the GA's reevaluate and generation, the
// buffers' score) and says where the job goes after them.
#ifndef SCOE_COMMON_EVOLUTION_PHASE_H_
#define SCOE_COMMON_EVOLUTION_PHASE_H_

#include "absl/status/status.h"
#include "common/evolution/job_state.h"
#include "proto/job.pb.h"

namespace scoe {

// JobCheckpoint.phase: the numbers never change meaning.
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
  // The counterexample curriculum's pass over its levels and its re-check.
  kCexPass = 9,
  kCexCheck = 10,
};
inline constexpr int kLastPhase = static_cast<int>(Phase::kCexCheck);
const char* PhaseName(Phase p);

// One phase of a job. Enter queues its units into job.ready (a phase with
// none finishes at once); Accept takes a result of one of its units that
// CheckUnitResult has passed; Finish runs when every unit is in. Every draw
// a phase makes happens in Enter, so a checkpoint taken during it (the
// state as of its start) re-issues the same units.
class JobPhase {
 public:
  virtual ~JobPhase() = default;
  virtual void Enter(JobState& job) = 0;
  // An error here rejects the result and changes nothing.
  virtual absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                              JobState& job) = 0;
  // `seconds` since Enter. On a failure it sets job.status.
  virtual void Finish(JobState& job, double seconds) = 0;
};

// The phases whose units are plain greedy evaluations: outcomes into the
// job's cache (with score terms when `terms`).
class EvaluationPhase : public JobPhase {
 public:
  explicit EvaluationPhase(bool terms = false) : terms_(terms) {}
  absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                      JobState& job) override {
    job.AcceptEval(unit.eval(), result.eval(), terms_);
    return absl::OkStatus();
  }

 private:
  bool terms_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_PHASE_H_
