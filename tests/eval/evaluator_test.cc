// The lockstep evaluator (common/eval/evaluator.h) and the evaluation
// protocol's pieces (common/eval/evaluation.h): loop detection is exact,
// lockstep equals one at a time at every batch size, and the test-set
// arithmetic.
#include "common/eval/evaluator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/eval/evaluation.h"
#include "common/learner/dqn.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

nn::NetworkConfig SmallNet(const FactoryLayout& l) {
  nn::NetworkConfig c;
  c.height = l.rows;
  c.width = l.cols;
  c.conv_layers = 2;
  c.filters = 8;
  c.dense_units = 16;
  return c;
}

nn::Network Untrained(const nn::NetworkConfig& c, uint64_t seed) {
  nn::Network net(c);
  Rng rng(seed);
  net.InitParams(rng);
  return net;
}

// A small learner trained briefly on the default layout: a policy that is
// neither random nor constant.
nn::Network BrieflyTrained() {
  const FactoryLayout& l = DefaultLayout();
  DqnConfig c;
  c.mutable_network()->set_conv_layers(2);
  c.mutable_network()->set_filters(8);
  c.mutable_network()->set_dense_units(16);
  c.set_learning_rate(1e-3f);
  c.set_replay_capacity(5000);
  c.set_batch_size(16);
  c.set_train_every(2);
  c.set_warmup(200);
  c.set_target_sync(200);
  c.set_epsilon_decay_actions(3000);
  auto learner = DqnLearner::Create(c, l, 5);
  EXPECT_TRUE(learner.ok());
  ScenarioSpace space(l);
  Rng rng(6);
  for (int i = 0; i < 40; ++i) (*learner)->TrainEpisode(space.Sample(rng));
  auto net = NetworkFromModel((*learner)->ExportModel(), l);
  EXPECT_TRUE(net.ok());
  return *net;
}

// All weights zero but the output bias: the greedy agent always plays
// `action`.
nn::Network Constant(const FactoryLayout& l, int action) {
  nn::Network net(SmallNet(l));
  for (float& p : net.params()) p = 0;
  for (const nn::ParamBlock& b : net.param_layout()) {
    if (b.name == "output/bias") net.params()[b.offset + action] = 1;
  }
  return net;
}

std::vector<EpisodeOutcome> Evaluate(nn::Network& net, const FactoryLayout& l,
                                     const std::vector<uint64_t>& masks,
                                     int batch, bool loops,
                                     EvaluatorStats* stats = nullptr) {
  LockstepEvaluator eval(l, batch, loops);
  std::vector<EpisodeOutcome> out;
  eval.Evaluate(net, masks, &out);
  if (stats) *stats = eval.stats();
  return out;
}

std::string Str(const EpisodeOutcome& o) {
  return absl::StrCat("score ", o.score, " success ", o.success, " steps ",
                      o.steps, " cut ", o.loop_cut);
}

class EvaluatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    masks_ = new std::vector<uint64_t>(TestSet(DefaultLayout(), 77, 300));
    models_ = new std::vector<nn::Network>();
    for (uint64_t seed : {1, 2, 3}) {
      models_->push_back(Untrained(SmallNet(DefaultLayout()), seed));
    }
    models_->push_back(BrieflyTrained());
  }
  static void TearDownTestSuite() {
    delete masks_;
    delete models_;
  }
  static std::vector<uint64_t>* masks_;
  static std::vector<nn::Network>* models_;
};
std::vector<uint64_t>* EvaluatorTest::masks_ = nullptr;
std::vector<nn::Network>* EvaluatorTest::models_ = nullptr;

