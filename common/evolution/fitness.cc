#include "common/evolution/fitness.h"

#include <algorithm>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/domain/scenario.h"

namespace scoe {
namespace {

// The paper's: the greedy score itself.
class ScoreFitness final : public FitnessFunction {
 public:
  absl::string_view name() const override { return "score"; }
  bool needs_optimum() const override { return false; }
  int Of(const EpisodeSummary& o, int) const override { return o.score(); }
};

// Regret = optimum - score >= 0; the GA minimises, so fitness = -regret.
class RegretFitness final : public FitnessFunction {
 public:
  absl::string_view name() const override { return "regret"; }
  bool needs_optimum() const override { return true; }
  int Of(const EpisodeSummary& o, int optimum) const override {
    return o.score() - optimum;
  }
};

// Unsolved before solved, then by regret: a failure's fitness is -regret
// (<= 0), a success's is span - regret (>= 1), where span exceeds any regret
// the layout allows.
class FailureFitness final : public FitnessFunction {
 public:
  explicit FailureFitness(int span) : span_(span) {}
  absl::string_view name() const override { return "failure"; }
  bool needs_optimum() const override { return true; }
  int Of(const EpisodeSummary& o, int optimum) const override {
    return (o.success() ? span_ : 0) + o.score() - optimum;
  }

 private:
  int span_;
};

}  // namespace

ScoreBounds ScoreBoundsOf(const FactoryLayout& l) {
  ScoreBounds b;
  b.hi = int64_t{l.total_valid_actions} * l.reward_valid;
  b.lo = int64_t{l.max_steps} *
         std::min({l.reward_move, l.reward_collision, l.reward_invalid});
  return b;
}

std::vector<std::string> FitnessNames() {
  return {"score", "regret", "failure"};
}

absl::StatusOr<std::unique_ptr<FitnessFunction>> MakeFitness(
    absl::string_view name, const FactoryLayout& layout) {
  if (name == "score") return std::make_unique<ScoreFitness>();
  if (name == "regret") return std::make_unique<RegretFitness>();
  if (name == "failure") {
    const ScoreBounds b = ScoreBoundsOf(layout);
    const int64_t span = b.hi - b.lo + 1;
    // A success's fitness reaches span - (lo - hi) = 2 * span - 1.
    if (2 * span > std::numeric_limits<int>::max()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "ga.fitness: 'failure' needs episode scores within a range of about "
          "1e9; this layout allows ",
          b.lo, " to ", b.hi, " (lower max_steps or the rewards)"));
    }
    return std::make_unique<FailureFitness>(static_cast<int>(span));
  }
  return absl::InvalidArgumentError(
      absl::StrCat("ga.fitness: '", name,
                   "' (allowed: ", absl::StrJoin(FitnessNames(), ", "), ")"));
}

}  // namespace scoe
