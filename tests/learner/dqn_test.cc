// The DQN learner (common/learner/dqn.h), its configuration
// (common/learner/dqn_config.h) and its replay buffer
// (common/learner/replay_buffer.h), on tiny layouts and networks so that the
// whole file runs in seconds.
#include "common/learner/dqn.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/eval/evaluator.h"
#include "common/learner/dqn_config.h"
#include "common/learner/replay_buffer.h"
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

Scenario Fixed(const FactoryLayout& l) {
  auto s = ParseScenario(l, "1,2");
  EXPECT_TRUE(s.ok());
  return *s;
}

std::string Bytes(const Transition& t) {
  return std::string(reinterpret_cast<const char*>(&t), sizeof(t));
}

TEST(EpsilonTest, PaperSchedule) {
  auto c = ResolveDqnConfig(DqnConfig());
  ASSERT_TRUE(c.ok());
  EXPECT_DOUBLE_EQ(Epsilon(*c, 0), 1.0);
  EXPECT_NEAR(Epsilon(*c, 10000), std::pow(0.1, 0.25), 1e-6);
  EXPECT_NEAR(Epsilon(*c, 20000), 0.316227766, 1e-6);
  EXPECT_NEAR(Epsilon(*c, 39999), 0.1, 1e-4);
  EXPECT_GT(Epsilon(*c, 39999), 0.1 - 1e-7);
  EXPECT_NEAR(Epsilon(*c, 40000), 0.1, 1e-7);
  EXPECT_NEAR(Epsilon(*c, 40001), 0.1, 1e-7);
  EXPECT_NEAR(Epsilon(*c, 1000000), 0.1, 1e-7);
  for (int64_t t = 0; t < 40000; t += 1000) {
    EXPECT_GT(Epsilon(*c, t), Epsilon(*c, t + 1000)) << t;
  }
}

TEST(EpsilonTest, LearnerUsesItsActionCount) {
  const FactoryLayout l = Tiny();
  auto learner = MustCreate(TinyConfig(), l, 1);
  EXPECT_DOUBLE_EQ(learner->epsilon(), 1.0);
  for (const Scenario& s : Scenarios(l, 5, 2)) learner->TrainEpisode(s);
  EXPECT_GT(learner->actions(), 0);
  EXPECT_DOUBLE_EQ(learner->epsilon(),
                   Epsilon(learner->config(), learner->actions()));
}

// Random play (epsilon 1 throughout, no training): the replay must be exactly
// what the environment did.
class ReplayContentTest : public ::testing::Test {
 protected:
  void SetUp() override {
    layout_ = Tiny();
    DqnConfig c = TinyConfig();
    c.set_replay_capacity(20000);
    c.set_warmup(1000000);  // no gradient steps: fast
    c.set_epsilon_decay_actions(1000000000);
    learner_ = MustCreate(c, layout_, 3);
    scenarios_ = Scenarios(layout_, 400, 4);
    for (const Scenario& s : scenarios_)
      results_.push_back(learner_->TrainEpisode(s));
  }
  FactoryLayout layout_;
  std::unique_ptr<DqnLearner> learner_;
  std::vector<Scenario> scenarios_;
  std::vector<TrainEpisodeResult> results_;
};

TEST_F(ReplayContentTest, TerminalOnlyOnSuccessTruncationIsNot) {
  const ReplayBuffer& replay = learner_->replay();
  int pos = 0, successes = 0, truncations = 0;
  for (const TrainEpisodeResult& r : results_) {
    ASSERT_LE(pos + r.steps, replay.size());
    for (int k = 0; k < r.steps; ++k) {
      const bool last = k == r.steps - 1;
      EXPECT_EQ(replay.at(pos + k).terminal, last && r.success ? 1 : 0)
          << "step " << k << " of " << r.steps;
    }
    if (r.success) {
      ++successes;
      EXPECT_LT(r.steps, layout_.max_steps + 1);
    } else {
      ++truncations;
      EXPECT_EQ(r.steps, layout_.max_steps);
    }
    pos += r.steps;
  }
  EXPECT_EQ(pos, replay.size());
  EXPECT_GT(successes, 0);
  EXPECT_GT(truncations, 0);
}

