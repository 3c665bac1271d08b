// The sealed split (common/domain/split.h, eval.sealed_split): the hash is
// the published SplitMix64 output and splits the default space about in
// half, stably; a space of one half never draws, admits, edits or breeds the
// other half's scenarios; and no curriculum's training or scoring unit holds
// a sealed scenario, while the reporting phases still play them. A
// curriculum that queues one anyway fails its job.
#include "common/domain/split.h"

#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index_cache.h"
#include "common/eval/certify.h"
#include "common/evolution/coordinator.h"
#include "common/evolution/factory_levels.h"
#include "common/evolution/ga.h"
#include "common/evolution/job_spec.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/small_job.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

TEST(SplitTest, TheHashIsSplitMix64) {
  // SplitMix64's first two outputs from state 0 (Steele, Lea and Flood
  // 2014; the reference generator of Vigna's xoshiro seeding).
  EXPECT_EQ(SplitHash(0), 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(SplitHash(0x9E3779B97F4A7C15ULL), 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(HalfOf(0), Half::kSealed);
  EXPECT_EQ(HalfOf(0x9E3779B97F4A7C15ULL), Half::kTraining);
  EXPECT_EQ(HalfName(Half::kTraining), "training");
  EXPECT_EQ(HalfName(Half::kSealed), "sealed");
}

// The default layout's 229,765 scenarios: the training half's size is
// pinned (a changed hash or enumeration fails here) and is within a point
// of half.
constexpr int64_t kDefaultTrainingHalf = 114709;

TEST(SplitTest, TheDefaultSpaceSplitsAboutInHalfAndStably) {
  const FactoryLayout& layout = DefaultLayout();
  auto index = SharedScenarioIndex(layout);
  ASSERT_TRUE(index.ok()) << index.status();
  int64_t training = 0;
  for (uint64_t m : (*index)->masks()) training += HalfOf(m) == Half::kTraining;
  const int64_t all = (*index)->count();
  EXPECT_EQ(all, 229765);
  EXPECT_EQ(training, kDefaultTrainingHalf);
  EXPECT_GT(training, 0.49 * all);
  EXPECT_LT(training, 0.51 * all);
  EXPECT_EQ(ScenarioSpace(layout, Half::kTraining).CountValid(), training);
  EXPECT_EQ(ScenarioSpace(layout, Half::kSealed).CountValid(), all - training);
}

TEST(SplitTest, AHalfSpaceNeverDrawsAdmitsEditsOrBreedsTheOtherHalf) {
  const FactoryLayout& layout = DefaultLayout();
  JobSpec spec;
  spec.set_preset("robust");
  auto resolved = ResolveJobSpec(spec);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  const FactoryLevels levels(layout, resolved->ga(), Half::kTraining);
  const ScenarioSpace whole(layout);
  Rng rng = Rng::Derive(7, "split-test");
  std::vector<uint64_t> population;
  uint64_t sealed = 0;
  for (int i = 0; i < 2000; ++i) {
    const uint64_t m = levels.Sample(rng);
    ASSERT_EQ(HalfOf(m), Half::kTraining);
    ASSERT_TRUE(levels.IsValid(m));
    if (population.size() < 50) population.push_back(m);
    const uint64_t edited = levels.Mutate(m, 3, rng);
    ASSERT_EQ(HalfOf(edited), Half::kTraining);
    if (auto child = levels.Crossover(m, levels.Sample(rng), rng)) {
      ASSERT_EQ(HalfOf(*child), Half::kTraining);
    }
    const Scenario w = whole.Sample(rng);
    if (HalfOf(w.Mask()) == Half::kSealed) sealed = w.Mask();
  }
  // The whole space does draw sealed scenarios; the half refuses them.
  ASSERT_NE(sealed, 0u);
  EXPECT_TRUE(whole.IsValid(ScenarioFromMask(sealed)));
  EXPECT_FALSE(levels.IsValid(sealed));
  const absl::Status refused = levels.space().Check(ScenarioFromMask(sealed));
  EXPECT_THAT(refused.message(), HasSubstr("sealed half"));
  EXPECT_THAT(refused.message(), HasSubstr("eval.sealed_split"));
  // The GA's operators work on the half's space.
  const GeneticOps& ops = levels.ops();
  const std::vector<int> fitness(population.size(), 1);
  for (int g = 0; g < 20; ++g) {
    for (uint64_t c : ops.Breed(population, fitness, rng)) {
      ASSERT_EQ(HalfOf(c), Half::kTraining);
    }
    for (uint64_t c : ops.Migrants(rng)) ASSERT_EQ(HalfOf(c), Half::kTraining);
  }
}

TEST(SplitTest, AHalfsLevelsAreNumberedWithinIt) {
  const FactoryLayout& layout = DefaultLayout();
  JobSpec spec;
  auto resolved = ResolveJobSpec(spec);
  ASSERT_TRUE(resolved.ok()) << resolved.status();
  const FactoryLevels levels(layout, resolved->ga(), Half::kTraining);
  auto all = levels.Enumerate();
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_EQ(static_cast<int64_t>(all->size()), kDefaultTrainingHalf);
  EXPECT_EQ(*levels.Count(), kDefaultTrainingHalf);
  for (size_t i = 0; i < all->size(); i += 997) {
    ASSERT_EQ(HalfOf((*all)[i]), Half::kTraining);
    EXPECT_EQ(*levels.Id((*all)[i]), static_cast<int64_t>(i));
  }
  const FactoryLevels sealed(layout, resolved->ga(), Half::kSealed);
  auto other = sealed.Enumerate();
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(static_cast<int64_t>(all->size() + other->size()), 229765);
  const absl::StatusOr<int64_t> id = levels.Id(other->front());
  EXPECT_EQ(id.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(id.status().message(), HasSubstr("training half"));
}

TEST(SplitTest, TheCertifyReportCountsBothHalves) {
  const FactoryLayout& layout = DefaultLayout();
  auto index = SharedScenarioIndex(layout);
  ASSERT_TRUE(index.ok());
  const std::vector<uint64_t> masks((*index)->masks().begin(),
                                    (*index)->masks().begin() + 1000);
  std::vector<EpisodeOutcome> outcomes(masks.size());
  int sealed_failed = 0, sealed = 0;
  for (size_t i = 0; i < masks.size(); ++i) {
    outcomes[i].success = i % 3 != 0;
    outcomes[i].score = outcomes[i].success ? 100 : -100;
    if (HalfOf(masks[i]) == Half::kSealed) {
      ++sealed;
      sealed_failed += !outcomes[i].success;
    }
  }
  const std::vector<int> optima(masks.size(), 200);
  const CertifyReport r = BuildReport(layout, masks, optima, outcomes, 0);
  const SplitReport& s = r.split();
  EXPECT_EQ(s.training().scenarios() + s.sealed().scenarios(), 1000);
  EXPECT_EQ(s.sealed().scenarios(), sealed);
  EXPECT_EQ(s.sealed().failed(), sealed_failed);
  EXPECT_EQ(s.training().failed() + s.sealed().failed(), r.failed());
  EXPECT_DOUBLE_EQ(s.sealed().success_rate(),
                   1.0 - static_cast<double>(sealed_failed) / sealed);
  EXPECT_THAT(FormatReport(r), HasSubstr("sealed half"));
}

// Each curriculum on the small layout with the sealed split, certified and
// audited every snapshot: every unit of a training or curriculum phase holds
// training-half scenarios only; the reporting phases play sealed ones.
TEST(SplitTest, NoCurriculumTrainsOrScoresOnASealedScenario) {
  const std::string observe =
      "eval { sealed_split: true certify_every: 4 audit_every: 4 "
      "audit_sample: 20 } ";
  const std::vector<std::pair<std::string, std::string>> jobs = {
      {"scoe", ""},
      {"random", ""},
      {"scoe",
       "curriculum { kind: 'plr' score: 'regret' buffer_size: 6 "
       "chunk_episodes: 2 }"},
      {"scoe",
       "curriculum { kind: 'accel' score: 'regret' buffer_size: 6 "
       "chunk_episodes: 2 }"},
      {"scoe",
       "curriculum { kind: 'sfl' sfl_samples: 10 sfl_keep: 4 "
       "sfl_refresh_every: 4 chunk_episodes: 2 rollouts: 2 }"},
      {"scoe",
       "curriculum { kind: 'counterexample' cex_pass_every: 8 "
       "cex_fresh: 5 cex_near: 3 chunk_episodes: 2 }"},
  };
  for (const auto& [mode, extra] : jobs) {
    SCOPED_TRACE(absl::StrCat(mode, " ", extra));
    auto c = testing::MustCreateCoordinator(
        SmallJob(mode, absl::StrCat(observe, extra)));
    ASSERT_NE(c, nullptr);
    int learning = 0, reporting_sealed = 0;
    UnitRunner runner;
    while (!c->done()) {
      const std::vector<WorkUnit> units = c->TakeUnits();
      ASSERT_FALSE(units.empty()) << c->status();
      const Coordinator::Phase p = c->phase();
      const bool reports = p == Coordinator::Phase::kSnapshot ||
                           p == Coordinator::Phase::kCertify ||
                           p == Coordinator::Phase::kAudit ||
                           p == Coordinator::Phase::kFinal;
      for (const WorkUnit& u : units) {
        const auto& levels =
            u.has_train() ? u.train().scenarios() : u.eval().scenarios();
        for (uint64_t m : levels) {
          if (reports) {
            reporting_sealed += HalfOf(m) == Half::kSealed;
            continue;
          }
          ++learning;
          ASSERT_EQ(HalfOf(m), Half::kTraining)
              << Coordinator::PhaseName(p) << " queued a sealed scenario";
        }
      }
      const Model model = c->model();
      for (const WorkUnit& u : units) {
        ASSERT_TRUE(c->Complete(testing::MustRun(runner, u, model)).ok());
      }
    }
    EXPECT_TRUE(c->status().ok()) << c->status();
    EXPECT_GE(learning, 12);
    EXPECT_GT(reporting_sealed, 0);
    // The job's levels are the training half's.
    for (uint64_t m : c->population()) EXPECT_EQ(HalfOf(m), Half::kTraining);
    for (const ScoredScenario& h : c->hardest())
      EXPECT_EQ(HalfOf(h.scenario()), Half::kTraining);
    ASSERT_FALSE(c->curve().empty());
    EXPECT_TRUE(c->curve().back().has_sealed_success_rate());
  }
}

// A curriculum that queues a sealed scenario (here a restored PLR chunk
// whose levels were tampered with) fails its job: the Coordinator checks
// the units, not the curriculum.
TEST(SplitTest, AJobWhoseCurriculumQueuesASealedScenarioFails) {
  const JobSpec spec = SmallJob(
      "scoe",
      "eval { sealed_split: true } curriculum { kind: 'plr' score: 'regret' "
      "buffer_size: 6 chunk_episodes: 2 }");
  auto c = testing::MustCreateCoordinator(spec);
  ASSERT_NE(c, nullptr);
  UnitRunner runner;
  while (!c->done() && c->phase() != Coordinator::Phase::kTrain) {
    const std::vector<WorkUnit> units = c->TakeUnits();
    ASSERT_FALSE(units.empty()) << c->status();
    const Model model = c->model();
    for (const WorkUnit& u : units) {
      ASSERT_TRUE(c->Complete(testing::MustRun(runner, u, model)).ok());
    }
  }
  ASSERT_EQ(c->phase(), Coordinator::Phase::kTrain);
  JobCheckpoint cp;
  c->Save(&cp);
  ASSERT_GT(cp.curriculum_state().next_train_size(), 0);
  const ScenarioSpace whole(c->layout());
  uint64_t sealed = 0;
  for (uint64_t m : whole.EnumerateMasks()) {
    if (HalfOf(m) == Half::kSealed) {
      sealed = m;
      break;
    }
  }
  ASSERT_NE(sealed, 0u);
  cp.mutable_curriculum_state()->set_next_train(0, sealed);
  auto restored = Coordinator::Restore(cp);
  const absl::Status s =
      restored.ok() ? (*restored)->status() : restored.status();
  EXPECT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("sealed-half scenario"));
  EXPECT_THAT(s.message(), HasSubstr("plr"));
  if (restored.ok()) EXPECT_TRUE((*restored)->TakeUnits().empty());
}

}  // namespace
}  // namespace scoe
