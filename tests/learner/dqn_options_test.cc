// The sample-efficiency options of the DQN learner (issue 9), each against a
// hand computation or a naive reference: the TD loss, the dueling head (its
// gradient numerically, its export fold), gradient clipping, Polyak updates,
// n-step returns, Double DQN targets, the sum tree's sampling frequencies,
// prioritized replay's save/restore; and validation of every new field.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/eval/evaluator.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "common/learner/dqn_ops.h"
#include "common/learner/replay_buffer.h"
#include "common/learner/sum_tree.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/testing/dqn_fixtures.h"

namespace scoe {
namespace {

using ::scoe::testing::AdamStepByHand;
using ::scoe::testing::HandStep;
using ::scoe::testing::HandStepOf;
using ::scoe::testing::MustCreate;
using ::scoe::testing::OneStepConfig;
using ::scoe::testing::Scenarios;
using ::scoe::testing::TinyConfig;

using ::google::protobuf::util::MessageDifferencer;
using ::testing::HasSubstr;

FactoryLayout Tiny(int max_steps = 30) {
  return ::scoe::testing::TinyLayout(max_steps);
}

// TinyConfig with every option switched on (n-step returns too).
DqnConfig TinyAllOptions() {
  DqnConfig c = TinyConfig();
  c.set_double_dqn(true);
  c.set_huber_delta(1.0f);
  c.set_reward_scale(0.01f);
  c.set_n_step(3);
  c.set_dueling(true);
  c.set_prioritized_replay(true);
  c.set_priority_beta_actions(2000);
  c.set_grad_clip_norm(1.0f);
  c.set_target_tau(0.01f);
  return c;
}

// --- configuration --------------------------------------------------------

TEST(DqnOptionsConfigTest, OffInPaperAndStandardOnInFast) {
  for (const char* name : {"paper", "standard"}) {
    auto c = DqnPreset(name);
    ASSERT_TRUE(c.ok());
    EXPECT_FALSE(c->double_dqn()) << name;
    EXPECT_EQ(c->huber_delta(), 0) << name;
    EXPECT_EQ(c->reward_scale(), 1) << name;
    EXPECT_EQ(c->n_step(), 1) << name;
    EXPECT_FALSE(c->dueling()) << name;
    EXPECT_FALSE(c->prioritized_replay()) << name;
    EXPECT_EQ(c->grad_clip_norm(), 0) << name;
    EXPECT_EQ(c->target_tau(), 0) << name;
  }
  auto fast = DqnPreset("fast");
  ASSERT_TRUE(fast.ok()) << fast.status();
  DqnConfig standard = *DqnPreset("standard");
  EXPECT_FALSE(MessageDifferencer::Equals(*fast, standard));
}

TEST(DqnOptionsConfigTest, EachFieldIsValidatedByName) {
  struct Case {
    const char* field;
    void (*set)(DqnConfig*);
  };
  const Case cases[] = {
      {"dqn.huber_delta", [](DqnConfig* c) { c->set_huber_delta(-1); }},
      {"dqn.reward_scale", [](DqnConfig* c) { c->set_reward_scale(0); }},
      {"dqn.reward_scale", [](DqnConfig* c) { c->set_reward_scale(2000); }},
      {"dqn.n_step", [](DqnConfig* c) { c->set_n_step(0); }},
      {"dqn.n_step", [](DqnConfig* c) { c->set_n_step(101); }},
      {"dqn.priority_alpha", [](DqnConfig* c) { c->set_priority_alpha(1.5); }},
      {"dqn.priority_beta_start",
       [](DqnConfig* c) { c->set_priority_beta_start(-0.1f); }},
      {"dqn.priority_beta_actions",
       [](DqnConfig* c) { c->set_priority_beta_actions(0); }},
      {"dqn.priority_epsilon",
       [](DqnConfig* c) { c->set_priority_epsilon(0); }},
      {"dqn.grad_clip_norm", [](DqnConfig* c) { c->set_grad_clip_norm(-1); }},
      {"dqn.target_tau", [](DqnConfig* c) { c->set_target_tau(1.5f); }},
  };
  for (const Case& k : cases) {
    DqnConfig c;
    k.set(&c);
    auto r = ResolveDqnConfig(c);
    ASSERT_FALSE(r.ok()) << k.field;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.field));
    EXPECT_THAT(std::string(r.status().message()), HasSubstr("allowed"));
  }
}

