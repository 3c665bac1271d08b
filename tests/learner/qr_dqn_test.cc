// QR-DQN (DqnConfig.quantiles): the quantile Huber loss and its gradient on
// a hand-made batch against values computed by hand and against numeric
// differences, the target quantiles, one real gradient step redone by hand
// (with and without double DQN), the fold of the quantile head into the
// exported 6-output model, restore and two-core bit-identity, and the
// option's validation.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "common/learner/dqn_ops.h"
#include "common/nn/network.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/dqn_fixtures.h"

namespace scoe {
namespace {

using ::scoe::testing::AdamStepWithGrad;
using ::scoe::testing::HandStep;
using ::scoe::testing::HandStepOf;
using ::scoe::testing::MustCreate;
using ::scoe::testing::OneStepConfig;
using ::scoe::testing::Scenarios;
using ::scoe::testing::TinyConfig;
using ::testing::HasSubstr;

FactoryLayout Tiny(int max_steps = 30) {
  return ::scoe::testing::TinyLayout(max_steps);
}

DqnConfig TinyQr(int quantiles) {
  DqnConfig c = TinyConfig();
  c.set_quantiles(quantiles);
  return c;
}

// --- the loss by hand -------------------------------------------------------

// Two samples, two actions, N = 2 (tau 0.25, 0.75), kappa 1, weights (1,
// 0.5). theta is [b][i][a]. By hand, u_ij = y_j - theta_i:
//   0: a = 0, theta = (0, 1), y = (0.5, 3).
//      i 0: u = (0.5, 3), both >= 0: weight tau = 0.25;
//           L = (0.125, 2.5): 0.65625; L' = (0.5, 1): 0.375.
//      i 1: u = (-0.5, 2): weights (0.25, 0.75);
//           L = (0.125, 1.5): 1.15625; L' = (-0.5, 1): 0.625.
//      l_0 = (0.65625 + 1.15625) / 2 = 0.90625.
//   1: a = 1, theta = (-1, 2), y = (0, 0).
//      i 0: u = (1, 1): 0.25 * (0.5 + 0.5) = 0.25; L' sum 0.25 * 2 = 0.5.
//      i 1: u = (-2, -2): 0.25 * (1.5 + 1.5) = 0.75; L' 0.25 * -2 = -0.5.
//      l_1 = (0.25 + 0.75) / 2 = 0.5.
//   loss = (1 * 0.90625 + 0.5 * 0.5) / 2 = 0.578125;
//   grad = -w_b * (sum_j weight L') / N / B at the chosen actions:
//   sample 0: -0.375 / 4 = -0.09375, -0.625 / 4 = -0.15625;
//   sample 1: -0.5 * 0.5 / 4 = -0.0625, -0.5 * -0.5 / 4 = 0.0625.
TEST(QuantileHuberLossTest, HandMadeBatchByHand) {
  // [b][i][a]: the unchosen action's values must not matter.
  const std::vector<float> theta = {0, 7, 1, -7, 9, -1, 9, 2};
  const std::vector<int> chosen = {0, 1};
  const std::vector<float> targets = {0.5f, 3, 0, 0};
  const std::vector<float> weights = {1, 0.5f};
  std::vector<float> grad(8, 99), sample_loss(2);
  const float loss =
      QuantileHuberLoss(theta, 2, 2, 2, chosen, targets, weights, 1.0f,
                        absl::MakeSpan(grad), absl::MakeSpan(sample_loss));
  EXPECT_FLOAT_EQ(loss, 0.578125f);
  EXPECT_FLOAT_EQ(sample_loss[0], 0.90625f);
  EXPECT_FLOAT_EQ(sample_loss[1], 0.5f);
  const std::vector<float> want = {-0.09375f, 0,        -0.15625f, 0,
                                   0,         -0.0625f, 0,         0.0625f};
  for (int k = 0; k < 8; ++k) EXPECT_FLOAT_EQ(grad[k], want[k]) << k;

  // kappa 0, the plain quantile loss |tau - 1{u < 0}| |u|, unweighted:
  //   0: i 0: 0.25 * (0.5 + 3) = 0.875, L' 0.25 * 2 = 0.5;
  //      i 1: 0.25 * 0.5 + 0.75 * 2 = 1.625, L' -0.25 + 0.75 = 0.5;
  //      l_0 = 1.25.
  //   1: i 0: 0.25 * 2 = 0.5, L' 0.5; i 1: 0.25 * 4 = 1, L' -0.5;
  //      l_1 = 0.75.
  //   loss = (1.25 + 0.75) / 2 = 1.
  const float plain =
      QuantileHuberLoss(theta, 2, 2, 2, chosen, targets, {}, 0.0f,
                        absl::MakeSpan(grad), absl::MakeSpan(sample_loss));
  EXPECT_FLOAT_EQ(plain, 1.0f);
  EXPECT_FLOAT_EQ(sample_loss[0], 1.25f);
  EXPECT_FLOAT_EQ(sample_loss[1], 0.75f);
  const std::vector<float> want0 = {-0.125f, 0,       -0.125f, 0,
                                    0,       -0.125f, 0,       0.125f};
  for (int k = 0; k < 8; ++k) EXPECT_FLOAT_EQ(grad[k], want0[k]) << k;
}

// The gradient against central differences of the loss, for random values
// and both Huber regions (kappa 0.5 with values spread over [-2, 2]).
TEST(QuantileHuberLossTest, GradientMatchesNumericDifferences) {
  const int batch = 3, n = 5, actions = 4;
  Rng rng(7);
  std::vector<float> theta(batch * n * actions), targets(batch * n);
  for (float& v : theta) v = static_cast<float>(4 * rng.UniformDouble() - 2);
  for (float& v : targets) v = static_cast<float>(4 * rng.UniformDouble() - 2);
  const std::vector<int> chosen = {1, 3, 0};
  const std::vector<float> weights = {1, 0.3f, 0.8f};
  std::vector<float> grad(theta.size()), unused(theta.size());
  QuantileHuberLoss(theta, batch, n, actions, chosen, targets, weights, 0.5f,
                    absl::MakeSpan(grad), {});
  const float h = 1e-3f;
  for (size_t k = 0; k < theta.size(); ++k) {
    std::vector<float> up = theta, down = theta;
    up[k] += h;
    down[k] -= h;
    const double lu =
        QuantileHuberLoss(up, batch, n, actions, chosen, targets, weights, 0.5f,
                          absl::MakeSpan(unused), {});
    const double ld =
        QuantileHuberLoss(down, batch, n, actions, chosen, targets, weights,
                          0.5f, absl::MakeSpan(unused), {});
    EXPECT_NEAR(grad[k], (lu - ld) / (2 * h), 2e-4) << k;
  }
}

TEST(QuantileTargetsTest, MidpointsMeansAndTargetsByHand) {
  EXPECT_DOUBLE_EQ(QuantileMidpoint(0, 4), 0.125);
  EXPECT_DOUBLE_EQ(QuantileMidpoint(3, 4), 0.875);
  // Two samples, N = 2, 3 actions, [b][i][a].
  const std::vector<float> q = {1, 4, 0, 3, -2, 0, 0, 0, 5, 2, 2, -1};
  std::vector<float> means(6);
  QuantileMeans(q, 2, 2, 3, absl::MakeSpan(means));
  const std::vector<float> want_means = {2, 1, 0, 1, 1, 2};
  for (int k = 0; k < 6; ++k) EXPECT_FLOAT_EQ(means[k], want_means[k]) << k;
  // Sample 0 bootstraps (g 0.5) from action 0: y = 0.25 + 0.5 * (1, 3);
  // sample 1 succeeded: y = (-1, -1) whatever q says.
  const std::vector<int> next_actions = {0, 2};
  const std::vector<float> rewards = {0.25f, -1};
  const std::vector<float> bootstrap = {0.5f, 0};
  std::vector<float> y(4);
  QuantileTargets(q, 2, 2, 3, next_actions, rewards, bootstrap,
                  absl::MakeSpan(y));
  EXPECT_FLOAT_EQ(y[0], 0.75f);
  EXPECT_FLOAT_EQ(y[1], 1.75f);
  EXPECT_FLOAT_EQ(y[2], -1);
  EXPECT_FLOAT_EQ(y[3], -1);
}

// --- one real gradient step, redone by hand --------------------------------

// The learner's step on one known transition must equal an Adam step on the
// quantile Huber loss, written out here from the paper's formula, against
// the target quantiles of the saved target network at a* (the target's
// argmax of the quantile means, or the online network's with double DQN).
TEST(QrLearnerTest, GradientStepUsesTheQuantileTarget) {
  const int n = 4;
  const FactoryLayout l = Tiny(/*max_steps=*/1);
  auto sc = ParseScenario(l, "1,2");
  ASSERT_TRUE(sc.ok());

  // tau_fixed < 0: the midpoints; else every quantile at that tau (a
  // wrong loss the test must tell apart).
  auto expected = [&](const LearnerState& before, const Transition& t,
                      bool double_dqn, double tau_fixed) {
    HandStep h = HandStepOf(before, l, t);
    const int outs = n * kNumActions;
    std::vector<float> qt_next(outs), qo_next(outs), theta(outs);
    h.target.Forward(h.next, 1, absl::MakeSpan(qt_next));
    h.online.Forward(h.next, 1, absl::MakeSpan(qo_next));
    const std::vector<float>& pick = double_dqn ? qo_next : qt_next;
    int best = 0;
    double best_mean = -1e30;
    for (int a = 0; a < kNumActions; ++a) {
      double m = 0;
      for (int i = 0; i < n; ++i) m += pick[i * kNumActions + a];
      m /= n;
      if (m > best_mean) {
        best_mean = m;
        best = a;
      }
    }
    std::vector<double> y(n);
    for (int j = 0; j < n; ++j) {
      y[j] = static_cast<double>(t.reward * 0.01f) +
             0.9 * qt_next[j * kNumActions + best];
    }
    h.online.Forward(h.obs, 1, absl::MakeSpan(theta));
    std::vector<float> grad(outs, 0.0f);
    for (int i = 0; i < n; ++i) {
      const double tau = tau_fixed < 0 ? (i + 0.5) / n : tau_fixed;
      const double th = theta[i * kNumActions + t.action];
      double d = 0;
      for (int j = 0; j < n; ++j) {
        const double u = y[j] - th;
        const double huber_grad = std::clamp(u, -1.0, 1.0);  // kappa 1
        d += std::fabs(tau - (u < 0 ? 1.0 : 0.0)) * huber_grad;
      }
      grad[i * kNumActions + t.action] = static_cast<float>(-d / n);
    }
    return AdamStepWithGrad(before, h, grad);
  };
  auto max_diff = [](const std::vector<float>& a, const std::vector<float>& b) {
    double m = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      m = std::max(m, static_cast<double>(std::abs(a[i] - b[i])));
    }
    return m;
  };