TEST_F(ReplayContentTest, StoredStatesRebuildTheEnvironmentsObservations) {
  const ReplayBuffer& replay = learner_->replay();
  const int obs = kObservationPlanes * layout_.num_cells;
  std::vector<float> from_env(obs), from_replay(obs);
  int pos = 0;
  for (size_t e = 0; e < results_.size(); ++e) {
    SmartFactoryEnv env(layout_, scenarios_[e]);
    for (int k = 0; k < results_[e].steps; ++k) {
      const Transition& t = replay.at(pos + k);
      ASSERT_EQ(t.obstacles(), scenarios_[e].Mask());
      ASSERT_EQ(t.state, env.state());
      env.WriteObservation(absl::MakeSpan(from_env));
      Factory(layout_, t.obstacles())
          .WriteObservation(t.state, from_replay.data());
      ASSERT_EQ(from_env, from_replay) << "episode " << e << " step " << k;
      const StepResult r = env.Step(t.action);
      ASSERT_EQ(t.reward, static_cast<int>(r.reward));
      ASSERT_EQ(t.next, env.state());
      ASSERT_EQ(t.terminal, r.success ? 1 : 0);
    }
    ASSERT_TRUE(env.done());
    pos += results_[e].steps;
  }
}

TEST(ReplayBufferTest, RingSaveLoadRoundTrip) {
  ReplayBuffer a(5);
  Transition t{};
  for (int i = 0; i < 7; ++i) {  // wraps: slots 0 and 1 overwritten
    t.set_obstacles(0x123456789ULL + i);
    t.action = static_cast<uint8_t>(i % 6);
    t.reward = static_cast<int16_t>(-i);
    t.state.agent = static_cast<uint8_t>(i);
    a.Add(t);
  }
  EXPECT_EQ(a.size(), 5);
  EXPECT_EQ(a.at(0).state.agent, 5);
  EXPECT_EQ(a.at(2).state.agent, 2);
  EXPECT_EQ(a.at(0).obstacles(), 0x123456789ULL + 5);
  ReplayData saved;
  a.Save(&saved);
  EXPECT_EQ(saved.records().size(), 5 * sizeof(Transition));
  ReplayBuffer b(5);
  ASSERT_TRUE(b.Load(saved).ok());
  for (int i = 0; i < 5; ++i) EXPECT_EQ(Bytes(a.at(i)), Bytes(b.at(i)));
  // Both continue identically (the write position was restored).
  t.state.agent = 42;
  a.Add(t);
  b.Add(t);
  ReplayData sa, sb;
  a.Save(&sa);
  b.Save(&sb);
  EXPECT_TRUE(MessageDifferencer::Equals(sa, sb));
  EXPECT_EQ(b.at(2).state.agent, 42);

  // A partly filled buffer too.
  ReplayBuffer c(5), d(5);
  c.Add(t);
  c.Add(t);
  c.Save(&saved);
  ASSERT_TRUE(d.Load(saved).ok());
  EXPECT_EQ(d.size(), 2);
}

TEST(ReplayBufferTest, LoadRejectsInconsistentSizes) {
  ReplayBuffer a(4);
  Transition t{};
  a.Add(t);
  a.Add(t);
  ReplayData good;
  a.Save(&good);
  auto error = [&](auto mutate) {
    ReplayData bad = good;
    mutate(bad);
    ReplayBuffer b(4);
    const absl::Status s = b.Load(bad);
    EXPECT_FALSE(s.ok());
    EXPECT_EQ(b.size(), 0);
    return std::string(s.message());
  };
  EXPECT_THAT(error([](ReplayData& d) { d.set_capacity(5); }),
              HasSubstr("replay.capacity"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_record_bytes(36); }),
              HasSubstr("replay.record_bytes"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_size(3); }),
              HasSubstr("inconsistent"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_size(5); }),
              HasSubstr("inconsistent"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_size(-1); }),
              HasSubstr("inconsistent"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_next(4); }),
              HasSubstr("inconsistent"));
  EXPECT_THAT(error([](ReplayData& d) { d.set_next(-1); }),
              HasSubstr("inconsistent"));
  EXPECT_THAT(error([](ReplayData& d) { d.mutable_records()->pop_back(); }),
              HasSubstr("inconsistent"));
  // Not yet full, the next write goes to slot `size`; anything else would
  // make Add() and the ring disagree.
  EXPECT_THAT(error([](ReplayData& d) { d.set_next(0); }),
              HasSubstr("inconsistent"));
}

