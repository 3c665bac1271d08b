// Job descriptions: presets, resolution and validation
// (common/evolution/job_spec.h).
#include "common/evolution/job_spec.h"

#include <string>

#include "common/domain/layout.h"
#include "common/learner/dqn_config.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

JobSpec Spec(const std::string& text) {
  JobSpec s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  return s;
}

std::string ResolveError(const std::string& text) {
  auto r = ResolveJobSpec(Spec(text));
  EXPECT_FALSE(r.ok()) << "accepted: " << text;
  return r.ok() ? "" : std::string(r.status().message());
}

TEST(JobSpecTest, EveryPresetResolvesCompletely) {
  for (const std::string& name : JobPresetNames()) {
    SCOPED_TRACE(name);
    auto s = ResolveJobSpec(Spec("preset: '" + name + "'"));
    ASSERT_TRUE(s.ok()) << s.status();
    EXPECT_EQ(s->preset(), name);
    EXPECT_TRUE(s->has_mode() && s->has_seed() && s->has_episodes() &&
                s->has_eval_unit_size());
    EXPECT_TRUE(s->ga().has_mu() && s->ga().has_lambda() &&
                s->ga().has_generations() && s->ga().has_tournament() &&
                s->ga().has_mutation_rate() && s->ga().has_migration_rate() &&
                s->ga().has_distinct() && s->ga().has_fitness() &&
                s->ga().has_min_distance());
    EXPECT_TRUE(s->curriculum().has_replay_fraction() &&
                s->curriculum().has_population_share());
    EXPECT_EQ(s->layout().rows(), 7);
    EXPECT_EQ(s->layout().max_steps(), 150);
    // RobustIsTheSearchsBestConfiguration; certified:
    // tests/experiment/sweep_test.cc, CertifiedIsTheExperimentsBestArm.
    if (name == "robust" || name == "certified") continue;
    // The paper's co-evolution unless a field says otherwise.
    EXPECT_EQ(s->ga().fitness(), "score");
    EXPECT_EQ(s->ga().min_distance(), 0);
    EXPECT_TRUE(s->ga().distinct());
    EXPECT_EQ(s->curriculum().replay_fraction(), 1.0);
    EXPECT_EQ(s->curriculum().population_share(), 1.0);
    EXPECT_TRUE(s->eval().has_test_seed() && s->eval().has_test_count() &&
                s->eval().has_snapshot_every() &&
                s->eval().has_hardest_count());
    EXPECT_TRUE(s->dqn().has_learning_rate() && s->dqn().has_gamma() &&
                s->dqn().network().has_filters());
  }
}

// `robust` is exactly the configuration the search measured at 10,000
// episodes: the mode-scoe jobs of
// experiments/moonshot-fast10k/moonshot-fast10k.textproto, which are those
// of experiments/search/search-fast3k-variant.textproto at replay fraction
// 0.5 (the `quick` job with these fields) run to 10,000 episodes, but for
// the preset's name, which only picks the defaults.
TEST(JobSpecTest, RobustIsTheSearchsBestConfiguration) {
  {
    auto robust = ResolveJobSpec(Spec("preset: 'robust' seed: 3"));
    ASSERT_TRUE(robust.ok()) << robust.status();
    auto searched = ResolveJobSpec(
        Spec("preset: 'quick' episodes: 10000 eval { test_count: 1000 } "
             "mode: 'scoe' ga { fitness: 'regret' min_distance: 4 } "
             "curriculum { replay_fraction: 0.5 } seed: 3"));
    ASSERT_TRUE(searched.ok()) << searched.status();
    JobSpec a = *robust, b = *searched;
    EXPECT_EQ(a.preset(), "robust");
    a.clear_preset();
    b.clear_preset();
    EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString())
        << a.DebugString() << "\nvs\n"
        << b.DebugString();
  }
  auto robust = ResolveJobSpec(Spec("preset: 'robust'"));
  ASSERT_TRUE(robust.ok());
  EXPECT_EQ(robust->mode(), "scoe");
  EXPECT_EQ(robust->episodes(), 10000);
  EXPECT_EQ(robust->ga().fitness(), "regret");
  EXPECT_EQ(robust->ga().min_distance(), 4);
  EXPECT_DOUBLE_EQ(robust->curriculum().replay_fraction(), 0.5);
}