  for (bool double_dqn : {false, true}) {
    DqnConfig c = OneStepConfig(/*replay_capacity=*/1);
    c.set_quantiles(n);
    c.set_reward_scale(0.01f);
    c.set_learning_rate(0.05f);
    c.set_double_dqn(double_dqn);
    for (uint64_t seed = 1; seed <= 4; ++seed) {
      auto learner = MustCreate(c, l, seed);
      for (int i = 0; i < 20; ++i) learner->TrainEpisode(*sc);
      LearnerState before;
      learner->SaveState(&before);
      learner->TrainEpisode(*sc);
      const Transition t = learner->replay().at(0);
      ASSERT_EQ(t.terminal, 0);  // truncated after one step: bootstraps
      const std::vector<float> got(learner->online().params().begin(),
                                   learner->online().params().end());
      const std::vector<float> want = expected(before, t, double_dqn, -1);
      ASSERT_EQ(got.size(), want.size());
      const double diff = max_diff(got, want);
      EXPECT_LT(diff, 1e-6) << "double " << double_dqn << " seed " << seed;
      const double median_diff =
          max_diff(got, expected(before, t, double_dqn, 0.5));
      std::printf(
          "[ info ] double %d seed %d: |learner - hand| %.3g, |learner - "
          "all-median loss| %.3g\n",
          double_dqn, static_cast<int>(seed), diff, median_diff);
      EXPECT_GT(median_diff, 100 * diff + 1e-7)
          << "seed " << seed << ": the step with every tau 0.5 is as close; "
          << "the test cannot tell the losses apart";
    }
  }
}

// --- the fold ---------------------------------------------------------------

// The exported model is a plain 6-output network whose Q-values are the
// means of the learner's quantiles (to float rounding) on random and real
// observations, and whose greedy actions are the learner's.
TEST(QrExportTest, FoldedModelIsTheMeanOfTheQuantiles) {
  const int n = 8;
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 12, 11);
  for (bool dueling : {false, true}) {
    DqnConfig c = TinyQr(n);
    c.set_dueling(dueling);
    auto learner = MustCreate(c, l, 5);
    for (const Scenario& s : scenarios) learner->TrainEpisode(s);
    ASSERT_GT(learner->gradient_steps(), 0);
    const Model model = learner->ExportModel();
    auto folded = NetworkFromModel(model, l);
    ASSERT_TRUE(folded.ok()) << folded.status();
    const int per = dueling ? kNumActions + 1 : kNumActions;
    ASSERT_EQ(learner->online().config().outputs, per * n);
    ASSERT_EQ(folded->config().outputs, kNumActions);

    const int in = folded->input_size();
    std::vector<std::vector<float>> observations;
    Rng rng(13);
    for (int k = 0; k < 20; ++k) {
      std::vector<float> obs(in);
      for (float& v : obs) v = static_cast<float>(rng.UniformDouble());
      observations.push_back(obs);
    }
    for (const Scenario& s : scenarios) {
      const Factory f(l, s);
      std::vector<float> obs(in);
      f.WriteObservation(f.Initial(), obs.data());
      observations.push_back(obs);
    }
    double max_err = 0;
    for (const std::vector<float>& obs : observations) {
      std::vector<float> raw(per * n), q(kNumActions);
      learner->online().Forward(obs, 1, absl::MakeSpan(raw));
      folded->Forward(obs, 1, absl::MakeSpan(q));
      std::vector<float> theta(kNumActions * n);
      if (dueling) {
        DuelingQ(raw, n, kNumActions, absl::MakeSpan(theta));
      } else {
        theta = raw;
      }
      double mean[kNumActions];
      float mean_f[kNumActions];
      for (int a = 0; a < kNumActions; ++a) {
        mean[a] = 0;
        for (int i = 0; i < n; ++i) mean[a] += theta[i * kNumActions + a];
        mean[a] /= n;
        mean_f[a] = static_cast<float>(mean[a]);
        const double err = std::abs(q[a] - mean[a]);
        max_err = std::max(max_err, err);
        EXPECT_NEAR(q[a], mean[a], 1e-5 * (1 + std::abs(mean[a])))
            << "dueling " << dueling << " action " << a;
      }
      EXPECT_EQ(ArgMax(q.data(), kNumActions), ArgMax(mean_f, kNumActions))
          << "dueling " << dueling;
    }
    std::printf("[ info ] dueling %d: max |folded - mean of quantiles| %.3g\n",
                dueling, max_err);
  }
}