// The TD target, checked by redoing one gradient step by hand. max_steps 1:
// each episode is one truncated action followed by one gradient step on a
// minibatch of 1 drawn from a replay of 2 slots: the new (truncated, so
// bootstrapping) transition or a planted terminal one.
TEST(DqnTest, TdTargetBootstrapsExceptAfterSuccess) {
  const FactoryLayout l = Tiny(/*max_steps=*/1);
  DqnConfig c = OneStepConfig(/*replay_capacity=*/2);
  c.set_target_sync(1000);
  const Scenario scenario = Fixed(l);
  const Factory factory(l, scenario);

  Transition planted{};
  planted.set_obstacles(scenario.Mask());
  planted.state = factory.Initial();
  planted.state.carried = 0;
  planted.next = planted.state;
  planted.next.carried = -1;
  planted.next.items[0] = FactoryState::Item(1, 1);
  planted.next.agent = static_cast<uint8_t>(l.CellIndex(1, 3));
  planted.action = kPlace;
  planted.reward = 100;
  planted.terminal = 1;
  planted.steps = 1;

  // The update for transition `t`, bootstrapping when `bootstrap`.
  auto expected = [&](const LearnerState& before, const Transition& t,
                      bool bootstrap) {
    HandStep h = HandStepOf(before, l, t);
    std::vector<float> qn(kNumActions);
    h.target.Forward(h.next, 1, absl::MakeSpan(qn));
    float y = t.reward;
    if (bootstrap) y += 0.9f * qn[ArgMax(qn.data(), kNumActions)];
    return AdamStepByHand(before, h, t.action, y);
  };

  int checked_terminal = 0, checked_truncated = 0;
  for (uint64_t seed = 1;
       seed <= 40 && (checked_terminal < 2 || checked_truncated < 2); ++seed) {
    auto fresh = MustCreate(c, l, seed);
    // A few steps first so that Adam's moments are not zero.
    for (int i = 0; i < 3; ++i) fresh->TrainEpisode(scenario);
    LearnerState before;
    fresh->SaveState(&before);
    ReplayData* rd = before.mutable_replay();
    rd->set_size(2);
    rd->set_next(0);
    rd->set_records(Bytes(planted) + Bytes(planted));  // slot 0 is refilled
    auto learner = DqnLearner::FromState(before);
    ASSERT_TRUE(learner.ok()) << learner.status();
    const TrainEpisodeResult r = (*learner)->TrainEpisode(scenario);
    ASSERT_EQ(r.steps, 1);
    ASSERT_EQ(r.gradient_steps, 1);
    const Transition fresh_t = (*learner)->replay().at(0);
    ASSERT_EQ(fresh_t.terminal, 0);  // truncated at max_steps
    ASSERT_EQ(Bytes((*learner)->replay().at(1)), Bytes(planted));
    const absl::Span<const float> got = (*learner)->online().params();
    const std::vector<float> got_v(got.begin(), got.end());
    const std::vector<float> if_fresh = expected(before, fresh_t, true);
    const std::vector<float> if_planted = expected(before, planted, false);
    const std::vector<float> if_planted_bootstrapped =
        expected(before, planted, true);
    ASSERT_NE(if_planted, if_planted_bootstrapped);
    if (got_v == if_planted) {
      ++checked_terminal;
    } else {
      EXPECT_EQ(got_v, if_fresh)
          << "seed " << seed << ": the update matches neither transition";
      EXPECT_NE(got_v, if_planted_bootstrapped);
      ++checked_truncated;
    }
  }
  EXPECT_GE(checked_terminal, 2);
  EXPECT_GE(checked_truncated, 2);
}