// --- loss -----------------------------------------------------------------

TEST(TdLossTest, HuberAndWeightedSquaredErrorByHand) {
  // Two samples, 3 outputs; chosen q values 2.5 (target 2) and 1 (target 4).
  const std::vector<float> q = {0, 2.5f, 0, 1, 0, 0};
  const std::vector<int> actions = {1, 0};
  const std::vector<float> targets = {2, 4};
  std::vector<float> grad(6), abs_td(2);
  // Huber, delta 1: 0.5 * 0.5^2 = 0.125 and 1 * (3 - 0.5) = 2.5.
  float loss = TdLoss(q, 2, 3, actions, targets, {}, 1.0f, absl::MakeSpan(grad),
                      absl::MakeSpan(abs_td));
  EXPECT_FLOAT_EQ(loss, (0.125f + 2.5f) / 2);
  EXPECT_EQ(grad, (std::vector<float>{0, 0.25f, 0, -0.5f, 0, 0}));
  EXPECT_EQ(abs_td, (std::vector<float>{0.5f, 3}));
  // Squared error with weights 0.5 and 1: (0.5 * 0.25 + 9) / 2.
  const std::vector<float> w = {0.5f, 1};
  loss = TdLoss(q, 2, 3, actions, targets, w, 0.0f, absl::MakeSpan(grad), {});
  EXPECT_FLOAT_EQ(loss, 4.5625f);
  EXPECT_EQ(grad, (std::vector<float>{0, 0.25f, 0, -3, 0, 0}));
  // Unweighted squared error is the nn library's MSE, bit for bit.
  std::vector<float> ref(6);
  const float ref_loss =
      nn::SelectedActionMse(q, 2, 3, actions, targets, absl::MakeSpan(ref));
  loss = TdLoss(q, 2, 3, actions, targets, {}, 0.0f, absl::MakeSpan(grad), {});
  EXPECT_EQ(loss, ref_loss);
  EXPECT_EQ(grad, ref);
}

// --- dueling head ---------------------------------------------------------

TEST(DuelingTest, AggregationByHand) {
  // A = 1..6 (mean 3.5), V = 10.
  const std::vector<float> raw = {1, 2, 3, 4, 5, 6, 10};
  std::vector<float> q(6);
  DuelingQ(raw, 1, 6, absl::MakeSpan(q));
  EXPECT_EQ(q, (std::vector<float>{7.5f, 8.5f, 9.5f, 10.5f, 11.5f, 12.5f}));
  const std::vector<float> dq = {1, 0, 0, 0, 0, 2};
  std::vector<float> draw(7);
  DuelingBackward(dq, 1, 6, absl::MakeSpan(draw));
  EXPECT_EQ(draw,
            (std::vector<float>{0.5f, -0.5f, -0.5f, -0.5f, -0.5f, 1.5f, 3.0f}));
}

