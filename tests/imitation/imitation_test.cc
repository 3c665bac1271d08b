// Behaviour cloning: the set cross-entropy by hand and against central
// differences, the demonstrations, determinism, DAgger's bookkeeping, and a
// small run that clones the planner on the tiny layout.
#include "common/imitation/imitation.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/eval/certify.h"
#include "common/imitation/expert.h"
#include "common/learner/dqn.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/dqn_fixtures.h"

namespace scoe {
namespace {

using ::scoe::testing::TinyLayout;
using ::testing::HasSubstr;

TEST(OptimalSetCrossEntropyTest, ByHand) {
  // logits (0, ln 2, ln 3) -> p = (1, 2, 3) / 6; set {1, 2}: P = 5/6.
  const std::vector<float> z = {0, std::log(2.0f), std::log(3.0f)};
  const std::vector<uint8_t> set = {0b110};
  std::vector<float> grad(3);
  const float loss = OptimalSetCrossEntropy(z, 1, 3, set, absl::MakeSpan(grad));
  EXPECT_NEAR(loss, -std::log(5.0 / 6.0), 1e-6);
  // p_k - [k in set] p_k / P: 1/6, 2/6 - 2/5, 3/6 - 3/5.
  EXPECT_NEAR(grad[0], 1.0 / 6, 1e-6);
  EXPECT_NEAR(grad[1], 2.0 / 6 - 2.0 / 5, 1e-6);
  EXPECT_NEAR(grad[2], 3.0 / 6 - 3.0 / 5, 1e-6);
}

TEST(OptimalSetCrossEntropyTest, GradientMatchesCentralDifferences) {
  std::vector<float> z = {0.3f, -1.2f, 2.0f, 0.0f, 0.7f, -0.4f,
                          1.5f, 1.4f,  -2.f, 0.1f, 0.2f, 0.9f};
  const std::vector<uint8_t> sets = {0b000101, 0b110000};
  std::vector<float> grad(12), scratch(12);
  OptimalSetCrossEntropy(z, 2, 6, sets, absl::MakeSpan(grad));
  for (int i = 0; i < 12; ++i) {
    const float keep = z[i];
    z[i] = keep + 1e-3f;
    const double up =
        OptimalSetCrossEntropy(z, 2, 6, sets, absl::MakeSpan(scratch));
    z[i] = keep - 1e-3f;
    const double down =
        OptimalSetCrossEntropy(z, 2, 6, sets, absl::MakeSpan(scratch));
    z[i] = keep;
    EXPECT_NEAR(grad[i], (up - down) / 2e-3, 1e-3) << i;
  }
}

TEST(ImitationTest, OptimalTrajectoryIsLabelledAndShortest) {
  const FactoryLayout l = TinyLayout();
  for (uint64_t mask : ScenarioSpace(l).EnumerateMasks()) {
    Expert expert(l, mask);
    const std::vector<LabelledState> t = OptimalTrajectory(l, mask);
    ASSERT_EQ(static_cast<int>(t.size()),
              expert.ActionsToGo(expert.factory().Initial()));
    for (size_t i = 0; i < t.size(); ++i) {
      EXPECT_EQ(t[i].obstacles, mask);
      EXPECT_EQ(t[i].state.t, i);
      EXPECT_NE(t[i].optimal, 0);
      EXPECT_EQ(t[i].optimal, expert.OptimalActions(t[i].state));
    }
  }
}

ImitationOptions Small() {
  ImitationOptions o;
  o.network.set_conv_layers(1);
  o.network.set_filters(8);
  o.network.set_padding("same");
  o.network.set_dense_units(32);
  o.half = HalfSelection::kAll;
  o.scenarios = 6;
  o.steps = 600;
  o.dagger_rounds = 2;
  o.dagger_scenarios = 9;
  o.dagger_steps = 300;
  o.batch = 16;
  o.learning_rate = 3e-3;
  return o;
}

// Cloning the planner on the tiny layout: every scenario solved greedily,
// the model is what certify plays, and the run is a function of its seed.
TEST(ImitationTest, ClonesThePlannerOnTheTinyLayoutDeterministically) {
  const FactoryLayout l = TinyLayout();
  auto a = TrainImitation(l, Small());
  ASSERT_TRUE(a.ok()) << a.status();
  auto b = TrainImitation(l, Small());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a->model.SerializeAsString(), b->model.SerializeAsString());
  ImitationOptions other = Small();
  other.seed = 2;
  auto c = TrainImitation(l, other);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(a->model.SerializeAsString(), c->model.SerializeAsString());

