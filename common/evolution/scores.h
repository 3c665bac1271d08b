// The scores a curriculum ranks scenarios by (`curriculum.score`; higher =
// prioritised), each a function of what an evaluation unit measured on the
// scenario against the current model (common/eval/score_terms.h) and, for
// regret, of its exact optimum. Formulas and sources in docs/coevolution.md,
// "Scores". Pure functions.
#ifndef SCOE_COMMON_EVOLUTION_SCORES_H_
#define SCOE_COMMON_EVOLUTION_SCORES_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "proto/job.pb.h"

namespace scoe {

enum class ScoreKind { kRegret, kLearnability, kPvl, kMaxMc };

// "regret", "learnability", "pvl", "maxmc".
std::vector<std::string> ScoreNames();
const char* ScoreName(ScoreKind kind);
// An unknown name is an error naming `field` and the allowed names.
absl::StatusOr<ScoreKind> ParseScore(absl::string_view name,
                                     absl::string_view field);

// What one evaluation of a scenario gave.
struct ScoreInputs {
  EpisodeSummary outcome;  // the greedy episode
  int optimum = 0;         // exact optimal score (regret only)
  int rollouts = 0;        // learnability: k and the successes of k
  int rollout_successes = 0;
  double pvl = 0;            // pvl: the greedy episode's positive value loss
  double mean_value = 0;     // maxmc: mean V(s_t) over the greedy episode
  double greedy_return = 0;  // the greedy episode's discounted return
  double max_return = 0;     // maxmc: R_max, the highest return seen on it
};

// regret = optimum - greedy score (exact).
double Regret(const EpisodeSummary& outcome, int optimum);
// p (1 - p), p = successes / rollouts (0 when rollouts is 0).
double Learnability(int successes, int rollouts);
// (1/T) sum_t (R_max - V(s_t)) = R_max - mean_value.
double MaxMc(double max_return, double mean_value);
double ScoreOf(ScoreKind kind, const ScoreInputs& in);

// What the evaluation units must measure for `kind`.
bool NeedsOptimum(ScoreKind kind);
bool NeedsRollouts(ScoreKind kind);
bool NeedsValueTerms(ScoreKind kind);

// Asks `unit` for the terms `kind` needs (nothing for regret, which a plain
// greedy evaluation serves): the rollouts of `curriculum` (resolved) with
// `rollout_seed`, or the value terms with the learner's discount and reward
// scale from `dqn` (resolved).
void RequestScoreTerms(ScoreKind kind, const Curriculum& curriculum,
                       const DqnConfig& dqn, uint64_t rollout_seed,
                       EvalUnit* unit);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_SCORES_H_
