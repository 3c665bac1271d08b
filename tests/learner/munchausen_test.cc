// Munchausen-DQN (DqnConfig.munchausen): the target on a hand-made batch
// against values computed by hand, its tau -> 0 limit, the soft value as the
// explicit entropy-regularised sum, one real gradient step redone by hand,
// the option's validation, and that off keeps every resolved byte.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "common/learner/dqn_ops.h"
#include "gmock/gmock.h"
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
using ::testing::HasSubstr;

FactoryLayout Tiny(int max_steps = 30) {
  return ::scoe::testing::TinyLayout(max_steps);
}

DqnConfig TinyMunchausen() {
  DqnConfig c = TinyConfig();
  c.set_munchausen(true);
  return c;
}

// --- the target by hand ----------------------------------------------------

// Three samples of three actions, tau 0.5, alpha 0.9, clip -1. By hand
// (tau ln pi(a|s) = tau ln(exp(q_a/tau) / sum_b exp(q_b/tau))):
//   0: q(s) = (1.5, 2, 0), a = 0: tau ln pi = -0.66328132 (not clipped);
//      q(s') = (0.5, -0.5, 1): sum pi (q - tau ln pi) = 1.17450611;
//      y = 0.3 + 0.9 * -0.66328132 + 0.9 * 1.17450611 = 0.76010231.
//   1: q(s) = (0, 0, 0), a = 2: tau ln pi = 0.5 ln(1/3) = -0.54930614;
//      success (no bootstrap): y = -1 + 0.9 * -0.54930614 = -1.49437553.
//   2: q(s) = (0, 3, 0), a = 0: tau ln pi = -3.00247263, clipped to -1;
//      q(s') = (2, 2, -1), soft value 2.34719289, bootstrap 0.5:
//      y = 0.25 - 0.9 + 0.5 * 2.34719289 = 0.52359645.
TEST(MunchausenTargetTest, HandMadeBatchByHand) {
  const std::vector<float> q_cur = {1.5f, 2, 0, 0, 0, 0, 0, 3, 0};
  const std::vector<float> q_next = {0.5f, -0.5f, 1, 9, 9, 9, 2, 2, -1};
  const std::vector<int> actions = {0, 2, 0};
  const std::vector<float> rewards = {0.3f, -1, 0.25f};
  const std::vector<float> bootstrap = {0.9f, 0, 0.5f};
  std::vector<float> targets(3);
  MunchausenTargets(q_cur, q_next, 3, 3, actions, rewards, bootstrap, 0.9, 0.5,
                    -1, absl::MakeSpan(targets));
  // float inputs (0.3f, 0.9f) differ from the decimal ones by ~1e-8.
  EXPECT_NEAR(targets[0], 0.7601023089753223, 1e-6);
  EXPECT_NEAR(targets[1], -1.4943755299006494, 1e-6);
  EXPECT_NEAR(targets[2], 0.523596447313932, 1e-6);
  EXPECT_NEAR(ScaledLogPolicy(q_cur.data(), 3, 0, 0.5), -0.6632813206337352,
              1e-12);
  EXPECT_NEAR(ScaledLogPolicy(q_cur.data() + 6, 3, 0, 0.5), -3.0024726281957483,
              1e-12);
  EXPECT_NEAR(SoftValue(q_next.data(), 3, 0.5), 1.1745061083840933, 1e-12);

  // In place (targets aliasing rewards) gives the same.
  std::vector<float> in_place = rewards;
  MunchausenTargets(q_cur, q_next, 3, 3, actions, in_place, bootstrap, 0.9, 0.5,
                    -1, absl::MakeSpan(in_place));
  EXPECT_EQ(in_place, targets);
}

