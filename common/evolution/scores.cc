#include "common/evolution/scores.h"

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"

namespace scoe {

std::vector<std::string> ScoreNames() {
  return {"regret", "learnability", "pvl", "maxmc"};
}

const char* ScoreName(ScoreKind kind) {
  switch (kind) {
    case ScoreKind::kRegret:
      return "regret";
    case ScoreKind::kLearnability:
      return "learnability";
    case ScoreKind::kPvl:
      return "pvl";
    case ScoreKind::kMaxMc:
      return "maxmc";
  }
  return "?";
}

absl::StatusOr<ScoreKind> ParseScore(absl::string_view name,
                                     absl::string_view field) {
  for (ScoreKind k : {ScoreKind::kRegret, ScoreKind::kLearnability,
                      ScoreKind::kPvl, ScoreKind::kMaxMc}) {
    if (name == ScoreName(k)) return k;
  }
  return absl::InvalidArgumentError(
      absl::StrCat(field, ": '", name,
                   "' (allowed: ", absl::StrJoin(ScoreNames(), ", "), ")"));
}

double Regret(const EpisodeSummary& outcome, int optimum) {
  return static_cast<double>(optimum) - outcome.score();
}

double Learnability(int successes, int rollouts) {
  if (rollouts <= 0) return 0;
  const double p = static_cast<double>(successes) / rollouts;
  return p * (1 - p);
}

double MaxMc(double max_return, double mean_value) {
  return max_return - mean_value;
}

double ScoreOf(ScoreKind kind, const ScoreInputs& in) {
  switch (kind) {
    case ScoreKind::kRegret:
      return Regret(in.outcome, in.optimum);
    case ScoreKind::kLearnability:
      return Learnability(in.rollout_successes, in.rollouts);
    case ScoreKind::kPvl:
      return in.pvl;
    case ScoreKind::kMaxMc:
      return MaxMc(in.max_return, in.mean_value);
  }
  return 0;
}

bool NeedsOptimum(ScoreKind kind) { return kind == ScoreKind::kRegret; }
bool NeedsRollouts(ScoreKind kind) { return kind == ScoreKind::kLearnability; }
bool NeedsValueTerms(ScoreKind kind) {
  return kind == ScoreKind::kPvl || kind == ScoreKind::kMaxMc;
}

void RequestScoreTerms(ScoreKind kind, const Curriculum& curriculum,
                       const DqnConfig& dqn, uint64_t rollout_seed,
                       EvalUnit* unit) {
  if (NeedsRollouts(kind)) {
    unit->set_rollouts(curriculum.rollouts());
    unit->set_rollout_epsilon(curriculum.rollout_epsilon());
    unit->set_rollout_seed(rollout_seed);
  }
  if (NeedsValueTerms(kind)) {
    unit->set_value_terms(true);
    unit->set_gamma(dqn.gamma());
    unit->set_reward_scale(dqn.reward_scale());
  }
}

}  // namespace scoe