// The whole dueling network's parameter gradient against central
// differences of L = sum_b sum_a c[b][a] Q[b][a].
TEST(DuelingTest, NetworkGradientMatchesNumericGradient) {
  const FactoryLayout l = Tiny();
  DqnConfig c = TinyConfig();
  c.set_dueling(true);
  auto rc = ResolveDqnConfig(c);
  ASSERT_TRUE(rc.ok());
  nn::Network net(LearnerNetworkConfig(*rc, l));
  ASSERT_EQ(net.config().outputs, 7);
  Rng rng(3);
  net.InitParams(rng);
  const int batch = 3, in = net.input_size();
  std::vector<float> x(static_cast<size_t>(batch) * in);
  for (float& v : x) v = rng.UniformFloat();
  std::vector<float> coef(batch * 6);
  for (float& v : coef) v = rng.UniformFloat() * 2 - 1;
  std::vector<float> raw(batch * 7), q(batch * 6), draw(batch * 7);
  auto loss = [&]() {
    net.Forward(x, batch, absl::MakeSpan(raw));
    DuelingQ(raw, batch, 6, absl::MakeSpan(q));
    double s = 0;
    for (int i = 0; i < batch * 6; ++i)
      s += static_cast<double>(coef[i]) * q[i];
    return s;
  };
  loss();
  DuelingBackward(coef, batch, 6, absl::MakeSpan(draw));
  net.Backward(draw, batch);
  const std::vector<float> analytic(net.grads().begin(), net.grads().end());
  // Every parameter of the output layer (where the head acts) and a sample
  // of the rest. As in tests/nn: within one ReLU pattern the loss is linear
  // in any one weight, so the analytic value must match the forward,
  // backward or central difference (h = 3e-4); a weight with kinks on both
  // sides may miss, and up to 2% of them may.
  const int n = net.num_params();
  const int head_start = n - (16 + 1) * 7;
  const double base = loss();
  int checked = 0, misses = 0;
  for (int i = 0; i < n; i += (i >= head_start ? 1 : 37)) {
    const float keep = net.params()[i];
    net.params()[i] = keep + 3e-4f;
    const double up = loss();
    const double hi = double{net.params()[i]} - keep;
    net.params()[i] = keep - 3e-4f;
    const double down = loss();
    const double lo = double{keep} - net.params()[i];
    net.params()[i] = keep;
    auto near = [&](double numeric) {
      return std::abs(numeric - analytic[i]) <= 2e-3 + 1e-2 * std::abs(numeric);
    };
    if (!near((up - base) / hi) && !near((base - down) / lo) &&
        !near((up - down) / (hi + lo))) {
      ++misses;
      std::fprintf(stderr, "parameter %d: analytic %g, central %g (a miss)\n",
                   i, analytic[i], (up - down) / (hi + lo));
    }
    ++checked;
  }
  EXPECT_GT(checked, 7 * 17);
  EXPECT_LE(misses, checked / 50);
  // V's bias moves every Q alike: its gradient is the sum of all coef.
  double coef_sum = 0;
  for (float v : coef) coef_sum += v;
  EXPECT_NEAR(analytic[n - 1], coef_sum, 1e-4);
}

// The exported (folded) model computes the dueling Q-values with a plain
// 6-output network.
TEST(DuelingTest, ExportedModelFoldsTheHead) {
  const FactoryLayout l = Tiny();
  DqnConfig c = TinyConfig();
  c.set_dueling(true);
  auto learner = MustCreate(c, l, 4);
  for (const Scenario& s : Scenarios(l, 10, 5)) learner->TrainEpisode(s);
  ASSERT_GT(learner->gradient_steps(), 0);
  const Model m = learner->ExportModel();
  auto plain = NetworkFromModel(m, l);
  ASSERT_TRUE(plain.ok()) << plain.status();
  EXPECT_EQ(plain->config().outputs, 6);
  EXPECT_EQ(plain->num_params(), learner->online().num_params() - 17);
  const int batch = 4, in = plain->input_size();
  Rng rng(6);
  std::vector<float> x(static_cast<size_t>(batch) * in);
  for (float& v : x) v = rng.UniformFloat();
  std::vector<float> raw(batch * 7), q(batch * 6), folded(batch * 6);
  learner->online().Forward(x, batch, absl::MakeSpan(raw));
  DuelingQ(raw, batch, 6, absl::MakeSpan(q));
  plain->Forward(x, batch, absl::MakeSpan(folded));
  for (int i = 0; i < batch * 6; ++i) {
    EXPECT_NEAR(folded[i], q[i], 1e-4 + 1e-5 * std::abs(q[i])) << i;
  }
}

// --- clipping, Polyak, discounted sums ------------------------------------

TEST(DqnOpsTest, ClipByNormByHand) {
  const std::vector<float> v = {3, 0, -4};
  std::vector<float> out(3);
  EXPECT_DOUBLE_EQ(ClipByNorm(v, 1.0, absl::MakeSpan(out)), 5.0);
  EXPECT_FLOAT_EQ(out[0], 0.6f);
  EXPECT_EQ(out[1], 0.0f);
  EXPECT_FLOAT_EQ(out[2], -0.8f);
  EXPECT_NEAR(L2Norm(out), 1.0, 1e-6);
  EXPECT_DOUBLE_EQ(ClipByNorm(v, 10.0, absl::MakeSpan(out)), 5.0);
  EXPECT_EQ(out, v);
}

