// The DQN learner of SPEC section 3: online and target networks, Adam,
// epsilon-greedy exploration, a replay buffer of compact states, and the
// sample-efficiency options of DqnConfig (Double DQN, Huber loss, reward
// scaling, n-step returns, a dueling head, prioritized replay, gradient
// clipping, soft target updates, Munchausen-DQN targets, a QR-DQN quantile
// head) and the loop rule against greedy cycles, each off by default. Its whole
// state saves to and restores from a `LearnerState` message; a restored learner
// continues bit-identically to one that never stopped. Not thread-safe.
#ifndef SCOE_COMMON_LEARNER_DQN_H_
#define SCOE_COMMON_LEARNER_DQN_H_

#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/learner/background_task.h"
#include "common/learner/dqn_config.h"
#include "common/learner/replay_buffer.h"
#include "common/nn/network.h"
#include "proto/dqn.pb.h"

namespace scoe {

struct TrainEpisodeResult {
  int score = 0;
  bool success = false;
  int steps = 0;
  int gradient_steps = 0;  // done during the episode
  double td_loss = 0;      // mean over those gradient steps, 0 if none
  int loop_closures = 0;   // greedy cycles the loop rule acted on
};

// What a greedy agent that is back at the state of time `prev` at time `now`
// gets until max_steps by repeating the steps prev+1..now, whose rewards are
// rewards[prev + 1 .. now]: the evaluator's closed-form score and its
// discounted value sum_k gamma^k r_k (k from 0, the step after `now`).
struct LoopContinuation {
  int score = 0;
  double value = 0;
};
LoopContinuation ContinueLoop(absl::Span<const float> rewards, int prev,
                              int now, int max_steps, double gamma);

class DqnLearner {
 public:
  // A fresh learner; `seed` seeds the weights, exploration and replay draws.
  static absl::StatusOr<std::unique_ptr<DqnLearner>> Create(
      const DqnConfig& config, const FactoryLayout& layout, uint64_t seed);
  // Restores a saved learner (validated: sizes, config, layout).
  static absl::StatusOr<std::unique_ptr<DqnLearner>> FromState(
      const LearnerState& state);

  DqnLearner(const DqnLearner&) = delete;
  DqnLearner& operator=(const DqnLearner&) = delete;

  // One epsilon-greedy training episode on `scenario` (must be valid).
  TrainEpisodeResult TrainEpisode(const Scenario& scenario);

  void SaveState(LearnerState* out) const;
  // The online weights as a model; `version` is stamped into it. A dueling
  // or quantile head is folded into an ordinary output layer of 6 Q-values
  // (ExportParams).
  Model ExportModel() const;

  const DqnConfig& config() const { return config_; }
  const FactoryLayout& layout() const { return layout_; }
  nn::Network& online() { return online_; }
  double epsilon() const { return Epsilon(config_, actions_); }
  int64_t actions() const { return actions_; }
  int64_t gradient_steps() const { return gradient_steps_; }
  int64_t episodes() const { return episodes_; }
  int64_t model_version() const { return model_version_; }
  void set_model_version(int64_t v) { model_version_ = v; }
  const ReplayBuffer& replay() const { return replay_; }

  // With `on`, each gradient step runs the target network's forward pass on a
  // second thread beside the online forward pass (they are independent).
  // Results are bit-identical either way; it only uses a second core.
  void set_parallel(bool on);

 private:
  DqnLearner(const DqnConfig& config, const FactoryLayout& layout);
  // `explored`: whether epsilon drew the action (rather than the argmax).
  int Act(const Factory& factory, const FactoryState& s, bool* explored);
  // An action at random, as epsilon draws it (loop rule "explore").
  int Explore();
  float TrainStep();
  // n-step: stores pending_[from..] as one transition.
  void Emit(size_t from, bool terminal);
  // Q-values (batch x actions), or with QR-DQN quantile values (batch x
  // quantiles x actions), from the network's outputs: the outputs
  // themselves, or the dueling aggregation written into `agg`.
  const float* QFrom(const std::vector<float>& raw, int batch,
                     std::vector<float>& agg) const;