  ASSERT_EQ(a->rounds.size(), 3u);
  EXPECT_EQ(a->rounds[0].rolled_out, 0);
  for (size_t i = 1; i < a->rounds.size(); ++i) {
    const ImitationRound& r = a->rounds[i];
    EXPECT_EQ(r.rolled_out, 9);
    EXPECT_LE(r.optimal, r.successes);
    EXPECT_LE(r.successes, r.rolled_out);
    EXPECT_EQ(r.data_size, a->rounds[i - 1].data_size + r.added_states);
  }
  EXPECT_GT(a->rounds.back().train_accuracy, 0.99);

  auto net = NetworkFromModel(a->model, l);
  ASSERT_TRUE(net.ok()) << net.status();
  const std::vector<uint64_t> masks = ScenarioSpace(l).EnumerateMasks();
  const std::vector<EpisodeOutcome> outcomes =
      EvaluateAll(l, *net, masks, 1, 16, nullptr);
  for (size_t i = 0; i < masks.size(); ++i) {
    Expert expert(l, masks[i]);
    EXPECT_TRUE(outcomes[i].success) << i;
    EXPECT_EQ(outcomes[i].steps, expert.ActionsToGo(expert.factory().Initial()))
        << i;
  }
}

// With no training at first, the policy is poor: DAgger rolls it out and adds
// the labelled states of its non-optimal episodes.
TEST(ImitationTest, DaggerAddsTheStatesOfNonOptimalEpisodes) {
  const FactoryLayout l = TinyLayout();
  ImitationOptions o = Small();
  o.steps = 0;
  o.dagger_rounds = 1;
  o.dagger_steps = 0;
  auto r = TrainImitation(l, o);
  ASSERT_TRUE(r.ok());
  const ImitationRound& round = r->rounds[1];
  EXPECT_LT(round.optimal, round.rolled_out);
  // At least the optimal trajectory of each non-optimal episode.
  EXPECT_GE(round.added_states, (round.rolled_out - round.optimal) * 5);
}

// The learning-rate decay: at a final rate equal to the first, the rounds'
// fresh Adams carry the moments exactly (the same bytes as no decay); a
// lower final rate changes the result.
TEST(ImitationTest, LearningRateDecayCarriesAdamsMoments) {
  const FactoryLayout l = TinyLayout();
  ImitationOptions o = Small();
  auto constant = TrainImitation(l, o);
  o.final_learning_rate = o.learning_rate;
  auto same = TrainImitation(l, o);
  o.final_learning_rate = o.learning_rate / 100;
  auto decayed = TrainImitation(l, o);
  ASSERT_TRUE(constant.ok() && same.ok() && decayed.ok());
  EXPECT_EQ(constant->model.SerializeAsString(),
            same->model.SerializeAsString());
  EXPECT_NE(constant->model.SerializeAsString(),
            decayed->model.SerializeAsString());
}

TEST(ImitationTest, OptionsAreValidatedByName) {
  const FactoryLayout l = TinyLayout();
  struct Case {
    const char* name;
    void (*set)(ImitationOptions*);
  };
  const Case cases[] = {
      {"--scenarios", [](ImitationOptions* o) { o->scenarios = 0; }},
      {"--batch", [](ImitationOptions* o) { o->batch = 0; }},
      {"--dagger-rounds", [](ImitationOptions* o) { o->dagger_rounds = -1; }},
      {"--learning-rate", [](ImitationOptions* o) { o->learning_rate = 0; }},
      {"--final-learning-rate",
       [](ImitationOptions* o) { o->final_learning_rate = 2; }},
      {"dqn.network.filters",
       [](ImitationOptions* o) { o->network.set_filters(0); }},
  };
  for (const Case& k : cases) {
    ImitationOptions o = Small();
    k.set(&o);
    auto r = TrainImitation(l, o);
    ASSERT_FALSE(r.ok()) << k.name;
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(k.name));
  }
}

}  // namespace
}  // namespace scoe
