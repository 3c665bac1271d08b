// Behaviour cloning of the exact planner (issue 33, "the learner's
// ceiling"): trains the agent's network by supervised learning to output the
// planner's optimal actions, to measure whether the architecture can
// represent a near-perfect greedy policy at all. Demonstrations are the
// states along one optimal trajectory of each scenario; DAgger rounds add
// the states the current greedy policy visits on fresh scenarios where it is
// not optimal, each labelled by the planner (Expert). The loss is the
// negative log of the softmax mass on the set of optimal actions, so any
// shortest continuation counts as right. Scenarios come from one half of the
// sealed split (scenario_split.h). Every random draw derives from the seed;
// single-threaded, so a run is a function of its options alone.
#ifndef SCOE_COMMON_IMITATION_IMITATION_H_
#define SCOE_COMMON_IMITATION_IMITATION_H_

#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/smart_factory.h"
#include "common/imitation/scenario_split.h"
#include "proto/dqn.pb.h"

namespace scoe {

struct ImitationOptions {
  uint64_t seed = 1;
  // Scenarios are drawn from this half of the layout's valid scenarios.
  HalfSelection half = HalfSelection::kTraining;
  // The network (resolved as DqnConfig.network is; default: the presets').
  NetworkSpec network;
  // Scenarios whose optimal trajectories seed the data set; >= 1.
  int scenarios = 20000;
  // Gradient steps on the demonstrations; >= 0.
  int64_t steps = 20000;
  // DAgger rounds after that; each rolls the greedy policy out on
  // `dagger_scenarios` scenarios not drawn before (the half's draw order
  // wraps around when it runs out), adds the states of every episode that
  // is not optimal (its visited states and its optimal trajectory) and
  // trains `dagger_steps` more steps on everything gathered. >= 0 each.
  int dagger_rounds = 4;
  int dagger_scenarios = 20000;
  int64_t dagger_steps = 10000;
  // Minibatch size, 1..4096; Adam learning rate, (0, 1].
  int batch = 64;
  double learning_rate = 1e-3;
  // With dagger_rounds > 0 and a final rate in (0, 1]: round r trains at
  // learning_rate * (final / learning_rate)^(r / dagger_rounds), so the
  // last round at the final rate (Adam's moments carry over). 0 (default):
  // learning_rate throughout.
  double final_learning_rate = 0;
};

// The options' ranges; the error names the option.
absl::Status ValidateImitationOptions(const ImitationOptions& options);

// One labelled state: the scenario, the state, the optimal actions (bit a).
struct LabelledState {
  uint64_t obstacles = 0;
  FactoryState state;
  uint8_t optimal = 0;
};

// What a phase did (the demonstrations are round 0).
struct ImitationRound {
  int round = 0;
  // DAgger rounds: the greedy policy before training on them, on the
  // round's scenarios: episodes, successes, optimal episodes.
  int64_t rolled_out = 0;
  int64_t successes = 0;
  int64_t optimal = 0;
  int64_t added_states = 0;  // labelled states added this round
  int64_t data_size = 0;     // labelled states after it
  double mean_loss = 0;      // over the round's last 1,000 steps (or all)
  // Share of the data set whose greedy action is optimal, after training.
  double train_accuracy = 0;
  double seconds = 0;  // wall-clock since the start
};

using ImitationProgress = std::function<void(const ImitationRound&)>;

struct ImitationResult {
  Model model;  // the trained network (plain 6-output head)
  std::vector<ImitationRound> rounds;
};

// loss = mean_b -ln(sum_{a in set_b} softmax(logits_b)_a); writes
// grad = d(loss)/d(logits): (p_k - [k in set] p_k / P_set) / batch. Every
// set must be non-empty. In double, in index order.
float OptimalSetCrossEntropy(absl::Span<const float> logits, int batch,
                             int outputs, absl::Span<const uint8_t> sets,
                             absl::Span<float> grad);

// The states of one optimal trajectory of `obstacles` (the lowest-index
// optimal action at each step), each with its optimal-action set.
std::vector<LabelledState> OptimalTrajectory(const FactoryLayout& layout,
                                             uint64_t obstacles);

// Trains a network on `layout` (its valid scenarios in options.half).
absl::StatusOr<ImitationResult> TrainImitation(
    const FactoryLayout& layout, const ImitationOptions& options,
    const ImitationProgress& progress = nullptr);

}  // namespace scoe

#endif  // SCOE_COMMON_IMITATION_IMITATION_H_