  const DqnConfig config_;
  const FactoryLayout layout_;
  nn::Network online_;
  nn::Network target_;
  nn::Adam adam_;
  ReplayBuffer replay_;
  Rng rng_;
  int64_t actions_ = 0;
  int64_t gradient_steps_ = 0;
  int64_t episodes_ = 0;
  int64_t model_version_ = 0;
  const int quantiles_;     // per action: 1, or DqnConfig.quantiles
  const int head_outputs_;  // network outputs: (actions, + 1 if dueling)
                            // x quantiles_

  std::unique_ptr<BackgroundTask> background_;

  // n-step: this episode's one-step transitions not yet turned into n-step
  // ones (at most n_step), and gamma^k for k = 0..n_step.
  std::vector<Transition> pending_;
  std::vector<float> gamma_pow_;

  // Loop rule (DqnConfig.loop_rule), per episode: the time each cell was
  // last visited since the carried item last changed (-1: not since), and
  // the reward of the step at each time.
  const LoopRule loop_rule_;
  std::vector<int16_t> loop_seen_;
  std::vector<float> loop_rewards_;

  // Workspaces, allocated once.
  std::vector<float> obs_;               // one observation
  std::vector<float> q1_;                // its network outputs
  std::vector<float> q1_agg_, q1_mean_;  // dueling, QR-DQN: of q1_
  std::vector<float> batch_obs_;
  std::vector<float> batch_next_;
  std::vector<float> q_;
  std::vector<float> q_next_;
  std::vector<float> grad_;
  std::vector<float> targets_;
  std::vector<int> batch_actions_;
  std::vector<float> bootstrap_;      // gamma^k, 0 after success
  std::vector<float> q_next_online_;  // double DQN: online Q of next states
  std::vector<float> q_agg_, q_next_agg_, q_next_online_agg_;  // dueling
  // Munchausen: the target network's Q of the current states (and its
  // dueling aggregation).
  std::vector<float> q_cur_target_, q_cur_target_agg_;
  // QR-DQN: the Q-values (quantile means) that pick the next actions, those
  // actions, and the target quantiles (batch x quantiles).
  std::vector<float> q_next_mean_;
  std::vector<int> next_actions_;
  std::vector<float> quantile_targets_;
  std::vector<float> grad_q_;     // dueling: d(loss)/dQ before the head
  std::vector<int> batch_slots_;  // prioritized: the sampled slots
  std::vector<float> weights_;    // prioritized: IS weights
  std::vector<float> abs_td_;     // prioritized: |TD error|
  std::vector<float> clipped_;    // clipped gradient
};

// The network a learner with `config` (resolved) trains on `layout`: the
// model's network, with one more output (V) for a dueling head, and all of
// it per quantile for QR-DQN (outputs [quantile][A_0 .. A_5 (, V)]).
nn::NetworkConfig LearnerNetworkConfig(const DqnConfig& config,
                                       const FactoryLayout& layout);

// The model parameters of a learner's online parameters: the same vector,
// or with a dueling or quantile head folded into a plain output layer of 6
// Q-values (q_a = V + A_a - mean A and q_a = mean_i theta_i(a) are linear in
// the hidden layer: a dueling head folds per quantile, then each action's
// weights and bias are the mean of its quantile rows).
void ExportParams(const DqnConfig& config, absl::Span<const float> online,
                  google::protobuf::RepeatedField<float>* out);

// Rebuilds the network of a model (checks the parameter count).
absl::StatusOr<nn::Network> NetworkFromModel(const Model& model,
                                             const FactoryLayout& layout);
// Index of the largest of `n` values; ties go to the lowest index.
inline int ArgMax(const float* q, int n) {
  int best = 0;
  for (int a = 1; a < n; ++a) {
    if (q[a] > q[best]) best = a;
  }
  return best;
}

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_DQN_H_
