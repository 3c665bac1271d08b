// What a curriculum's scores need from the current model, computed in
// evaluation units (common/evolution/scores.h turns these terms into scores):
// the success count of k epsilon-greedy rollouts per scenario (learnability),
// and the value terms of the greedy episode from the model's Q-values
// (positive value loss, mean predicted value, discounted return; PVL and
// MaxMC). Episodes run side by side with one batched forward pass per step;
// the network's forward pass is the same for every batch size, and each
// rollout draws from its own stream derived from (seed, scenario, rollout),
// so the terms of a scenario depend on nothing else in the batch. Not
// thread-safe.
#ifndef SCOE_COMMON_EVAL_SCORE_TERMS_H_
#define SCOE_COMMON_EVAL_SCORE_TERMS_H_

#include <cstdint>
#include <vector>

#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/nn/network.h"

namespace scoe {

struct ScoreTermsRequest {
  // Epsilon-greedy rollouts per scenario (0: none) and their epsilon: each
  // step draws u ~ U[0,1) and, if u < epsilon, a uniform random action;
  // otherwise the greedy one. No loop detection (they are not greedy).
  int rollouts = 0;
  double epsilon = 0;
  uint64_t seed = 0;
  // The greedy episode's value terms, with the learner's discount and
  // reward scale (Q-values are in scaled reward units).
  bool value_terms = false;
  double gamma = 0.95;
  double reward_scale = 1;
};

struct ScoreTerms {
  int rollout_successes = 0;
  // Greedy episode s_0 a_0 r_0 ... s_{T-1} a_{T-1} r_{T-1} s_T, with
  // V(s) = max_a Q(s, a) and delta_t = r_t * scale + gamma * V(s_{t+1}) *
  // (1 - success_t) - Q(s_t, a_t) (a truncation at max_steps bootstraps, as
  // in training): pvl = (1/T) sum_t max(delta_t, 0), mean_value = (1/T)
  // sum_t V(s_t), greedy_return = sum_t gamma^t r_t * scale.
  double pvl = 0;
  double mean_value = 0;
  double greedy_return = 0;
};

// The terms `request` asks for, one per mask (valid scenarios of `layout`),
// with up to `batch` episodes stepped side by side.
void ComputeScoreTerms(nn::Network& net, const FactoryLayout& layout,
                       absl::Span<const uint64_t> masks,
                       const ScoreTermsRequest& request, int batch,
                       std::vector<ScoreTerms>* out);

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_SCORE_TERMS_H_