TEST(DqnOpsTest, PolyakUpdateByHand) {
  const std::vector<float> online = {1, 2};
  std::vector<float> target = {5, -2};
  PolyakUpdate(online, 0.25f, absl::MakeSpan(target));
  EXPECT_FLOAT_EQ(target[0], 0.25f * 1 + 0.75f * 5);  // 4
  EXPECT_FLOAT_EQ(target[1], 0.25f * 2 - 0.75f * 2);  // -1
  PolyakUpdate(online, 1.0f, absl::MakeSpan(target));
  EXPECT_EQ(target, online);
}

TEST(DqnOpsTest, DiscountedSumByHand) {
  // Move, move, finish: -1 - 0.9 + 0.81 * 100.
  const std::vector<float> r = {-1, -1, 100};
  EXPECT_NEAR(DiscountedSum(r, 0.9), 79.1, 1e-12);
  EXPECT_NEAR(DiscountedSum(absl::MakeConstSpan(r.data(), 1), 0.9), -1, 0);
}

// --- n-step returns -------------------------------------------------------

// Random play without training, once with one-step and once with 3-step
// transitions (the same rng draws, so the same episodes): every 3-step record
// must be the naive n-step transition built from the one-step records,
// at success (no bootstrap, fewer steps) and at truncation (bootstrap from the
// last state, fewer steps) alike.
TEST(NStepTest, TransitionsMatchANaiveReference) {
  const FactoryLayout l = Tiny(/*max_steps=*/12);
  DqnConfig c = TinyConfig();
  c.set_replay_capacity(100000);
  c.set_warmup(10000000);
  c.set_epsilon_decay_actions(1000000000);
  c.set_gamma(0.9f);
  const std::vector<Scenario> scenarios = Scenarios(l, 300, 8);
  auto one = MustCreate(c, l, 9);
  c.set_n_step(3);
  auto three = MustCreate(c, l, 9);
  std::vector<TrainEpisodeResult> results;
  for (const Scenario& s : scenarios) {
    results.push_back(one->TrainEpisode(s));
    three->TrainEpisode(s);
  }
  const ReplayBuffer& a = one->replay();
  const ReplayBuffer& b = three->replay();
  ASSERT_EQ(a.size(), b.size());
  int pos = 0, terminal_short = 0, truncated_short = 0, full = 0;
  for (const TrainEpisodeResult& r : results) {
    for (int t = 0; t < r.steps; ++t) {
      const int k = std::min(3, r.steps - t);
      double want = 0, g = 1;
      for (int i = 0; i < k; ++i) {
        want += g * a.at(pos + t + i).reward;
        g *= 0.9;
      }
      const Transition& got = b.at(pos + t);
      ASSERT_EQ(got.state, a.at(pos + t).state);
      ASSERT_EQ(got.action, a.at(pos + t).action);
      ASSERT_EQ(got.obstacles(), a.at(pos + t).obstacles());
      ASSERT_EQ(got.next, a.at(pos + t + k - 1).next);
      ASSERT_EQ(got.steps, k);
      ASSERT_FLOAT_EQ(got.reward, static_cast<float>(want));
      const bool terminal = r.success && t + k == r.steps;
      ASSERT_EQ(got.terminal, terminal ? 1 : 0);
      if (k < 3) ++(r.success ? terminal_short : truncated_short);
      if (k == 3) ++full;
    }
    pos += r.steps;
  }
  EXPECT_GT(terminal_short, 0);
  EXPECT_GT(truncated_short, 0);
  EXPECT_GT(full, 0);
}

// --- Double DQN and n-step targets in a real gradient step ----------------