// The soft value is the explicit sum_b pi_b (q_b - tau ln pi_b) for any tau,
// and stays finite where exp(q / tau) alone would overflow.
TEST(MunchausenTargetTest, SoftValueIsTheEntropyRegularisedSum) {
  const std::vector<float> q = {-0.7f, 0.2f, 0.25f, -3, 1.1f, 0.9f};
  for (double tau : {0.01, 0.03, 0.3, 1.0, 10.0}) {
    std::vector<double> pi(6);
    double m = q[0], z = 0;
    for (float v : q) m = std::max(m, static_cast<double>(v));
    for (int b = 0; b < 6; ++b) z += pi[b] = std::exp((q[b] - m) / tau);
    double explicit_sum = 0;
    for (int b = 0; b < 6; ++b) {
      pi[b] /= z;
      explicit_sum += pi[b] * (q[b] - tau * std::log(pi[b]));
    }
    EXPECT_NEAR(SoftValue(q.data(), 6, tau), explicit_sum, 1e-9) << tau;
    for (int a = 0; a < 6; ++a) {
      EXPECT_NEAR(ScaledLogPolicy(q.data(), 6, a, tau), tau * std::log(pi[a]),
                  1e-9)
          << tau << " " << a;
    }
  }
  const std::vector<float> big = {2000, 1999, -5};
  EXPECT_TRUE(std::isfinite(SoftValue(big.data(), 3, 0.03)));
  EXPECT_NEAR(SoftValue(big.data(), 3, 0.03), 2000, 1e-6);
}

// tau -> 0: the soft value tends to max q and tau ln pi(a|s) to the action
// gap q(s, a) - max q(s), so the target tends to advantage learning,
// r + alpha clip(q(s,a) - max q(s), clip, 0) + g max q(s'); with alpha 0 it
// is the plain DQN target r + g max q(s').
TEST(MunchausenTargetTest, TauToZeroLimit) {
  const std::vector<float> q_cur = {0.4f, 0.1f,  -0.3f, 0.2f,
                                    0.2f, -2.5f, 0.0f,  0.1f};
  const std::vector<float> q_next = {0.5f,  0.7f,  -0.1f, 0.0f,
                                     -1.0f, -0.2f, -0.6f, -0.2f};
  const std::vector<int> actions = {1, 1};
  const std::vector<float> rewards = {-0.01f, 1.0f};
  const std::vector<float> bootstrap = {0.85f, 0.85f};
  // Sample 0: gap 0.1 - 0.4 = -0.3; sample 1: gap -2.5 - 0.2 = -2.7 -> -1.
  // Sample 1's next state has a tie at the max (-0.2 twice): the soft value
  // approaches it from above by tau ln 2.
  const double want0 = -0.01 + 0.9 * -0.3 + 0.85 * 0.7;
  const double want1 = 1.0 + 0.9 * -1.0 + 0.85 * -0.2;
  double last_err = 1e9;
  for (double tau : {0.1, 0.01, 1e-3, 1e-4, 1e-6}) {
    std::vector<float> t(2);
    MunchausenTargets(q_cur, q_next, 2, 4, actions, rewards, bootstrap, 0.9,
                      tau, -1, absl::MakeSpan(t));
    const double err = std::abs(t[0] - want0) + std::abs(t[1] - want1);
    EXPECT_LE(err, last_err + 1e-6) << tau;  // converging
    last_err = err;
  }
  EXPECT_LT(last_err, 1e-5);
  std::vector<float> plain(2);
  MunchausenTargets(q_cur, q_next, 2, 4, actions, rewards, bootstrap, 0.0, 1e-6,
                    -1, absl::MakeSpan(plain));
  EXPECT_NEAR(plain[0], -0.01f + 0.85f * 0.7f, 1e-5);
  EXPECT_NEAR(plain[1], 1.0f + 0.85f * -0.2f, 1e-5);
  // At a moderate tau the Munchausen target is visibly not the limit.
  std::vector<float> warm(2);
  MunchausenTargets(q_cur, q_next, 2, 4, actions, rewards, bootstrap, 0.9, 0.3,
                    -1, absl::MakeSpan(warm));
  EXPECT_GT(std::abs(warm[0] - want0), 0.05);
}

// --- one real gradient step, redone by hand --------------------------------