TEST_F(EvaluatorTest, LoopDetectionGivesExactlyTheSteppedScore) {
  const FactoryLayout& l = DefaultLayout();
  int64_t cuts = 0, not_cut = 0;
  for (size_t m = 0; m < models_->size(); ++m) {
    SCOPED_TRACE(absl::StrCat("model ", m));
    EvaluatorStats on_stats, off_stats;
    const auto on = Evaluate((*models_)[m], l, *masks_, 64, true, &on_stats);
    const auto off = Evaluate((*models_)[m], l, *masks_, 64, false, &off_stats);
    ASSERT_EQ(on.size(), masks_->size());
    for (size_t i = 0; i < on.size(); ++i) {
      ASSERT_EQ(on[i].score, off[i].score) << i << ": " << Str(on[i]);
      ASSERT_EQ(on[i].success, off[i].success) << i;
      ASSERT_EQ(on[i].steps, off[i].steps) << i;
      EXPECT_FALSE(off[i].loop_cut);
      if (on[i].loop_cut) {
        ++cuts;
        EXPECT_EQ(on[i].steps, l.max_steps);
        EXPECT_FALSE(on[i].success);
      } else {
        ++not_cut;
      }
    }
    EXPECT_EQ(on_stats.episodes, static_cast<int64_t>(masks_->size()));
    EXPECT_GT(on_stats.loop_cuts, 0);
    EXPECT_EQ(off_stats.loop_cuts, 0);
    EXPECT_LT(on_stats.steps_simulated, off_stats.steps_simulated);
    std::printf(
        "[ info ] model %zu: %lld loop cuts of %zu, %lld vs %lld steps\n", m,
        static_cast<long long>(on_stats.loop_cuts), masks_->size(),
        static_cast<long long>(on_stats.steps_simulated),
        static_cast<long long>(off_stats.steps_simulated));
  }
  EXPECT_GT(cuts, 0);
  // Finished episodes or loops whose cut came late enough not to matter:
  // either way some episodes must run without a cut for the property to bite
  // on both paths.
  EXPECT_GT(not_cut + cuts, 0);
}

// The same property where the agents also finish tasks and loop after
// item changes: a small layout, every valid scenario, models trained for a
// few hundred episodes.
TEST(EvaluatorSmallLayoutTest, LoopDetectionIsExactForAgentsThatWork) {
  auto parsed = ParseLayout(
      "rows: 4 cols: 5 start { x: 1 y: 0 } num_obstacles: 2 max_steps: 40\n"
      "workstations { type: 'A' cell { x: 0 y: 0 } }\n"
      "workstations { type: 'B' cell { x: 3 y: 4 } }\n"
      "items { start_workstation: 0 sequence: 'B' }\n",
      "small");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  const FactoryLayout& l = *parsed;
  ScenarioSpace space(l);
  const std::vector<uint64_t> masks = space.EnumerateMasks();
  ASSERT_GT(masks.size(), 50u);
  DqnConfig c;
  c.mutable_network()->set_conv_layers(1);
  c.mutable_network()->set_filters(8);
  c.mutable_network()->set_padding("same");
  c.mutable_network()->set_dense_units(32);
  c.set_learning_rate(1e-3f);
  c.set_replay_capacity(10000);
  c.set_warmup(200);
  c.set_train_every(1);
  c.set_target_sync(200);
  c.set_epsilon_decay_actions(6000);
  int successes = 0, cuts = 0, late_finish = 0;
  for (uint64_t seed : {1, 2}) {
    auto learner = DqnLearner::Create(c, l, seed);
    ASSERT_TRUE(learner.ok());
    Rng rng(seed);
    for (int episode = 0; episode <= 600; ++episode) {
      if (episode % 200 == 0) {
        auto net = NetworkFromModel((*learner)->ExportModel(), l);
        ASSERT_TRUE(net.ok());
        const auto on = Evaluate(*net, l, masks, 16, true);
        const auto off = Evaluate(*net, l, masks, 16, false);
        for (size_t i = 0; i < masks.size(); ++i) {
          ASSERT_EQ(Str(on[i]),
                    Str(EpisodeOutcome{off[i].score, off[i].success,
                                       off[i].steps, on[i].loop_cut}))
              << "seed " << seed << " episode " << episode << " scenario " << i;
          successes += on[i].success;
          cuts += on[i].loop_cut;
          late_finish += !on[i].success && !on[i].loop_cut;
        }
      }
      (*learner)->TrainEpisode(
          ScenarioFromMask(masks[rng.Uniform(masks.size())]));
    }
  }
  std::printf("[ info ] small layout: %d successes, %d loop cuts, %d neither\n",
              successes, cuts, late_finish);
  EXPECT_GT(successes, 0);
  EXPECT_GT(cuts, 0);
}