TEST(DqnTest, RestoredLearnerContinuesBitIdentically) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 40, 5);
  auto a = MustCreate(TinyConfig(), l, 7);
  for (int i = 0; i < 20; ++i) a->TrainEpisode(scenarios[i]);
  LearnerState mid;
  a->SaveState(&mid);
  ASSERT_EQ(mid.replay().size(), 300);  // wrapped at least once
  ASSERT_GT(mid.gradient_steps(), 25);  // target synced at least once
  // Through the wire format, as a worker would receive it.
  LearnerState wire;
  ASSERT_TRUE(wire.ParseFromString(mid.SerializeAsString()));
  auto b = DqnLearner::FromState(wire);
  ASSERT_TRUE(b.ok()) << b.status();
  for (int i = 20; i < 40; ++i) {
    const TrainEpisodeResult ra = a->TrainEpisode(scenarios[i]);
    const TrainEpisodeResult rb = (*b)->TrainEpisode(scenarios[i]);
    ASSERT_EQ(ra.score, rb.score);
    ASSERT_EQ(ra.steps, rb.steps);
    ASSERT_EQ(ra.td_loss, rb.td_loss);
  }
  LearnerState sa, sb;
  a->SaveState(&sa);
  (*b)->SaveState(&sb);
  EXPECT_FALSE(MessageDifferencer::Equals(sa, mid));
  // Parameters, Adam moments and step, counters, rng and replay, exactly.
  EXPECT_TRUE(MessageDifferencer::Equals(sa, sb));
  EXPECT_EQ(sa.SerializeAsString(), sb.SerializeAsString());
  EXPECT_EQ(sa.episodes(), 40);
}

TEST(DqnTest, SameSeedSameWeightsDifferentSeedsDiffer) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 15, 6);
  auto run = [&](uint64_t seed) {
    auto learner = MustCreate(TinyConfig(), l, seed);
    for (const Scenario& s : scenarios) learner->TrainEpisode(s);
    EXPECT_GT(learner->gradient_steps(), 0);
    LearnerState st;
    learner->SaveState(&st);
    return st;
  };
  const LearnerState a = run(11), b = run(11), c = run(12);
  EXPECT_TRUE(MessageDifferencer::Equals(a, b));
  EXPECT_NE(std::vector<float>(a.online().begin(), a.online().end()),
            std::vector<float>(c.online().begin(), c.online().end()));
}

TEST(DqnTest, ParallelTargetForwardIsBitIdentical) {
  const FactoryLayout l = Tiny();
  const std::vector<Scenario> scenarios = Scenarios(l, 15, 6);
  auto run = [&](bool parallel) {
    auto learner = MustCreate(TinyConfig(), l, 11);
    learner->set_parallel(parallel);
    for (const Scenario& s : scenarios) learner->TrainEpisode(s);
    EXPECT_GT(learner->gradient_steps(), 0);
    LearnerState st;
    learner->SaveState(&st);
    return st.SerializeAsString();
  };
  EXPECT_EQ(run(true), run(false));
}

TEST(DqnTest, LearnerStateSizeAtAFullDefaultBuffer) {
  const FactoryLayout& l = DefaultLayout();
  auto learner = MustCreate(DqnConfig(), l, 1);
  ASSERT_EQ(learner->config().replay_capacity(), 50000);
  ScenarioSpace space(l);
  Rng rng(1);
  const Scenario s = space.Sample(rng);
  learner->TrainEpisode(s);  // a real transition to replicate
  LearnerState st;
  learner->SaveState(&st);
  const std::string one = st.replay().records().substr(0, sizeof(Transition));
  std::string records;
  for (int i = 0; i < 50000; ++i) records += one;
  st.mutable_replay()->set_size(50000);
  st.mutable_replay()->set_next(0);
  st.mutable_replay()->set_records(records);
  auto full = DqnLearner::FromState(st);
  ASSERT_TRUE(full.ok()) << full.status();
  LearnerState out;
  (*full)->SaveState(&out);
  const size_t bytes = out.ByteSizeLong();
  const int params = (*full)->online().num_params();
  std::printf(
      "[ info ] LearnerState at a full default buffer: %zu bytes (%.2f MB; "
      "%d params x 4 vectors, replay %zu bytes)\n",
      bytes, bytes / 1e6, params, out.replay().records().size());
  RecordProperty("learner_state_bytes", static_cast<int>(bytes));
  EXPECT_EQ(out.replay().records().size(), 50000u * sizeof(Transition));
  EXPECT_LT(bytes, 4u * 1000 * 1000);
}

