// The curriculum score terms (common/eval/score_terms.h) and the evaluation
// units that carry them (common/runner/unit_runner.h): a hand-computed
// greedy episode of a constant-Q network, rollouts that follow their streams,
// independence of batch size and unit boundaries, and plain units untouched.
#include "common/eval/score_terms.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/learner/dqn.h"
#include "common/runner/unit_runner.h"
#include "gtest/gtest.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

FactoryLayout Small(int max_steps = 30) {
  std::string text = kSmallLayout;
  text.replace(text.find("max_steps: 30"), 13,
               "max_steps: " + std::to_string(max_steps));
  auto l = ParseLayout(text, "small");
  EXPECT_TRUE(l.ok()) << l.status();
  return *l;
}

nn::NetworkConfig NetFor(const FactoryLayout& l) {
  nn::NetworkConfig c;
  c.height = l.rows;
  c.width = l.cols;
  c.conv_layers = 1;
  c.filters = 4;
  c.padding = nn::Padding::kSame;
  c.dense_units = 8;
  return c;
}

// Every weight zero, the output bias `q`: Q(s, .) = q in every state.
nn::Network ConstantQ(const FactoryLayout& l, const std::vector<float>& q) {
  nn::Network net(NetFor(l));
  for (float& p : net.params()) p = 0;
  for (const nn::ParamBlock& b : net.param_layout()) {
    if (b.name == "output/bias") {
      for (int a = 0; a < kNumActions; ++a) net.params()[b.offset + a] = q[a];
    }
  }
  return net;
}

nn::Network RandomNet(const FactoryLayout& l, uint64_t seed) {
  nn::Network net(NetFor(l));
  Rng rng(seed);
  net.InitParams(rng);
  return net;
}

int Cell(const FactoryLayout& l, int x, int y) { return x * l.cols + y; }