// The learner's step on one known transition must equal an Adam step on the
// MSE against the Munchausen target built from the saved target network.
TEST(MunchausenLearnerTest, GradientStepUsesTheMunchausenTarget) {
  const FactoryLayout l = Tiny(/*max_steps=*/1);
  DqnConfig c = OneStepConfig(/*replay_capacity=*/1);
  c.set_munchausen(true);
  c.set_reward_scale(0.01f);
  c.set_munchausen_tau(0.1f);
  c.set_learning_rate(0.05f);
  auto sc = ParseScenario(l, "1,2");
  ASSERT_TRUE(sc.ok());

  auto expected = [&](const LearnerState& before, const Transition& t,
                      bool munchausen) {
    HandStep h = HandStepOf(before, l, t);
    std::vector<float> qt_next(6), qt_cur(6);
    h.target.Forward(h.next, 1, absl::MakeSpan(qt_next));
    h.target.Forward(h.obs, 1, absl::MakeSpan(qt_cur));
    float y;
    if (munchausen) {
      // By hand: softmax of the target's Q on s and s' at tau 0.1.
      double z_cur = 0, z_next = 0, m_cur = -1e30, m_next = -1e30;
      for (int a = 0; a < 6; ++a) {
        m_cur = std::max(m_cur, static_cast<double>(qt_cur[a]));
        m_next = std::max(m_next, static_cast<double>(qt_next[a]));
      }
      for (int a = 0; a < 6; ++a) {
        z_cur += std::exp((qt_cur[a] - m_cur) / 0.1);
        z_next += std::exp((qt_next[a] - m_next) / 0.1);
      }
      double soft = 0;
      for (int a = 0; a < 6; ++a) {
        const double pi = std::exp((qt_next[a] - m_next) / 0.1) / z_next;
        soft += pi * (qt_next[a] - 0.1 * std::log(pi));
      }
      const double log_pi =
          0.1 * std::log(std::exp((qt_cur[t.action] - m_cur) / 0.1) / z_cur);
      y = static_cast<float>(t.reward * 0.01f +
                             0.9 * std::clamp(log_pi, -1.0, 0.0) + 0.9f * soft);
    } else {
      y = t.reward * 0.01f +
          0.9f * qt_next[ArgMax(qt_next.data(), kNumActions)];
    }
    return AdamStepByHand(before, h, t.action, y);
  };

  for (uint64_t seed = 1; seed <= 5; ++seed) {
    auto learner = MustCreate(c, l, seed);
    for (int i = 0; i < 20; ++i) learner->TrainEpisode(*sc);
    LearnerState before;
    learner->SaveState(&before);
    learner->TrainEpisode(*sc);
    const Transition t = learner->replay().at(0);
    ASSERT_EQ(t.terminal, 0);  // truncated after one step: bootstraps
    const std::vector<float> got(learner->online().params().begin(),
                                 learner->online().params().end());
    const std::vector<float> want = expected(before, t, true);
    // The hand computation sums in another order than MunchausenTargets:
    // equal to float rounding of the target, so compare closely.
    ASSERT_EQ(got.size(), want.size());
    double max_diff = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      max_diff =
          std::max(max_diff, static_cast<double>(std::abs(got[i] - want[i])));
    }
    EXPECT_LT(max_diff, 1e-6) << "seed " << seed;
    const std::vector<float> plain = expected(before, t, false);
    double plain_diff = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      plain_diff = std::max(plain_diff,
                            static_cast<double>(std::abs(got[i] - plain[i])));
    }
    std::printf(
        "[ info ] seed %d: |learner - hand| %.3g, |learner - plain DQN| %.3g\n",
        static_cast<int>(seed), max_diff, plain_diff);
    EXPECT_GT(plain_diff, 100 * max_diff + 1e-7)
        << "seed " << seed << ": the plain DQN step is as close; the test "
        << "cannot tell the targets apart";
  }
}

// With dueling and prioritized replay the learner still restores and runs
// on two cores bit-identically, and the option changes the trajectory.
TEST(MunchausenLearnerTest, CombinedOptionsRestoreAndParallelAreBitIdentical) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 16, 5);
  DqnConfig c = TinyMunchausen();
  c.set_dueling(true);
  c.set_prioritized_replay(true);
  c.set_huber_delta(1.0f);
  c.set_reward_scale(0.01f);
  c.set_target_tau(0.01f);
  c.set_grad_clip_norm(1.0f);
  const ::scoe::testing::ThreeWays runs =
      ::scoe::testing::TrainThreeWays(c, l, scenarios, 3);
  ASSERT_GT(runs.gradient_steps, 0);
  const std::string& want = runs.straight_model;
  EXPECT_EQ(runs.restored_model, want);
  EXPECT_EQ(runs.parallel_model, want);

  DqnConfig off = c;
  off.clear_munchausen();
  EXPECT_NE(::scoe::testing::TrainedModel(off, l, scenarios, 3), want);
}