// One gradient step on one known transition, redone by hand from the saved
// learner state: the target must be r * scale + gamma^k Q_target(s', a*),
// a* = argmax_a Q_online(s', a), and differ from the plain max target.
TEST(DoubleDqnTest, TargetUsesOnlineArgmaxAndTargetValue) {
  const FactoryLayout l = Tiny(/*max_steps=*/1);
  DqnConfig c = OneStepConfig(/*replay_capacity=*/1);
  c.set_double_dqn(true);
  c.set_reward_scale(0.5f);
  c.set_learning_rate(0.05f);  // so that online and target part quickly
  auto s = ParseScenario(l, "1,2");
  ASSERT_TRUE(s.ok());
  const Scenario scenario = *s;

  auto expected = [&](const LearnerState& before, const Transition& t,
                      bool use_double) {
    HandStep h = HandStepOf(before, l, t);
    std::vector<float> qt(6), qo(6);
    h.target.Forward(h.next, 1, absl::MakeSpan(qt));
    h.online.Forward(h.next, 1, absl::MakeSpan(qo));
    const int a_star = use_double ? ArgMax(qo.data(), 6) : ArgMax(qt.data(), 6);
    float y = t.reward * 0.5f;
    y += 0.9f * qt[a_star];
    return AdamStepByHand(before, h, t.action, y);
  };

  int discriminating = 0;
  for (uint64_t seed = 1; seed <= 60 && discriminating < 3; ++seed) {
    auto learner = MustCreate(c, l, seed);
    for (int i = 0; i < 30; ++i) learner->TrainEpisode(scenario);
    LearnerState before;
    learner->SaveState(&before);
    learner->TrainEpisode(scenario);
    const Transition t = learner->replay().at(0);
    ASSERT_EQ(t.terminal, 0);  // truncated after one step: bootstraps
    const std::vector<float> got(learner->online().params().begin(),
                                 learner->online().params().end());
    const std::vector<float> want = expected(before, t, true);
    ASSERT_EQ(got, want) << "seed " << seed;
    if (want != expected(before, t, false)) ++discriminating;
  }
  EXPECT_GE(discriminating, 3)
      << "online and target argmax never differed: the test proves nothing";
}

// --- sum tree and prioritized replay --------------------------------------

TEST(SumTreeTest, FindByHand) {
  SumTree tree(5);  // padded to 8 leaves
  const double v[5] = {1, 2, 0, 3, 4};
  for (int i = 0; i < 5; ++i) tree.Set(i, v[i]);
  EXPECT_DOUBLE_EQ(tree.Total(), 10);
  EXPECT_EQ(tree.Find(0), 0);
  EXPECT_EQ(tree.Find(0.999), 0);
  EXPECT_EQ(tree.Find(1), 1);
  EXPECT_EQ(tree.Find(2.999), 1);
  EXPECT_EQ(tree.Find(3), 3);  // leaf 2 has no mass
  EXPECT_EQ(tree.Find(5.999), 3);
  EXPECT_EQ(tree.Find(6), 4);
  EXPECT_EQ(tree.Find(9.999), 4);
  EXPECT_EQ(tree.Find(10), 4);  // rounding past the end: last positive leaf
  EXPECT_EQ(tree.Find(1e9), 4);
  tree.Set(4, 0);
  EXPECT_DOUBLE_EQ(tree.Total(), 6);
  EXPECT_EQ(tree.Find(7), 3);
}

