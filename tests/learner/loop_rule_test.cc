// The loop rule of the DQN learner (DqnConfig.loop_rule, issue 23): the
// closed-form continuation of a greedy cycle by hand; on hand-built episodes
// (a fixed greedy network, no gradient steps) the transitions it marks
// against a naive reference built from the replay, and that `cut` ends a
// training episode where the evaluator cuts the same greedy episode, with
// its score; exploratory actions never count; validation; and save/restore.
#include <algorithm>
#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/smart_factory.h"
#include "common/eval/evaluator.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/dqn_fixtures.h"

namespace scoe {
namespace {

using ::scoe::testing::MustCreate;
using ::scoe::testing::Scenarios;
using ::scoe::testing::TinyConfig;
using ::testing::HasSubstr;

TEST(ContinueLoopTest, ByHand) {
  // Back at time 2's state at time 4: the steps 3 and 4 repeat.
  const std::vector<float> rewards = {0, 5, 7, -1, -100, 0, 0, 0, 0, 0, 0};
  const LoopContinuation c =
      ContinueLoop(rewards, /*prev=*/2, /*now=*/4, /*max_steps=*/10, 0.5);
  // Six more steps: -1, -100, -1, -100, -1, -100.
  EXPECT_EQ(c.score, -303);
  EXPECT_DOUBLE_EQ(c.value, -1 - 100 * 0.5 - 1 * 0.25 - 100 * 0.125 -
                                1 * 0.0625 - 100 * 0.03125);
  // A period of one (a collision against a wall) and no step left.
  EXPECT_EQ(ContinueLoop(rewards, 3, 4, 7, 0.9).score, -300);
  EXPECT_DOUBLE_EQ(ContinueLoop(rewards, 3, 4, 7, 0.9).value,
                   -100 * (1 + 0.9 + 0.81));
  EXPECT_EQ(ContinueLoop(rewards, 2, 4, 4, 0.5).score, 0);
  EXPECT_EQ(ContinueLoop(rewards, 2, 4, 4, 0.5).value, 0);
}

TEST(LoopRuleConfigTest, OffIsTheUnsetDefaultAndOthersAreRefused) {
  DqnConfig unset;
  DqnConfig off;
  off.set_loop_rule("off");
  auto a = ResolveDqnConfig(unset);
  auto b = ResolveDqnConfig(off);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_FALSE(b->has_loop_rule());
  EXPECT_EQ(a->SerializeAsString(), b->SerializeAsString());
  EXPECT_EQ(GetLoopRule(*a), LoopRule::kOff);
  for (const char* rule : {"mark", "cut", "explore"}) {
    DqnConfig c;
    c.set_loop_rule(rule);
    auto r = ResolveDqnConfig(c);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_EQ(r->loop_rule(), rule);
  }
  for (const char* p : {"paper", "standard", "fast"}) {
    EXPECT_FALSE(DqnPreset(p)->has_loop_rule()) << p;
  }
  DqnConfig bad;
  bad.set_loop_rule("break");
  auto r = ResolveDqnConfig(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()),
              HasSubstr("dqn.loop_rule: 'break' (allowed: off, mark, cut, "
                        "explore)"));
  DqnConfig nstep;
  nstep.set_loop_rule("cut");
  nstep.set_n_step(3);
  r = ResolveDqnConfig(nstep);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()),
              HasSubstr("dqn.loop_rule: 'cut' needs n_step 1 (n_step is 3)"));
  // explore changes no target, so n-step returns are fine.
  nstep.set_loop_rule("explore");
  EXPECT_TRUE(ResolveDqnConfig(nstep).ok());
}

// A learner that never trains and never explores (epsilon 0, no gradient
// step): its greedy policy is fixed, so in this deterministic domain every
// episode that does not succeed ends in a greedy cycle.
DqnConfig Frozen(const std::string& rule, float epsilon = 0) {
  DqnConfig c = TinyConfig();
  c.set_epsilon_start(epsilon);
  c.set_epsilon_end(epsilon);
  c.set_warmup(10000000);
  c.set_replay_capacity(100000);
  c.set_gamma(0.9f);
  if (!rule.empty()) c.set_loop_rule(rule);
  return c;
}