// --- restore and two cores --------------------------------------------------

// With dueling, double DQN and prioritized replay the learner restores and
// runs on two cores bit-identically; its state keeps the whole quantile
// head, and the option changes the trajectory.
TEST(QrLearnerTest, CombinedOptionsRestoreAndParallelAreBitIdentical) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 16, 5);
  DqnConfig c = TinyQr(8);
  c.set_dueling(true);
  c.set_double_dqn(true);
  c.set_prioritized_replay(true);
  c.set_reward_scale(0.01f);
  c.set_target_tau(0.01f);
  c.set_grad_clip_norm(1.0f);
  c.set_n_step(2);
  const ::scoe::testing::ThreeWays runs =
      ::scoe::testing::TrainThreeWays(c, l, scenarios, 3);
  ASSERT_GT(runs.gradient_steps, 0);
  // The state keeps the whole head; the model has 6 outputs.
  Model model;
  ASSERT_TRUE(model.ParseFromString(runs.straight_model));
  EXPECT_EQ(runs.midway.online_size(),
            nn::ParamCount(LearnerNetworkConfig(runs.midway.config(), l)));
  EXPECT_GT(runs.midway.online_size(), model.params_size());
  EXPECT_TRUE(NetworkFromModel(model, l).ok());
  EXPECT_EQ(runs.restored_state, runs.straight_state);
  EXPECT_EQ(runs.parallel_state, runs.straight_state);
  const std::string& want = runs.straight_model;
  EXPECT_EQ(runs.restored_model, want);
  EXPECT_EQ(runs.parallel_model, want);

  DqnConfig off = c;
  off.clear_quantiles();
  EXPECT_NE(::scoe::testing::TrainedModel(off, l, scenarios, 3), want);
}

