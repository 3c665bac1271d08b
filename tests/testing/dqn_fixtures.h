// Small DQN set-ups shared by the learner, evaluation and runner tests: a
// tiny layout and a tiny network that trains in milliseconds, a learner that
// must exist, random valid scenarios from a seed, and one gradient step of a
// saved learner redone by hand. gtest-free: a programming error in a
// fixture aborts with the status.
#ifndef SCOE_TESTS_TESTING_DQN_FIXTURES_H_
#define SCOE_TESTS_TESTING_DQN_FIXTURES_H_

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"
#include "common/learner/replay_buffer.h"
#include "proto/dqn.pb.h"

namespace scoe::testing {

// 3x4, start (1,0), A at (0,0) holds the item, B at (2,3) finishes it; one
// obstacle. With the obstacle at (1,2) the optimum is P E S E D (5 actions).
inline constexpr char kTinyLayout[] =
    "rows: 3 cols: 4 start { x: 1 y: 0 } num_obstacles: 1 max_steps: 30\n"
    "workstations { type: 'A' cell { x: 0 y: 0 } }\n"
    "workstations { type: 'B' cell { x: 2 y: 3 } }\n"
    "items { start_workstation: 0 sequence: 'B' }\n";

// Aborts with the status if `r` is not ok; else its value.
template <typename T>
T MustOk(absl::StatusOr<T> r, const char* what) {
  if (!r.ok()) {
    std::fprintf(stderr, "%s: %s\n", what, r.status().ToString().c_str());
    std::abort();
  }
  return *std::move(r);
}

inline FactoryLayout TinyLayout(int max_steps = 30) {
  FactoryLayout out = MustOk(ParseLayout(kTinyLayout, "tiny"), "ParseLayout");
  if (auto s = SetMaxSteps(max_steps, &out); !s.ok()) {
    std::fprintf(stderr, "SetMaxSteps: %s\n", s.ToString().c_str());
    std::abort();
  }
  return out;
}

// One 8-filter conv layer and 16 dense units, a 300-transition replay
// buffer, batches of 8, warm-up 40, target sync every 25, epsilon decayed
// over 500 actions.
inline DqnConfig TinyConfig() {
  DqnConfig c;
  c.mutable_network()->set_conv_layers(1);
  c.mutable_network()->set_filters(8);
  c.mutable_network()->set_padding("same");
  c.mutable_network()->set_dense_units(16);
  c.set_learning_rate(1e-3f);
  c.set_replay_capacity(300);
  c.set_batch_size(8);
  c.set_train_every(2);
  c.set_warmup(40);
  c.set_target_sync(25);
  c.set_epsilon_decay_actions(500);
  return c;
}

// TinyConfig for redoing one gradient step by hand: a replay of
// `replay_capacity` slots, minibatches of 1, a step after every action,
// greedy actions, gamma 0.9, no target sync within a test.
inline DqnConfig OneStepConfig(int replay_capacity) {
  DqnConfig c = TinyConfig();
  c.set_replay_capacity(replay_capacity);
  c.set_batch_size(1);
  c.set_warmup(1);
  c.set_train_every(1);
  c.set_gamma(0.9f);
  c.set_epsilon_start(0);
  c.set_epsilon_end(0);
  c.set_target_sync(1000000);
  return c;
}

// DqnLearner::Create, aborting with its error if it fails.
inline std::unique_ptr<DqnLearner> MustCreate(const DqnConfig& c,
                                              const FactoryLayout& l,
                                              uint64_t seed) {
  auto r = DqnLearner::Create(c, l, seed);
  if (!r.ok()) {
    std::fprintf(stderr, "DqnLearner::Create: %s\n",
                 r.status().ToString().c_str());
    std::abort();
  }
  return std::move(*r);
}

// `n` valid scenarios of `l`, sampled from Rng(seed).
inline std::vector<Scenario> Scenarios(const FactoryLayout& l, int n,
                                       uint64_t seed) {
  ScenarioSpace space(l);
  Rng rng(seed);
  std::vector<Scenario> out;
  for (int i = 0; i < n; ++i) out.push_back(space.Sample(rng));
  return out;
}

// One learner of a config trained three ways on the same scenarios: straight
// through, on two cores (set_parallel), and restored (through the wire
// format) from the straight one's state after the first half. The final
// learner states and models, serialized, and the state at half-way.
struct ThreeWays {
  std::string straight_state, restored_state, parallel_state;
  std::string straight_model, restored_model, parallel_model;
  LearnerState midway;
  int64_t gradient_steps = 0;  // of the straight learner
};
inline ThreeWays TrainThreeWays(const DqnConfig& c, const FactoryLayout& l,
                                const std::vector<Scenario>& scenarios,
                                uint64_t seed) {
  auto straight = MustCreate(c, l, seed);
  auto parallel = MustCreate(c, l, seed);
  parallel->set_parallel(true);
  const size_t half = scenarios.size() / 2;
  for (size_t i = 0; i < half; ++i) {
    straight->TrainEpisode(scenarios[i]);
    parallel->TrainEpisode(scenarios[i]);
  }
  ThreeWays out;
  straight->SaveState(&out.midway);
  LearnerState wire;
  if (!wire.ParseFromString(out.midway.SerializeAsString())) {
    std::fprintf(stderr, "TrainThreeWays: the state does not parse\n");
    std::abort();
  }
  auto restored = MustOk(DqnLearner::FromState(wire), "FromState");
  for (size_t i = half; i < scenarios.size(); ++i) {
    straight->TrainEpisode(scenarios[i]);
    parallel->TrainEpisode(scenarios[i]);
    restored->TrainEpisode(scenarios[i]);
  }
  LearnerState state;
  straight->SaveState(&state);
  out.straight_state = state.SerializeAsString();
  restored->SaveState(&state);
  out.restored_state = state.SerializeAsString();
  parallel->SaveState(&state);
  out.parallel_state = state.SerializeAsString();
  out.straight_model = straight->ExportModel().SerializeAsString();
  out.restored_model = restored->ExportModel().SerializeAsString();
  out.parallel_model = parallel->ExportModel().SerializeAsString();
  out.gradient_steps = straight->gradient_steps();
  return out;
}

// The model a learner of `c` exports after one episode on each of
// `scenarios`, serialised: what an option's test compares against the same
// learner without the option.
inline std::string TrainedModel(const DqnConfig& c, const FactoryLayout& l,
                                const std::vector<Scenario>& scenarios,
                                uint64_t seed) {
  auto learner = MustCreate(c, l, seed);
  for (const Scenario& s : scenarios) learner->TrainEpisode(s);
  return learner->ExportModel().SerializeAsString();
}

// A saved learner's online and target networks (its whole head: a dueling
// head's V, QR-DQN's quantiles) and the observations of one transition's
// state and next state.
struct HandStep {
  nn::Network online;
  nn::Network target;
  std::vector<float> obs, next;
};
inline HandStep HandStepOf(const LearnerState& before, const FactoryLayout& l,
                           const Transition& t) {
  nn::Network online(LearnerNetworkConfig(before.config(), l));
  if (static_cast<size_t>(before.online_size()) != online.params().size() ||
      before.target_size() != before.online_size()) {
    std::fprintf(stderr, "HandStepOf: the state's sizes do not match\n");
    std::abort();
  }
  std::memcpy(online.params().data(), before.online().data(),
              sizeof(float) * online.num_params());
  nn::Network target = online;
  std::memcpy(target.params().data(), before.target().data(),
              sizeof(float) * target.num_params());
  HandStep h{std::move(online), std::move(target), {}, {}};
  h.obs.resize(h.online.input_size());
  h.next.resize(h.online.input_size());
  const Factory f(l, t.obstacles());
  f.WriteObservation(t.state, h.obs.data());
  f.WriteObservation(t.next, h.next.data());
  return h;
}

// The online parameters after one Adam step from `before`'s moments on the
// loss whose gradient with respect to the network's outputs on `h.obs` is
// `grad` (h.online must have run its forward pass on h.obs last).
inline std::vector<float> AdamStepWithGrad(const LearnerState& before,
                                           HandStep& h,
                                           absl::Span<const float> grad) {
  h.online.Backward(grad, 1);
  nn::AdamConfig ac;
  ac.learning_rate = before.config().learning_rate();
  ac.epsilon = before.config().adam_epsilon();
  nn::Adam adam(h.online.num_params(), ac);
  std::memcpy(adam.m().data(), before.adam_m().data(),
              sizeof(float) * adam.m().size());
  std::memcpy(adam.v().data(), before.adam_v().data(),
              sizeof(float) * adam.v().size());
  adam.set_step(before.adam_step());
  adam.Step(h.online.params(), h.online.grads());
  return std::vector<float>(h.online.params().begin(), h.online.params().end());
}

// The online parameters after one Adam step from `before`'s moments on the
// squared error of Q(obs, action) against `y`.
inline std::vector<float> AdamStepByHand(const LearnerState& before,
                                         HandStep& h, int action, float y) {
  std::vector<float> q(kNumActions), grad(kNumActions);
  h.online.Forward(h.obs, 1, absl::MakeSpan(q));
  const std::vector<int> actions = {action};
  const std::vector<float> targets = {y};
  nn::SelectedActionMse(q, 1, kNumActions, actions, targets,
                        absl::MakeSpan(grad));
  return AdamStepWithGrad(before, h, grad);
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_DQN_FIXTURES_H_