bool SameExceptClock(const FactoryState& a, const FactoryState& b) {
  return a.agent == b.agent && a.carried == b.carried && a.items == b.items;
}

// The naive reference: for the episode's records `ep` (one-step, in order),
// whether record k's next state repeats a state of the episode since the
// carried item last changed (all actions greedy here). The step that
// reaches max_steps is a truncation, as without the rule.
std::vector<bool> NaiveClosures(const std::vector<Transition>& ep,
                                int max_steps) {
  std::vector<bool> out(ep.size(), false);
  for (size_t k = 0; k < ep.size(); ++k) {
    const FactoryState& next = ep[k].next;
    if (next.t >= max_steps) continue;
    for (size_t j = k + 1; j-- > 0;) {
      if (ep[j].state.carried != next.carried) break;
      if (SameExceptClock(ep[j].state, next)) {
        out[k] = true;
        break;
      }
    }
  }
  return out;
}

struct Episode {
  TrainEpisodeResult result;
  std::vector<Transition> records;
};

std::vector<Episode> RunFrozen(const DqnConfig& c, const FactoryLayout& l,
                               const std::vector<Scenario>& scenarios) {
  auto learner = MustCreate(c, l, 17);
  std::vector<Episode> out;
  for (const Scenario& s : scenarios) {
    const int before = learner->replay().size();
    Episode e;
    e.result = learner->TrainEpisode(s);
    for (int i = before; i < learner->replay().size(); ++i) {
      e.records.push_back(learner->replay().at(i));
    }
    EXPECT_EQ(learner->gradient_steps(), 0);
    out.push_back(e);
  }
  return out;
}

TEST(LoopRuleTest, MarkStoresEveryGreedyClosureAsATerminalLoopValue) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<Scenario> scenarios = Scenarios(l, 30, 3);
  const std::vector<Episode> off = RunFrozen(Frozen(""), l, scenarios);
  const std::vector<Episode> mark = RunFrozen(Frozen("mark"), l, scenarios);
  const float gamma = 0.9f;
  int closures = 0;
  for (size_t e = 0; e < scenarios.size(); ++e) {
    const std::vector<Transition>& a = off[e].records;
    const std::vector<Transition>& b = mark[e].records;
    // Mark changes no action: the same episode, to max_steps or success.
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(off[e].result.score, mark[e].result.score);
    EXPECT_EQ(off[e].result.loop_closures, 0);
    const std::vector<bool> naive = NaiveClosures(a, l.max_steps);
    int marked = 0;
    for (size_t k = 0; k < a.size(); ++k) {
      EXPECT_TRUE(a[k].state == b[k].state && a[k].next == b[k].next);
      EXPECT_EQ(a[k].terminal, off[e].result.success && k + 1 == a.size());
      if (!naive[k]) {
        EXPECT_EQ(b[k].terminal, a[k].terminal) << "episode " << e;
        EXPECT_EQ(b[k].reward, a[k].reward);
        continue;
      }
      ++marked;
      // The cycle: back to the state of time `prev`; the rewards from the
      // unmarked run.
      int prev = -1;
      for (size_t j = k + 1; j-- > 0;) {
        if (SameExceptClock(a[j].state, a[k].next)) {
          prev = a[j].state.t;
          break;
        }
      }
      ASSERT_GE(prev, 0);
      std::vector<float> rewards(l.max_steps + 1, 0);
      for (const Transition& t : a) rewards[t.next.t] = t.reward;
      const LoopContinuation c =
          ContinueLoop(rewards, prev, a[k].next.t, l.max_steps, gamma);
      EXPECT_EQ(b[k].terminal, 1);
      EXPECT_EQ(b[k].reward, static_cast<float>(a[k].reward + gamma * c.value));
      // A cycle changes no item, so all its rewards are penalties.
      EXPECT_LT(b[k].reward, a[k].reward);
    }
    EXPECT_EQ(marked, mark[e].result.loop_closures) << "episode " << e;
    // A frozen greedy policy that fails loops from its first closure on:
    // every later step but the last (the truncation) closes it again.
    if (marked > 0) {
      EXPECT_FALSE(mark[e].result.success);
      size_t first = 0;
      while (!naive[first]) ++first;
      EXPECT_EQ(a.size(), static_cast<size_t>(l.max_steps));
      EXPECT_EQ(marked, static_cast<int>(a.size() - 1 - first))
          << "episode " << e;
    }
    closures += marked;
  }
  EXPECT_GT(closures, 100);
}

