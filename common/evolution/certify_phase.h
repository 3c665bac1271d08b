// Certify during training (eval.certify_every): after a due snapshot, the
// model on every valid scenario in evaluation units (common/eval/
// certify_units.h), reduced into the certification report with its failure
// atlas; the figures complete that snapshot's curve point. The whole space
// and its optima come from the process's shared copy (common/eval/
// shared_space.h) or from the provider the owner passes in; a restore in
// this phase re-issues all of its units.
#ifndef SCOE_COMMON_EVOLUTION_CERTIFY_PHASE_H_
#define SCOE_COMMON_EVOLUTION_CERTIFY_PHASE_H_

#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/evolution/phase.h"

namespace scoe {

// Where a job gets the whole space of its layout from.
using WholeSpaceProvider =
    std::function<absl::StatusOr<std::shared_ptr<const WholeSpace>>(
        const FactoryLayout&)>;
// SharedWholeSpace with the default optima cache directory.
WholeSpaceProvider DefaultWholeSpace();

class CertifyPhase final : public JobPhase {
 public:
  // Called with every finished certification's outcomes (in the space's
  // order), before they are dropped.
  using Listener = std::function<void(JobState& job, const WholeSpace& space,
                                      const std::vector<EpisodeOutcome>&)>;
  explicit CertifyPhase(Listener listener) : listener_(std::move(listener)) {}

  // With eval.certify_every > 0, takes the whole space from `provider`.
  absl::Status Init(const JobState& job, const WholeSpaceProvider& provider);
  bool enabled() const { return space_ != nullptr; }
  // Scenarios the report lists (default 0: figures and atlas only).
  void set_worst(int worst) { worst_ = worst; }
  // Whether a certification follows the snapshot just taken.
  static bool Due(const JobState& job);

  void Enter(JobState& job) override;
  absl::Status Accept(const WorkUnit& unit, const UnitResult& result,
                      JobState& job) override;
  void Finish(JobState& job, double seconds) override;

  // The latest report (empty before the first) and the space; null when
  // not enabled.
  const CertifyReport& last() const { return last_; }
  const WholeSpace* space() const { return space_.get(); }
  void Save(JobCheckpoint* out) const;
  void Restore(const JobCheckpoint& cp) { last_ = cp.last_certify(); }

 private:
  Listener listener_;
  std::shared_ptr<const WholeSpace> space_;
  // While the phase runs: the reducer and each unit id's index in its plan.
  std::optional<CertifyRun> run_;
  CertifyReport last_;
  int worst_ = 0;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_CERTIFY_PHASE_H_