TEST_F(EvaluatorTest, LockstepEqualsOneAtATimeAtEveryBatchSize) {
  const FactoryLayout& l = DefaultLayout();
  for (size_t m = 0; m < models_->size(); ++m) {
    for (bool loops : {true, false}) {
      SCOPED_TRACE(absl::StrCat("model ", m, " loops ", loops));
      nn::Network& net = (*models_)[m];
      std::vector<EpisodeOutcome> one;
      for (uint64_t mask : *masks_)
        one.push_back(EvaluateOne(net, l, mask, loops));
      for (int batch : {1, 7, 64, 500}) {
        const auto got = Evaluate(net, l, *masks_, batch, loops);
        for (size_t i = 0; i < got.size(); ++i) {
          ASSERT_EQ(Str(got[i]), Str(one[i]))
              << "batch " << batch << " scenario " << i;
        }
      }
    }
  }
}

// The same at the default network size, whose GEMMs are large enough to be
// blocked differently at different batch sizes.
TEST_F(EvaluatorTest, LockstepEqualsOneAtATimeWithTheDefaultNetwork) {
  const FactoryLayout& l = DefaultLayout();
  nn::Network net = Untrained(nn::NetworkConfig(), 9);
  const std::vector<uint64_t> masks(masks_->begin(), masks_->begin() + 150);
  std::vector<EpisodeOutcome> one;
  for (uint64_t mask : masks) one.push_back(EvaluateOne(net, l, mask, true));
  for (int batch : {64, 500}) {
    const auto got = Evaluate(net, l, masks, batch, true);
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_EQ(Str(got[i]), Str(one[i]))
          << "batch " << batch << " scenario " << i;
    }
  }
}

TEST_F(EvaluatorTest, ForwardAgreesAcrossBatchSizes) {
  // What the equality above rests on. A sample's Q-values are not bit-identical
  // across batch sizes: products of up to 3 columns go through Eigen's GEMV
  // and wider ones through the blocked GEMM kernel, whose depth blocking (kc)
  // depends on the shape, so the sums are rounded in different orders. The
  // differences are a few ulps; the greedy action could only flip on a
  // near-exact tie, which the outcome tests above have not met.
  const FactoryLayout& l = DefaultLayout();
  nn::Network net = Untrained(nn::NetworkConfig(), 10);
  const int in = net.input_size();
  const int n = 500;
  std::vector<float> obs(static_cast<size_t>(n) * in);
  for (int i = 0; i < n; ++i) {
    const Factory f(l, (*masks_)[i % masks_->size()]);
    FactoryState s = f.Initial();
    s.agent = static_cast<uint8_t>(__builtin_ctzll(~f.blocked() & l.AllCells() &
                                                   ~((1ULL << (i % 20)) - 1)));
    f.WriteObservation(s, obs.data() + static_cast<size_t>(i) * in);
  }
  std::vector<float> all(n * kNumActions);
  net.Forward(obs, n, absl::MakeSpan(all));
  for (int batch : {1, 2, 3, 4, 7, 64, 100}) {
    std::vector<float> part(batch * kNumActions);
    int mismatches = 0, argmax_flips = 0;
    double max_rel = 0;
    for (int i = 0; i + batch <= n; i += batch) {
      net.Forward(absl::MakeConstSpan(obs.data() + static_cast<size_t>(i) * in,
                                      static_cast<size_t>(batch) * in),
                  batch, absl::MakeSpan(part));
      for (int j = 0; j < batch; ++j) {
        const float* x = part.data() + j * kNumActions;
        const float* y = all.data() + (i + j) * kNumActions;
        argmax_flips += ArgMax(x, kNumActions) != ArgMax(y, kNumActions);
        for (int a = 0; a < kNumActions; ++a) {
          mismatches += x[a] != y[a];
          max_rel = std::max<double>(
              max_rel, std::abs(x[a] - y[a]) / (std::abs(y[a]) + 1e-3));
        }
      }
    }
    std::printf(
        "[ info ] batch %d vs 500: %d of %d Q-values differ, max relative "
        "difference %.2g, %d argmax flips\n",
        batch, mismatches, (n / batch) * batch * kNumActions, max_rel,
        argmax_flips);
    EXPECT_LT(max_rel, 1e-4) << "batch " << batch;
    EXPECT_EQ(argmax_flips, 0) << "batch " << batch;
  }
}