TEST(LoopRuleTest, CutEndsWhereTheEvaluatorCutsWithItsScore) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<Scenario> scenarios = Scenarios(l, 30, 3);
  auto learner = MustCreate(Frozen("cut"), l, 17);
  auto net = NetworkFromModel(learner->ExportModel(), l);
  ASSERT_TRUE(net.ok()) << net.status();
  const std::vector<Episode> mark = RunFrozen(Frozen("mark"), l, scenarios);
  int cuts = 0;
  for (size_t e = 0; e < scenarios.size(); ++e) {
    const int before = learner->replay().size();
    const TrainEpisodeResult r = learner->TrainEpisode(scenarios[e]);
    const EpisodeOutcome o =
        EvaluateOne(*net, l, scenarios[e].Mask(), /*loop_detection=*/true);
    EXPECT_EQ(r.score, o.score) << "episode " << e;
    EXPECT_EQ(r.success, o.success);
    EXPECT_EQ(r.loop_closures, o.loop_cut ? 1 : 0);
    EXPECT_EQ(learner->replay().size() - before, r.steps);
    if (!o.loop_cut) continue;
    ++cuts;
    // The episode is mark's up to its first closure, which it ends with.
    const std::vector<Transition>& m = mark[e].records;
    ASSERT_LE(r.steps, static_cast<int>(m.size()));
    for (int k = 0; k < r.steps; ++k) {
      const Transition& t = learner->replay().at(before + k);
      EXPECT_EQ(t.terminal, m[k].terminal);
      EXPECT_EQ(t.reward, m[k].reward);
      EXPECT_EQ(t.terminal, k == r.steps - 1 ? 1 : 0);
    }
  }
  EXPECT_GT(cuts, 10);
}

TEST(LoopRuleTest, ExploreBreaksEachGreedyCycleWithARandomAction) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<Scenario> scenarios = Scenarios(l, 30, 3);
  const std::vector<Episode> off = RunFrozen(Frozen(""), l, scenarios);
  const std::vector<Episode> exp = RunFrozen(Frozen("explore"), l, scenarios);
  int closures = 0, changed = 0;
  for (size_t e = 0; e < scenarios.size(); ++e) {
    const std::vector<Transition>& a = off[e].records;
    const std::vector<Transition>& b = exp[e].records;
    // No target changes: terminal only on success, rewards as the domain's.
    for (size_t k = 0; k < b.size(); ++k) {
      EXPECT_EQ(b[k].terminal, exp[e].result.success && k + 1 == b.size());
      Factory f(l, scenarios[e]);
      FactoryState st = b[k].state;
      EXPECT_EQ(static_cast<float>(f.Step(st, b[k].action).reward),
                b[k].reward);
    }
    const std::vector<bool> naive = NaiveClosures(a, l.max_steps);
    size_t first = 0;
    while (first < a.size() && !naive[first]) ++first;
    if (first == a.size()) {
      // No greedy cycle: the rule never acts, the same episode.
      EXPECT_EQ(exp[e].result.loop_closures, 0);
      ASSERT_EQ(a.size(), b.size());
      continue;
    }
    // The same greedy episode up to its first closure; then a draw.
    EXPECT_GE(exp[e].result.loop_closures, 1) << "episode " << e;
    ASSERT_GT(b.size(), first);
    for (size_t k = 0; k <= first; ++k) {
      EXPECT_TRUE(a[k].state == b[k].state && a[k].action == b[k].action)
          << "episode " << e << " step " << k;
    }
    // The frozen greedy policy loops to max_steps after `first`; the draws
    // take this one somewhere else at least once.
    bool differs = b.size() != a.size();
    for (size_t k = first + 1; k < std::min(a.size(), b.size()); ++k) {
      differs = differs || a[k].action != b[k].action;
    }
    changed += differs;
    closures += exp[e].result.loop_closures;
  }
  EXPECT_GT(closures, 30);
  EXPECT_GT(changed, 5);
}