// 200,000 proportional draws against the priorities: Pearson's chi-square
// over 6 positive leaves (5 degrees of freedom) below the 0.1% critical value
// 20.52; the zero leaf is never drawn. Fixed seed: deterministic, and a wrong
// tree (or a wrong walk) fails by far.
TEST(SumTreeTest, SamplingFrequenciesMatchPriorities) {
  ReplayBuffer replay(7, /*prioritized=*/true);
  for (int i = 0; i < 7; ++i) replay.Add(Transition{});
  const double p[7] = {0.5, 1, 2, 0, 4, 8, 0.25};
  for (int i = 0; i < 7; ++i) replay.SetPriority(i, p[i]);
  // SetPriority raised the maximum new transitions get.
  EXPECT_DOUBLE_EQ(replay.max_priority(), 8);
  Rng rng(77);
  const int draws = 200000;
  std::vector<int> count(7);
  for (int k = 0; k < draws; ++k)
    ++count[replay.SampleProportional(rng.UniformDouble())];
  double total = 0;
  for (double x : p) total += x;
  double chi2 = 0;
  for (int i = 0; i < 7; ++i) {
    if (p[i] == 0) {
      EXPECT_EQ(count[i], 0);
      continue;
    }
    const double e = draws * p[i] / total;
    chi2 += (count[i] - e) * (count[i] - e) / e;
  }
  std::printf("[ info ] chi-square %.2f (5 dof; 0.1%% critical 20.52)\n", chi2);
  EXPECT_LT(chi2, 20.52);
  // And a uniform sampler would be rejected by the same statistic.
  double chi2_uniform = 0;
  for (int i = 0; i < 7; ++i) {
    if (p[i] == 0) continue;
    const double e = draws * p[i] / total, u = draws / 7.0;
    chi2_uniform += (u - e) * (u - e) / e;
  }
  EXPECT_GT(chi2_uniform, 1000);
}

TEST(PrioritizedReplayTest, PrioritiesSaveLoadAndRejectMismatch) {
  ReplayBuffer a(4, true);
  for (int i = 0; i < 6; ++i) a.Add(Transition{});  // wraps
  a.SetPriority(1, 3.5);
  a.SetPriority(2, 0.25);
  ReplayData d;
  a.Save(&d);
  ASSERT_EQ(d.priorities_size(), 4);
  EXPECT_DOUBLE_EQ(d.max_priority(), 3.5);
  ReplayBuffer b(4, true);
  ASSERT_TRUE(b.Load(d).ok());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.priority(i), a.priority(i));
  EXPECT_EQ(b.total_priority(), a.total_priority());
  // New transitions get the restored maximum.
  a.Add(Transition{});
  b.Add(Transition{});
  EXPECT_EQ(b.priority(2), 3.5);
  EXPECT_EQ(a.priority(2), b.priority(2));
  ReplayData bad = d;
  bad.mutable_priorities()->RemoveLast();
  EXPECT_THAT(std::string(ReplayBuffer(4, true).Load(bad).message()),
              HasSubstr("replay.priorities"));
  EXPECT_FALSE(ReplayBuffer(4, false).Load(d).ok());
}

// After training, sampled slots carry (|td| + epsilon)^alpha, not the initial
// priority, and the maximum bounds every priority.
TEST(PrioritizedReplayTest, TrainingUpdatesPriorities) {
  const FactoryLayout l = Tiny();
  DqnConfig c = TinyConfig();
  c.set_prioritized_replay(true);
  auto learner = MustCreate(c, l, 12);
  for (const Scenario& s : Scenarios(l, 20, 13)) learner->TrainEpisode(s);
  const ReplayBuffer& r = learner->replay();
  ASSERT_TRUE(r.prioritized());
  int changed = 0;
  for (int i = 0; i < r.size(); ++i) {
    EXPECT_LE(r.priority(i), r.max_priority());
    EXPECT_GT(r.priority(i), 0);
    if (r.priority(i) != r.max_priority()) ++changed;
  }
  EXPECT_GT(changed, 10);
}

// --- the whole learner with every option ----------------------------------

TEST(DqnOptionsTest, AllOptionsRestoreBitIdentically) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 40, 5);
  auto a = MustCreate(TinyAllOptions(), l, 7);
  for (int i = 0; i < 20; ++i) a->TrainEpisode(scenarios[i]);
  LearnerState mid;
  a->SaveState(&mid);
  ASSERT_EQ(mid.replay().priorities_size(), mid.replay().size());
  LearnerState wire;
  ASSERT_TRUE(wire.ParseFromString(mid.SerializeAsString()));
  auto b = DqnLearner::FromState(wire);
  ASSERT_TRUE(b.ok()) << b.status();
  for (int i = 20; i < 40; ++i) {
    a->TrainEpisode(scenarios[i]);
    (*b)->TrainEpisode(scenarios[i]);
  }
  LearnerState sa, sb;
  a->SaveState(&sa);
  (*b)->SaveState(&sb);
  EXPECT_EQ(sa.SerializeAsString(), sb.SerializeAsString());
  EXPECT_FALSE(MessageDifferencer::Equals(sa, mid));
}