TEST(JobSpecTest, PresetValues) {
  auto paper = ResolveJobSpec(Spec("preset: 'paper'"));
  ASSERT_TRUE(paper.ok());
  EXPECT_FLOAT_EQ(paper->dqn().learning_rate(), 0.01f);
  EXPECT_EQ(paper->ga().mu(), 500);
  EXPECT_EQ(paper->ga().lambda(), 500);
  EXPECT_EQ(paper->ga().generations(), 500);
  EXPECT_EQ(paper->ga().tournament(), 250);
  EXPECT_DOUBLE_EQ(paper->ga().mutation_rate(), 0.01);
  EXPECT_DOUBLE_EQ(paper->ga().migration_rate(), 0.03);
  EXPECT_EQ(paper->episodes(), 10000);
  EXPECT_EQ(paper->eval().test_count(), 1000);
  EXPECT_EQ(paper->eval().snapshot_every(), 250);
  EXPECT_EQ(paper->mode(), "scoe");

  auto standard = ResolveJobSpec(JobSpec());  // no preset: standard
  ASSERT_TRUE(standard.ok());
  EXPECT_EQ(standard->preset(), "standard");
  EXPECT_FLOAT_EQ(standard->dqn().learning_rate(), 0.0005f);

  auto quick = ResolveJobSpec(Spec("preset: 'quick'"));
  ASSERT_TRUE(quick.ok());
  EXPECT_EQ(quick->episodes(), 1500);
  // The fast learner, the same for both modes.
  auto fast = DqnPreset("fast");
  ASSERT_TRUE(fast.ok());
  EXPECT_EQ(quick->dqn().SerializeAsString(), fast->SerializeAsString());
  auto quick_random = ResolveJobSpec(Spec("preset: 'quick' mode: 'random'"));
  ASSERT_TRUE(quick_random.ok());
  EXPECT_EQ(quick_random->dqn().SerializeAsString(),
            quick->dqn().SerializeAsString());
  EXPECT_EQ(quick->ga().mu(), 50);
  EXPECT_EQ(quick->ga().lambda(), 50);
  EXPECT_EQ(quick->eval().hardest_count(), 20);
}

TEST(JobSpecTest, OverridesWinOverPresets) {
  auto s = ResolveJobSpec(
      Spec("preset: 'paper' episodes: 77 mode: 'random' seed: 9 "
           "ga { mu: 300 generations: 3 tournament: 7 } "
           "dqn { learning_rate: 0.002 network { filters: 16 } } "
           "eval { snapshot_every: 11 test_count: 5 } layout { rows: 7 cols: 8 "
           "start { x: 1 y: 1 } workstations { type: 'A' cell { x: 0 y: 5 } } "
           "workstations { type: 'B' cell { x: 3 y: 0 } } "
           "items { start_workstation: 0 sequence: 'B' } max_steps: 40 }"));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->episodes(), 77);
  EXPECT_EQ(s->mode(), "random");
  EXPECT_EQ(s->seed(), 9u);
  EXPECT_EQ(s->ga().mu(), 300);
  EXPECT_EQ(s->ga().lambda(), 300);  // follows the overridden mu
  EXPECT_EQ(s->ga().generations(), 3);
  EXPECT_EQ(s->ga().tournament(), 7);
  EXPECT_FLOAT_EQ(s->dqn().learning_rate(), 0.002f);
  EXPECT_EQ(s->dqn().network().filters(), 16);
  EXPECT_EQ(s->dqn().network().dense_units(), 128);  // preset / default kept
  EXPECT_EQ(s->eval().snapshot_every(), 11);
  EXPECT_EQ(s->eval().test_count(), 5);
  EXPECT_EQ(s->eval().test_seed(), 12345u);
  EXPECT_EQ(s->layout().max_steps(), 40);
  EXPECT_EQ(s->layout().items_size(), 1);
}

TEST(JobSpecTest, SmallPopulationCapsTheDefaultTournament) {
  // The proto documents the tournament default as "250 (capped at mu)".
  auto s = ResolveJobSpec(Spec("ga { mu: 10 }"));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->ga().tournament(), 10);
  // An explicit tournament larger than mu is still an error.
  EXPECT_THAT(ResolveError("ga { mu: 10 tournament: 11 }"),
              HasSubstr("ga.tournament"));
}

TEST(JobSpecTest, TheNameHasALimit) {
  JobSpec spec;
  spec.set_preset("quick");
  spec.set_name(std::string(kMaxJobNameBytes, 'n'));
  EXPECT_TRUE(ResolveJobSpec(spec).ok());
  spec.set_name(std::string(kMaxJobNameBytes + 1, 'n'));
  auto s = ResolveJobSpec(spec);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.status().message()),
              HasSubstr("name: 1025 bytes (at most 1024)"));
}