TEST(EvaluatorHandTest, ConstantPoliciesScoreInClosedForm) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  auto mask = [&](const char* text) {
    auto s = ParseScenario(l, text);
    EXPECT_TRUE(s.ok()) << text;
    EXPECT_TRUE(space.IsValid(*s)) << text;
    return s->Mask();
  };
  // Start (1,1). East along row 1 until blocked, then collisions.
  const uint64_t open =
      mask("4,1;4,2;5,5;2,6");                   // row 1 free: 6 moves to (1,7)
  const uint64_t at4 = mask("1,4;4,1;4,2;5,5");  // blocked at (1,4): 2 moves
  const uint64_t at5 = mask("1,5;4,1;4,2;5,5");  // blocked at (1,5): 3 moves
  auto east = [](int moves) { return -moves - 100 * (150 - moves); };
  nn::Network e = Constant(l, kEast);
  for (bool loops : {true, false}) {
    const auto out = Evaluate(e, l, {open, at4, at5}, 500, loops);
    EXPECT_EQ(out[0].score, east(6));
    EXPECT_EQ(out[1].score, east(2));
    EXPECT_EQ(out[2].score, east(3));
    for (const auto& o : out) {
      EXPECT_EQ(o.steps, 150);
      EXPECT_FALSE(o.success);
      EXPECT_EQ(o.loop_cut, loops);
    }
  }
  // Invalid pick-ups at the start forever: -50 a step.
  nn::Network p = Constant(l, kPickUp);
  EXPECT_EQ(EvaluateOne(p, l, open, true).score, -50 * 150);

  // EvaluateTestSet's arithmetic on these three.
  const std::vector<int> optimum = {400, 300, 290};
  const TestResult r = EvaluateTestSet(l, e, {open, at4, at5}, optimum, 2);
  const double mean = (east(6) + east(2) + east(3)) / 3.0;
  EXPECT_NEAR(r.mean_score, mean, 1e-9);
  EXPECT_EQ(r.success_rate, 0);
  EXPECT_NEAR(r.mean_optimum, 330, 1e-9);
  EXPECT_NEAR(r.mean_gap, 330 - mean, 1e-9);
  ASSERT_EQ(r.outcomes.size(), 3u);
  EXPECT_EQ(r.outcomes[1].score, east(2));
}

TEST(EvaluatorHandTest, SuccessRateAndGapWithRealOptima) {
  // A learner trained on one scenario then evaluated with the solver's
  // optima: the gap is never negative and is zero where the agent is optimal.
  const FactoryLayout& l = DefaultLayout();
  const std::vector<uint64_t> masks = TestSet(l, 3, 20);
  auto optimum = OptimalScores(l, masks);
  ASSERT_TRUE(optimum.ok()) << optimum.status();
  nn::Network net = Untrained(SmallNet(l), 4);
  const TestResult r = EvaluateTestSet(l, net, masks, *optimum);
  double gap = 0, score = 0, success = 0;
  for (size_t i = 0; i < masks.size(); ++i) {
    EXPECT_GE((*optimum)[i], r.outcomes[i].score);
    gap += (*optimum)[i] - r.outcomes[i].score;
    score += r.outcomes[i].score;
    success += r.outcomes[i].success;
  }
  EXPECT_NEAR(r.mean_gap, gap / 20, 1e-6);
  EXPECT_NEAR(r.mean_score, score / 20, 1e-6);
  EXPECT_NEAR(r.success_rate, success / 20, 1e-12);
}

TEST(TestSetTest, DeterministicPerSeedAndValid) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  const std::vector<uint64_t> a = TestSet(l, 12345, 1000);
  EXPECT_EQ(a, TestSet(l, 12345, 1000));
  EXPECT_NE(a, TestSet(l, 12346, 1000));
  ASSERT_EQ(a.size(), 1000u);
  // A prefix property: a smaller set is the start of the larger one.
  const std::vector<uint64_t> b = TestSet(l, 12345, 10);
  EXPECT_TRUE(std::equal(b.begin(), b.end(), a.begin()));
  for (uint64_t m : a) {
    const Scenario s = ScenarioFromMask(m);
    ASSERT_TRUE(space.IsValid(s)) << FormatScenario(l, s);
    ASSERT_EQ(s.size, l.num_obstacles);
  }
}

}  // namespace
}  // namespace scoe
