// The GA's fitness functions (`ga.fitness`): each maps a scenario's greedy
// outcome, and where it needs one the scenario's exact optimal score, to the
// integer fitness the GA minimises (lower is fitter, that is harder). The
// exact optima come from a SolvedOptima (common/eval/optima_cache.h) that
// solves each scenario once per job. Functions are pure and cheap.
#ifndef SCOE_COMMON_EVOLUTION_FITNESS_H_
#define SCOE_COMMON_EVOLUTION_FITNESS_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "proto/job.pb.h"

namespace scoe {

// The scores an episode of `layout` can have: at most every valid action
// rewarded, at least max_steps times the harshest penalty.
struct ScoreBounds {
  int64_t lo = 0;
  int64_t hi = 0;
};
ScoreBounds ScoreBoundsOf(const FactoryLayout& layout);

class FitnessFunction {
 public:
  virtual ~FitnessFunction() = default;
  virtual absl::string_view name() const = 0;
  // Whether Of() reads `optimum`; when false callers may pass anything (and
  // need not run the solver).
  virtual bool needs_optimum() const = 0;
  // The fitness of a scenario on which the greedy agent had `outcome` and
  // whose exact optimal score is `optimum`. Lower is fitter (harder).
  virtual int Of(const EpisodeSummary& outcome, int optimum) const = 0;
};

// "score", "regret", "failure": the names `ga.fitness` accepts.
std::vector<std::string> FitnessNames();
// The function called `name` for `layout` (whose score range "failure"
// needs). An unknown name is an error listing the allowed ones.
absl::StatusOr<std::unique_ptr<FitnessFunction>> MakeFitness(
    absl::string_view name, const FactoryLayout& layout);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_FITNESS_H_