// On the 3x5 layout with obstacles (2,0) and (2,1), a network that always
// moves east walks (1,1) -> (1,2) -> (1,3) -> (1,4) (three steps of -1) and
// then bumps into the wall for the remaining 27 of max_steps 30 (-100 each).
// Q = -200 east, -300 otherwise, gamma 0.5, reward scale 1: V = -200 and
// delta_t = r_t + 0.5 * (-200) + 200 = r_t + 100, so the three moves give 99
// and the bumps 0 (the last one bootstraps: a truncation).
TEST(ScoreTermsTest, HandComputedGreedyEpisode) {
  const FactoryLayout l = Small();
  const uint64_t mask =
      (uint64_t{1} << Cell(l, 2, 0)) | (uint64_t{1} << Cell(l, 2, 1));
  ASSERT_TRUE(ScenarioSpace(l).IsValid(ScenarioFromMask(mask)));
  nn::Network net = ConstantQ(l, {-300, -200, -300, -300, -300, -300});
  ScoreTermsRequest req;
  req.value_terms = true;
  req.gamma = 0.5;
  std::vector<ScoreTerms> out;
  ComputeScoreTerms(net, l, {mask}, req, 4, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_DOUBLE_EQ(out[0].pvl, 3 * 99.0 / 30);
  EXPECT_DOUBLE_EQ(out[0].mean_value, -200);
  // -1 (1 + 1/2 + 1/4) - 100 (2^-3 + ... + 2^-29).
  const double bumps = 100 * (std::pow(0.5, 3) - std::pow(0.5, 30)) / 0.5;
  EXPECT_NEAR(out[0].greedy_return, -1.75 - bumps, 1e-9);
  EXPECT_EQ(out[0].rollout_successes, 0);

  // Reward scale 0.01: delta_t = 0.01 r_t + 100, all positive.
  req.reward_scale = 0.01;
  ComputeScoreTerms(net, l, {mask}, req, 4, &out);
  EXPECT_NEAR(out[0].pvl, (3 * (100 - 0.01) + 27 * (100 - 1)) / 30, 1e-9);
}

// A success ends without a bootstrap. Here the reference is a plain loop
// over one episode: step, read Q, add the terms.
ScoreTerms ReferenceTerms(nn::Network& net, const FactoryLayout& l,
                          uint64_t mask, double gamma) {
  const Factory f(l, mask);
  FactoryState s = f.Initial();
  std::vector<float> obs(f.observation_size()), q(kNumActions);
  auto forward = [&](const FactoryState& st) {
    f.WriteObservation(st, obs.data());
    net.Forward(obs, 1, absl::MakeSpan(q));
  };
  ScoreTerms t;
  double disc = 1, pvl = 0, vsum = 0;
  int steps = 0;
  forward(s);
  while (true) {
    const int a = ArgMax(q.data(), kNumActions);
    const double qa = q[a], v = q[a];
    const StepResult r = f.Step(s, a);
    ++steps;
    vsum += v;
    t.greedy_return += disc * r.reward;
    disc *= gamma;
    if (r.done && r.success) {
      pvl += std::max(0.0, r.reward - qa);
      break;
    }
    forward(s);
    const double next_v = q[ArgMax(q.data(), kNumActions)];
    pvl += std::max(0.0, r.reward + gamma * next_v - qa);
    if (r.done) break;
  }
  t.pvl = pvl / steps;
  t.mean_value = vsum / steps;
  return t;
}

TEST(ScoreTermsTest, EqualsAOneEpisodeReference) {
  const FactoryLayout l = Small();
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  for (uint64_t seed : {1, 2, 3}) {
    nn::Network net = RandomNet(l, seed);
    ScoreTermsRequest req;
    req.value_terms = true;
    req.gamma = 0.9;
    std::vector<ScoreTerms> out;
    ComputeScoreTerms(net, l, all, req, 16, &out);
    for (size_t i = 0; i < all.size(); ++i) {
      const ScoreTerms ref = ReferenceTerms(net, l, all[i], 0.9);
      EXPECT_DOUBLE_EQ(out[i].pvl, ref.pvl) << i;
      EXPECT_DOUBLE_EQ(out[i].mean_value, ref.mean_value) << i;
      EXPECT_DOUBLE_EQ(out[i].greedy_return, ref.greedy_return) << i;
    }
  }
}

// Epsilon 0: every rollout is the greedy episode. Epsilon 1: uniform random
// actions, each rollout from the stream (seed, scenario, k); the count equals
// a replay of those streams.
TEST(ScoreTermsTest, RolloutsFollowTheirStreams) {
  const FactoryLayout l = Small(300);  // long enough for random play
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  nn::Network net = RandomNet(l, 7);
  ScoreTermsRequest req;
  req.rollouts = 5;
  req.seed = 99;
  std::vector<ScoreTerms> out;
  ComputeScoreTerms(net, l, all, req, 16, &out);
  for (size_t i = 0; i < all.size(); ++i) {
    const EpisodeOutcome g = EvaluateOne(net, l, all[i]);
    EXPECT_EQ(out[i].rollout_successes, g.success ? 5 : 0);
  }
  req.epsilon = 1;
  ComputeScoreTerms(net, l, all, req, 16, &out);
  int total = 0;
  for (size_t i = 0; i < all.size(); ++i) {
    int expected = 0;
    for (int k = 0; k < 5; ++k) {
      Rng rng = Rng::Derive(Rng::Derive(99, "rollout", all[i]).Next(),
                            "rollout-k", k);
      const Factory f(l, all[i]);
      FactoryState s = f.Initial();
      while (true) {
        rng.UniformDouble();  // the epsilon coin (always < 1)
        const StepResult r = f.Step(s, static_cast<int>(rng.Uniform(6)));
        if (r.done) {
          expected += r.success;
          break;
        }
      }
    }
    EXPECT_EQ(out[i].rollout_successes, expected) << i;
    total += expected;
  }
  EXPECT_GT(total, 0);  // random play finishes some of the small tasks
}

std::vector<ScoreTerms> Terms(nn::Network& net, const FactoryLayout& l,
                              const std::vector<uint64_t>& masks, int batch) {
  ScoreTermsRequest req;
  req.rollouts = 3;
  req.epsilon = 0.3;
  req.seed = 5;
  req.value_terms = true;
  std::vector<ScoreTerms> out;
  ComputeScoreTerms(net, l, masks, req, batch, &out);
  return out;
}

TEST(ScoreTermsTest, IndependentOfBatchAndNeighbours) {
  const FactoryLayout l = Small();
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  nn::Network net = RandomNet(l, 11);
  const std::vector<ScoreTerms> ref = Terms(net, l, all, 1);
  for (int batch : {7, 64, 500}) {
    const std::vector<ScoreTerms> got = Terms(net, l, all, batch);
    for (size_t i = 0; i < all.size(); ++i) {
      EXPECT_EQ(got[i].rollout_successes, ref[i].rollout_successes);
      EXPECT_EQ(got[i].pvl, ref[i].pvl);
      EXPECT_EQ(got[i].mean_value, ref[i].mean_value);
      EXPECT_EQ(got[i].greedy_return, ref[i].greedy_return);
    }
  }
  // A scenario alone gets what it got among the others.
  const std::vector<ScoreTerms> one = Terms(net, l, {all[5]}, 8);
  EXPECT_EQ(one[0].rollout_successes, ref[5].rollout_successes);
  EXPECT_EQ(one[0].pvl, ref[5].pvl);
}

Model ModelOf(const nn::Network& net, const FactoryLayout& l) {
  Model m;
  m.set_version(3);
  m.mutable_network()->set_conv_layers(1);
  m.mutable_network()->set_filters(4);
  m.mutable_network()->set_padding("same");
  m.mutable_network()->set_dense_units(8);
  m.mutable_network()->set_kernel(3);
  *m.mutable_layout() = l.source;
  m.mutable_params()->Add(net.params().begin(), net.params().end());
  return m;
}

TEST(ScoreTermsTest, UnitsCarryTheTermsAndPlainUnitsStayPlain) {
  const FactoryLayout l = Small();
  const std::vector<uint64_t> all = ScenarioSpace(l).EnumerateMasks();
  const Model model = ModelOf(RandomNet(l, 13), l);
  EvalUnit plain;
  plain.set_model_version(3);
  plain.mutable_scenarios()->Add(all.begin(), all.end());
  UnitRunner runner;
  auto p = runner.RunEval(plain, model);
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_EQ(p->rollout_successes_size() + p->pvl_size() + p->mean_value_size() +
                p->greedy_return_size(),
            0);
  EvalUnit scored = plain;
  scored.set_rollouts(4);
  scored.set_rollout_epsilon(0.2);
  scored.set_rollout_seed(77);
  scored.set_value_terms(true);
  scored.set_gamma(0.95f);
  scored.set_reward_scale(1);
  auto s = runner.RunEval(scored, model);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->rollout_successes_size(), plain.scenarios_size());
  EXPECT_EQ(s->pvl_size(), plain.scenarios_size());
  // The outcomes are the plain unit's, byte for byte.
  EvalResult outcomes_only = *s;
  outcomes_only.clear_rollout_successes();
  outcomes_only.clear_pvl();
  outcomes_only.clear_mean_value();
  outcomes_only.clear_greedy_return();
  EXPECT_EQ(outcomes_only.SerializeAsString(), p->SerializeAsString());
  // Same unit, same bytes, on another runner; and split in two units.
  UnitRunner other;
  auto again = other.RunEval(scored, model);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->SerializeAsString(), s->SerializeAsString());
  EvalUnit half = scored;
  half.mutable_scenarios()->Truncate(10);
  auto h = other.RunEval(half, model);
  ASSERT_TRUE(h.ok());
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(h->rollout_successes(i), s->rollout_successes(i));
    EXPECT_EQ(h->pvl(i), s->pvl(i));
  }
  // A bad request is an error naming its fields.
  EvalUnit bad = scored;
  bad.set_rollout_epsilon(2);
  auto b = runner.RunEval(bad, model);
  EXPECT_FALSE(b.ok());
  EXPECT_NE(b.status().message().find("rollout_epsilon"), std::string::npos);
}

}  // namespace
}  // namespace scoe
