// The GA's fitness functions (`ga.fitness`): each maps a scenario's greedy
// outcome, and where it needs one the scenario's exact optimal score, to the
// integer fitness the GA minimises (lower is fitter, that is harder). The
// exact optima come from an OptimumCache that solves each scenario once per
// job. Functions are pure and cheap; the cache is not thread-safe.
#ifndef SCOE_COMMON_EVOLUTION_FITNESS_H_
#define SCOE_COMMON_EVOLUTION_FITNESS_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/solver.h"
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

// The exact optimal score of each scenario asked for, solved once and kept
// for the life of the cache (a job: optima do not depend on the agent).
class OptimumCache {
 public:
  // `layout` must outlive the cache.
  explicit OptimumCache(const FactoryLayout& layout);
  OptimumCache(const OptimumCache&) = delete;
  OptimumCache& operator=(const OptimumCache&) = delete;

  // The solver's error for an invalid or unsolvable scenario.
  absl::StatusOr<int> Get(uint64_t mask);
  size_t size() const { return cache_.size(); }

 private:
  Solver solver_;
  absl::flat_hash_map<uint64_t, int> cache_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_FITNESS_H_