// --- configuration ----------------------------------------------------------

TEST(QrConfigTest, OffAddsNoByteAndOnResolvesTheDefaults) {
  DqnConfig unset;
  DqnConfig zero;
  zero.set_quantiles(0);
  auto a = ResolveDqnConfig(unset);
  auto b = ResolveDqnConfig(zero);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->SerializeAsString(), b->SerializeAsString());
  EXPECT_FALSE(a->has_quantiles());
  EXPECT_FALSE(a->has_quantile_huber_kappa());
  EXPECT_EQ(HeadQuantiles(*a), 1);
  for (const char* name : {"paper", "standard", "fast"}) {
    auto p = DqnPreset(name);
    ASSERT_TRUE(p.ok());
    EXPECT_FALSE(p->has_quantiles()) << name;
    EXPECT_FALSE(p->has_quantile_huber_kappa()) << name;
  }
  DqnConfig on;
  on.set_quantiles(32);
  auto r = ResolveDqnConfig(on);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(HeadQuantiles(*r), 32);
  EXPECT_FLOAT_EQ(r->quantile_huber_kappa(), 1.0f);
  // The fast preset with huber_delta 0 takes it (double DQN, dueling,
  // prioritized replay, soft target updates), with n-step and loop rules.
  DqnConfig fast = *DqnPreset("fast");
  fast.set_quantiles(32);
  fast.set_huber_delta(0);
  EXPECT_TRUE(ResolveDqnConfig(fast).ok());
  fast.set_loop_rule("mark");
  EXPECT_TRUE(ResolveDqnConfig(fast).ok());
  fast.set_loop_rule("explore");
  fast.set_n_step(3);
  EXPECT_TRUE(ResolveDqnConfig(fast).ok());
  DqnConfig edges;
  for (int q : {2, kMaxQuantiles}) {
    edges.set_quantiles(q);
    EXPECT_TRUE(ResolveDqnConfig(edges).ok()) << q;
  }
  edges.set_quantile_huber_kappa(0);
  EXPECT_TRUE(ResolveDqnConfig(edges).ok());
}

