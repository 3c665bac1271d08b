// The audit (eval.audit_every; docs/coevolution.md, "The audit"): after a
// due snapshot (and its certification), the curriculum's levels and a fixed
// sample are scored with every term in evaluation units, and learnability,
// pvl and maxmc are each compared with exact regret (common/evolution/
// audit.h) into rows. Observation only: its units draw their rollouts from
// the stream "audit-rollouts", its terms and optima live here, and its
// counters in TimeBreakdown's audit fields, so nothing the job trains on or
// reports elsewhere moves. With certify_every too, each certification
// records how much of the certified worst 1% the levels hold.
#ifndef SCOE_COMMON_EVOLUTION_AUDIT_PHASE_H_
#define SCOE_COMMON_EVOLUTION_AUDIT_PHASE_H_

#include <memory>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/eval/optima_cache.h"
#include "common/evolution/phase.h"
#include "common/evolution/scores.h"

namespace scoe {

class AuditPhase final : public JobPhase {
 public:
  // `members`: the curriculum keeps levels (job.members) to audit.
  explicit AuditPhase(bool members) : members_(members) {}
  // With eval.audit_every > 0, draws the fixed sample.
  void Init(const JobState& job);
  bool enabled() const { return enabled_; }
  // Whether an audit follows the snapshot just taken.
  static bool Due(const JobState& job);

  void Enter(JobState& job) override;
  absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                      JobState& job) override;
  void Finish(JobState& job, double seconds) override;
  // Into the latest curve point: how many of the certified worst 1% the
  // distinct members are (when the curriculum keeps levels).
  void RecordWorst1(JobState& job, const WholeSpace& space,
                    const std::vector<EpisodeOutcome>& outcomes) const;

  const std::vector<AuditRow>& rows() const { return rows_; }
  // Distinct scenarios, in draw order.
  const std::vector<uint64_t>& sample() const { return sample_; }
  void Save(JobCheckpoint* out) const;
  void Restore(const JobCheckpoint& cp);

 private:
  bool members_;
  bool enabled_ = false;
  std::vector<uint64_t> sample_;
  std::vector<AuditRow> rows_;
  // While the phase runs: the distinct members audited and every term.
  std::vector<uint64_t> buffer_;
  absl::flat_hash_map<uint64_t, ScoreInputs> terms_;
  std::unique_ptr<SolvedOptima> optima_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_AUDIT_PHASE_H_