TEST(JobSpecTest, FitnessCurriculumAndDistanceAccepted) {
  auto s = ResolveJobSpec(
      Spec("ga { fitness: 'failure' min_distance: 8 } "
           "curriculum { replay_fraction: 0 population_share: 0.01 }"));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->ga().fitness(), "failure");
  EXPECT_EQ(s->ga().min_distance(), 8);
  EXPECT_EQ(s->curriculum().replay_fraction(), 0.0);
  EXPECT_EQ(s->curriculum().population_share(), 0.01);
  // The distance range follows the layout's obstacle count: 2 obstacles, at
  // most 4 apart.
  const std::string two =
      "layout { rows: 7 cols: 8 start { x: 1 y: 1 } num_obstacles: 2 "
      "workstations { type: 'A' cell { x: 0 y: 5 } } "
      "workstations { type: 'B' cell { x: 3 y: 0 } } "
      "items { start_workstation: 0 sequence: 'B' } } ";
  EXPECT_TRUE(ResolveJobSpec(Spec(two + "ga { min_distance: 4 }")).ok());
  EXPECT_THAT(ResolveError(two + "ga { min_distance: 5 }"),
              HasSubstr("allowed 0 to 4: twice the layout's 2 obstacles"));
  // Plain truncation without a distance is fine.
  EXPECT_TRUE(ResolveJobSpec(Spec("ga { distinct: false }")).ok());
}

TEST(JobSpecTest, EveryValidatedFieldErrorsWithItsName) {
  const struct {
    const char* text;
    const char* field;
  } kCases[] = {
      {"preset: 'nope'", "unknown preset 'nope'"},
      {"mode: 'x'", "mode: 'x'"},
      {"episodes: 0", "episodes"},
      {"eval_unit_size: 0", "eval_unit_size"},
      {"ga { mu: 1 tournament: 1 }", "ga.mu"},
      {"ga { lambda: 0 }", "ga.lambda"},
      {"ga { generations: -1 }", "ga.generations"},
      {"ga { tournament: 0 }", "ga.tournament"},
      {"ga { tournament: 501 }", "ga.tournament"},
      {"ga { mutation_rate: 1.5 }", "ga.mutation_rate"},
      {"ga { migration_rate: -0.1 }", "ga.migration_rate"},
      {"ga { fitness: 'best' }",
       "ga.fitness: 'best' (allowed: score, regret, failure)"},
      {"ga { fitness: '' }",
       "ga.fitness: '' (allowed: score, regret, failure)"},
      {"ga { min_distance: -1 }",
       "ga.min_distance: -1 is out of range (allowed 0 to 8"},
      {"ga { min_distance: 9 }",
       "ga.min_distance: 9 is out of range (allowed 0 to 8"},
      {"ga { min_distance: 4 distinct: false }", "needs ga.distinct"},
      {"curriculum { replay_fraction: 1.5 }",
       "curriculum.replay_fraction: 1.5 is out of range (allowed 0 to 1)"},
      {"curriculum { replay_fraction: -0.1 }", "curriculum.replay_fraction"},
      {"curriculum { replay_fraction: nan }", "curriculum.replay_fraction"},
      {"curriculum { population_share: 0 }",
       "curriculum.population_share: 0 is out of range (allowed more than 0"},
      {"curriculum { population_share: 1.01 }", "curriculum.population_share"},
      {"curriculum { population_share: nan }", "curriculum.population_share"},
      {"eval { test_count: 0 }", "eval.test_count"},
      {"eval { snapshot_every: 0 }", "eval.snapshot_every"},
      {"eval { hardest_count: -1 }", "eval.hardest_count"},
      {"dqn { gamma: 2 }", "dqn.gamma"},
      {"dqn { learning_rate: 0 }", "dqn.learning_rate"},
      {"dqn { batch_size: 0 }", "dqn.batch_size"},
      {"dqn { replay_capacity: 0 }", "dqn.replay_capacity"},
      {"dqn { target_sync: 0 }", "dqn.target_sync"},
      {"dqn { train_every: 0 }", "dqn.train_every"},
      {"dqn { network { kernel: 4 } }", "dqn.network.kernel"},
      {"dqn { network { padding: 'full' } }", "dqn.network.padding"},
      {"dqn { network { filters: 0 } }", "dqn.network.filters"},
      {"layout { rows: 0 }", ""},
  };
  for (const auto& c : kCases) {
    SCOPED_TRACE(c.text);
    EXPECT_THAT(ResolveError(c.text), HasSubstr(c.field));
  }
  // The range is named too.
  EXPECT_THAT(ResolveError("ga { mu: 1 tournament: 1 }"),
              HasSubstr("allowed 2 to 100000"));
}

}  // namespace
}  // namespace scoe