TEST(DqnOptionsTest, AllOptionsParallelIsBitIdentical) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 15, 6);
  auto run = [&](bool parallel) {
    auto learner = MustCreate(TinyAllOptions(), l, 11);
    learner->set_parallel(parallel);
    for (const Scenario& s : scenarios) learner->TrainEpisode(s);
    EXPECT_GT(learner->gradient_steps(), 0);
    LearnerState st;
    learner->SaveState(&st);
    return st.SerializeAsString();
  };
  EXPECT_EQ(run(true), run(false));
}

// What a learner worker does with a training unit: with the second core
// (the worker's default) the returned learner state is byte-identical to one
// thread's, for the fast preset's options.
TEST(DqnOptionsTest, UnitRunnerSecondCoreIsBitIdentical) {
  const FactoryLayout l = Tiny();
  auto start = MustCreate(TinyAllOptions(), l, 3);
  TrainUnit unit;
  start->SaveState(unit.mutable_learner());
  unit.set_new_model_version(1);
  for (const Scenario& s : Scenarios(l, 12, 4)) unit.add_scenarios(s.Mask());
  auto run = [&](bool parallel) {
    UnitRunner runner;
    runner.set_parallel_training(parallel);
    auto r = runner.RunTrain(unit);
    EXPECT_TRUE(r.ok()) << r.status();
    EXPECT_GT(r->learner().gradient_steps(), 0);
    return r->SerializeAsString();
  };
  EXPECT_EQ(run(true), run(false));
}

// Each option changes the trajectory (it is really wired in).
TEST(DqnOptionsTest, EachOptionChangesTheResult) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 12, 6);
  auto run = [&](const DqnConfig& c) {
    auto learner = MustCreate(c, l, 11);
    for (const Scenario& s : scenarios) learner->TrainEpisode(s);
    return learner->ExportModel().SerializeAsString();
  };
  const std::string base = run(TinyConfig());
  std::vector<void (*)(DqnConfig*)> options = {
      [](DqnConfig* c) { c->set_double_dqn(true); },
      [](DqnConfig* c) { c->set_huber_delta(1); },
      [](DqnConfig* c) { c->set_reward_scale(0.5f); },
      [](DqnConfig* c) { c->set_n_step(2); },
      [](DqnConfig* c) { c->set_dueling(true); },
      [](DqnConfig* c) { c->set_prioritized_replay(true); },
      [](DqnConfig* c) { c->set_grad_clip_norm(0.1f); },
      [](DqnConfig* c) { c->set_target_tau(0.1f); },
  };
  for (size_t i = 0; i < options.size(); ++i) {
    DqnConfig c = TinyConfig();
    options[i](&c);
    EXPECT_NE(run(c), base) << "option " << i;
  }
}

// Learning still works with every option on: one fixed scenario to greedy
// success.
TEST(DqnOptionsTest, AllOptionsLearnAFixedEasyScenario) {
  const FactoryLayout l = Tiny();
  auto sc = ParseScenario(l, "1,2");
  ASSERT_TRUE(sc.ok());
  DqnConfig c = TinyAllOptions();
  c.set_replay_capacity(5000);
  c.set_batch_size(32);
  c.set_train_every(1);
  c.set_warmup(200);
  c.set_epsilon_decay_actions(3000);
  auto learner = MustCreate(c, l, 21);
  int solved_at = -1;
  EpisodeOutcome last;
  for (int episode = 1; episode <= 3000 && solved_at < 0; ++episode) {
    learner->TrainEpisode(*sc);
    if (episode % 20 == 0) {
      auto net = NetworkFromModel(learner->ExportModel(), l);
      ASSERT_TRUE(net.ok());
      last = EvaluateOne(*net, l, sc->Mask());
      if (last.success) solved_at = episode;
    }
  }
  std::printf("[ info ] all options: greedy success after %d episodes\n",
              solved_at);
  ASSERT_GT(solved_at, 0);
  EXPECT_EQ(last.score, 2 * 100 - 3);
}

}  // namespace
}  // namespace scoe