// Learning must work: one fixed scenario, learned to greedy success.
TEST(DqnTest, LearnsAFixedEasyScenario) {
  const FactoryLayout l = Tiny();
  const Scenario scenario = Fixed(l);
  DqnConfig c = TinyConfig();
  c.set_replay_capacity(5000);
  c.set_batch_size(32);
  c.set_train_every(1);
  c.set_warmup(200);
  c.set_target_sync(100);
  c.set_epsilon_decay_actions(3000);
  auto learner = MustCreate(c, l, 21);
  auto greedy = [&] {
    auto net = NetworkFromModel(learner->ExportModel(), l);
    EXPECT_TRUE(net.ok());
    return EvaluateOne(*net, l, scenario.Mask());
  };
  ASSERT_FALSE(greedy().success) << "the untrained agent already succeeds";
  int solved_at = -1;
  EpisodeOutcome last;
  for (int episode = 1; episode <= 3000 && solved_at < 0; ++episode) {
    learner->TrainEpisode(scenario);
    if (episode % 20 == 0) {
      last = greedy();
      if (last.success) solved_at = episode;
    }
  }
  std::printf(
      "[ info ] greedy success after %d episodes (score %d in %d steps)\n",
      solved_at, last.score, last.steps);
  ASSERT_GT(solved_at, 0) << "not learned in 3000 episodes; last greedy score "
                          << last.score;
  EXPECT_EQ(last.score, 2 * 100 - 3);  // the optimum: P E S E D
}

TEST(DqnTest, NetworkFromModelChecksTheParameterCount) {
  const FactoryLayout l = Tiny();
  auto learner = MustCreate(TinyConfig(), l, 1);
  Model m = learner->ExportModel();
  auto net = NetworkFromModel(m, l);
  ASSERT_TRUE(net.ok()) << net.status();
  EXPECT_EQ(std::vector<float>(net->params().begin(), net->params().end()),
            std::vector<float>(m.params().begin(), m.params().end()));
  m.mutable_params()->RemoveLast();
  auto bad = NetworkFromModel(m, l);
  ASSERT_FALSE(bad.ok());
  EXPECT_THAT(std::string(bad.status().message()), HasSubstr("model.params"));
  m.mutable_params()->Add(0);
  m.mutable_params()->Add(0);
  EXPECT_FALSE(NetworkFromModel(m, l).ok());
}

TEST(DqnTest, FromStateRejectsMismatchedVectors) {
  const FactoryLayout l = Tiny();
  auto learner = MustCreate(TinyConfig(), l, 1);
  LearnerState st;
  learner->SaveState(&st);
  LearnerState bad = st;
  bad.mutable_adam_v()->RemoveLast();
  auto r = DqnLearner::FromState(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("learner.adam_v"));
  bad = st;
  bad.mutable_config()->set_gamma(3);
  EXPECT_FALSE(DqnLearner::FromState(bad).ok());
  EXPECT_TRUE(DqnLearner::FromState(st).ok());
}

TEST(DqnTest, ArgMaxTiesGoToTheLowestIndex) {
  const float q[6] = {1, 3, 3, -1, 3, 0};
  EXPECT_EQ(ArgMax(q, 6), 1);
  const float r[6] = {0, 0, 0, 0, 0, 0};
  EXPECT_EQ(ArgMax(r, 6), 0);
  const float s[6] = {0, 0, 0, 0, 0, 0.5f};
  EXPECT_EQ(ArgMax(s, 6), 5);
}

}  // namespace
}  // namespace scoe