TEST(LoopRuleTest, ExploratoryActionsNeverCount) {
  // epsilon 1: every action is drawn, so no cycle is greedy and the rule
  // changes nothing (the same draws, the same replay).
  const FactoryLayout& l = DefaultLayout();
  const std::vector<Scenario> scenarios = Scenarios(l, 20, 4);
  for (const char* rule : {"mark", "cut", "explore"}) {
    const std::vector<Episode> off = RunFrozen(Frozen("", 1), l, scenarios);
    const std::vector<Episode> on = RunFrozen(Frozen(rule, 1), l, scenarios);
    for (size_t e = 0; e < scenarios.size(); ++e) {
      EXPECT_EQ(on[e].result.loop_closures, 0) << rule;
      EXPECT_EQ(on[e].result.score, off[e].result.score) << rule;
      ASSERT_EQ(on[e].records.size(), off[e].records.size()) << rule;
      for (size_t k = 0; k < on[e].records.size(); ++k) {
        EXPECT_EQ(on[e].records[k].terminal, off[e].records[k].terminal);
        EXPECT_EQ(on[e].records[k].reward, off[e].records[k].reward);
      }
    }
  }
}

// The fast preset's options with each rule, training for real: a restored
// learner continues byte-identically, the second core changes no byte
// (through UnitRunner, what learner workers run), and the rule changes the
// trajectory.
DqnConfig FastTiny(const std::string& rule) {
  DqnConfig c = TinyConfig();
  SetFastOptions(&c);
  c.set_learning_rate(1e-3f);
  c.set_priority_beta_actions(2000);
  if (!rule.empty()) c.set_loop_rule(rule);
  return c;
}

TEST(LoopRuleTest, RestoreAndSecondCoreAreBitIdentical) {
  const FactoryLayout& l = DefaultLayout();
  const std::vector<Scenario> scenarios = Scenarios(l, 40, 5);
  for (const char* rule : {"mark", "cut", "explore"}) {
    auto a = MustCreate(FastTiny(rule), l, 7);
    int closures = 0;
    for (int i = 0; i < 20; ++i)
      closures += a->TrainEpisode(scenarios[i]).loop_closures;
    LearnerState mid;
    a->SaveState(&mid);
    EXPECT_EQ(mid.config().loop_rule(), rule);
    LearnerState wire;
    ASSERT_TRUE(wire.ParseFromString(mid.SerializeAsString()));
    auto b = DqnLearner::FromState(wire);
    ASSERT_TRUE(b.ok()) << b.status();
    for (int i = 20; i < 40; ++i) {
      closures += a->TrainEpisode(scenarios[i]).loop_closures;
      (*b)->TrainEpisode(scenarios[i]);
    }
    EXPECT_GT(closures, 0) << rule;
    LearnerState sa, sb;
    a->SaveState(&sa);
    (*b)->SaveState(&sb);
    EXPECT_EQ(sa.SerializeAsString(), sb.SerializeAsString()) << rule;

    TrainUnit unit;
    *unit.mutable_learner() = mid;
    unit.set_new_model_version(1);
    for (int i = 20; i < 30; ++i) unit.add_scenarios(scenarios[i].Mask());
    auto run = [&](bool parallel) {
      UnitRunner runner;
      runner.set_parallel_training(parallel);
      auto r = runner.RunTrain(unit);
      EXPECT_TRUE(r.ok()) << r.status();
      return r->SerializeAsString();
    };
    EXPECT_EQ(run(true), run(false)) << rule;
  }
  auto run = [&](const std::string& rule) {
    auto learner = MustCreate(FastTiny(rule), l, 7);
    for (int i = 0; i < 20; ++i) learner->TrainEpisode(scenarios[i]);
    return learner->ExportModel().SerializeAsString();
  };
  const std::string off = run("");
  EXPECT_EQ(run("off"), off);
  EXPECT_NE(run("mark"), off);
  EXPECT_NE(run("cut"), off);
  EXPECT_NE(run("mark"), run("cut"));
}

}  // namespace
}  // namespace scoe
