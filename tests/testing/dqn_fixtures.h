// Small DQN set-ups shared by the learner, evaluation and runner tests: a
// tiny network that trains in milliseconds, a learner that must exist, and
// random valid scenarios from a seed. gtest-free: a programming error in a
// fixture aborts with the status.
#ifndef SCOE_TESTS_TESTING_DQN_FIXTURES_H_
#define SCOE_TESTS_TESTING_DQN_FIXTURES_H_

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <utility>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/learner/dqn.h"
#include "proto/dqn.pb.h"

namespace scoe::testing {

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

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_DQN_FIXTURES_H_