// --- configuration ----------------------------------------------------------

TEST(MunchausenConfigTest, OffAddsNoByteAndOnResolvesThePaperDefaults) {
  DqnConfig unset;
  DqnConfig off;
  off.set_munchausen(false);
  auto a = ResolveDqnConfig(unset);
  auto b = ResolveDqnConfig(off);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->SerializeAsString(), b->SerializeAsString());
  EXPECT_FALSE(a->has_munchausen());
  EXPECT_FALSE(a->has_munchausen_alpha());
  for (const char* name : {"paper", "standard", "fast"}) {
    auto p = DqnPreset(name);
    ASSERT_TRUE(p.ok());
    EXPECT_FALSE(p->has_munchausen()) << name;
  }
  DqnConfig on;
  on.set_munchausen(true);
  auto r = ResolveDqnConfig(on);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->munchausen());
  EXPECT_FLOAT_EQ(r->munchausen_alpha(), 0.9f);
  EXPECT_FLOAT_EQ(r->munchausen_tau(), 0.03f);
  EXPECT_FLOAT_EQ(r->munchausen_clip(), -1.0f);
  // The fast preset without double DQN takes it (dueling, prioritized
  // replay, Huber, soft target updates).
  DqnConfig fast = *DqnPreset("fast");
  fast.set_double_dqn(false);
  fast.set_munchausen(true);
  EXPECT_TRUE(ResolveDqnConfig(fast).ok());
  fast.set_loop_rule("mark");
  EXPECT_TRUE(ResolveDqnConfig(fast).ok());
}

TEST(MunchausenConfigTest, BadValuesAndCombinationsNameTheField) {
  struct Case {
    const char* field;
    const char* allowed;
    void (*set)(DqnConfig*);
  };
  const Case cases[] = {
      {"dqn.munchausen_alpha", "allowed 0 to 1",
       [](DqnConfig* c) { c->set_munchausen_alpha(1.5f); }},
      {"dqn.munchausen_alpha", "allowed 0 to 1",
       [](DqnConfig* c) { c->set_munchausen_alpha(-0.1f); }},
      {"dqn.munchausen_tau", "allowed 1e-06 to 100",
       [](DqnConfig* c) { c->set_munchausen_tau(0); }},
      {"dqn.munchausen_tau", "allowed 1e-06 to 100",
       [](DqnConfig* c) { c->set_munchausen_tau(101); }},
      {"dqn.munchausen_clip", "below 0",
       [](DqnConfig* c) { c->set_munchausen_clip(0); }},
      {"dqn.munchausen_clip", "below 0",
       [](DqnConfig* c) { c->set_munchausen_clip(0.5f); }},
      {"dqn.munchausen:", "double_dqn false",
       [](DqnConfig* c) { c->set_double_dqn(true); }},
      {"dqn.munchausen:", "needs n_step 1 (n_step is 3",
       [](DqnConfig* c) { c->set_n_step(3); }},
  };
  for (const Case& k : cases) {
    DqnConfig c;
    c.set_munchausen(true);
    k.set(&c);
    auto r = ResolveDqnConfig(c);
    ASSERT_FALSE(r.ok()) << k.field;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.field));
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.allowed));
  }
  // Its parameters without the option are an error, not silently unused.
  for (int i = 0; i < 3; ++i) {
    DqnConfig c;
    if (i == 0) c.set_munchausen_alpha(0.5f);
    if (i == 1) c.set_munchausen_tau(0.1f);
    if (i == 2) c.set_munchausen_clip(-2);
    auto r = ResolveDqnConfig(c);
    ASSERT_FALSE(r.ok()) << i;
    EXPECT_THAT(std::string(r.status().message()),
                HasSubstr("while munchausen is off"));
  }
  // Creating a learner reports the same error.
  DqnConfig c = TinyMunchausen();
  c.set_double_dqn(true);
  auto learner = DqnLearner::Create(c, Tiny(), 1);
  ASSERT_FALSE(learner.ok());
  EXPECT_THAT(std::string(learner.status().message()),
              HasSubstr("dqn.munchausen"));
}

}  // namespace
}  // namespace scoe