TEST(QrConfigTest, BadValuesAndCombinationsNameTheField) {
  struct Case {
    const char* field;
    const char* allowed;
    void (*set)(DqnConfig*);
  };
  const Case cases[] = {
      {"dqn.quantiles: 1 is out of range", "allowed 2 to 200, or 0 for off",
       [](DqnConfig* c) { c->set_quantiles(1); }},
      {"dqn.quantiles: 201 is out of range", "allowed 2 to 200, or 0 for off",
       [](DqnConfig* c) { c->set_quantiles(201); }},
      {"dqn.quantiles: -4 is out of range", "allowed 2 to 200, or 0 for off",
       [](DqnConfig* c) { c->set_quantiles(-4); }},
      {"dqn.quantile_huber_kappa", "allowed 0 to 1e+06",
       [](DqnConfig* c) { c->set_quantile_huber_kappa(-0.5f); }},
      {"dqn.quantile_huber_kappa", "allowed 0 to 1e+06",
       [](DqnConfig* c) { c->set_quantile_huber_kappa(2e6f); }},
      {"dqn.quantiles:", "does not combine with munchausen",
       [](DqnConfig* c) { c->set_munchausen(true); }},
      {"dqn.quantiles:", "needs huber_delta 0 (huber_delta is 1",
       [](DqnConfig* c) { c->set_huber_delta(1); }},
  };
  for (const Case& k : cases) {
    DqnConfig c;
    c.set_quantiles(8);
    k.set(&c);
    auto r = ResolveDqnConfig(c);
    ASSERT_FALSE(r.ok()) << k.field;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.field));
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.allowed));
  }
  // The kappa without the option is an error, not silently unused.
  DqnConfig kappa_only;
  kappa_only.set_quantile_huber_kappa(0.5f);
  auto r = ResolveDqnConfig(kappa_only);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()),
              HasSubstr("dqn.quantile_huber_kappa: set while quantiles is "
                        "off"));
  // Creating a learner reports the same error; so does the robust/fast
  // learner with its huber_delta left at 1.
  DqnConfig fast = *DqnPreset("fast");
  fast.set_quantiles(32);
  auto learner = DqnLearner::Create(fast, Tiny(), 1);
  ASSERT_FALSE(learner.ok());
  EXPECT_THAT(std::string(learner.status().message()),
              HasSubstr("dqn.quantiles: needs huber_delta 0"));
}

}  // namespace
}  // namespace scoe
