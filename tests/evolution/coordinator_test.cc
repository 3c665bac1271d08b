// The co-evolution coordinator (common/evolution/coordinator.h) driven by hand
// with a UnitRunner (and, for the curricula, by RunJob): the order of phases,
// the snapshot cadence, the fitness cache, result checking, checkpoints and
// determinism. Tiny networks and jobs throughout.
#include "common/evolution/coordinator.h"

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/domain/scenario_index.h"
#include "common/domain/solver.h"
#include "common/evolution/job_spec.h"
#include "common/evolution/suite.h"
#include "common/runner/local_runner.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/coordinator_driving.h"
#include "tests/testing/golden_hash.h"

namespace scoe {
namespace {

using ::scoe::testing::MustCreateCoordinator;
using ::scoe::testing::MustRun;
using ::testing::ElementsAre;
using ::testing::ElementsAreArray;
using ::testing::HasSubstr;

// mu 4, G 2, a snapshot every 4 of 12 episodes, on the default layout with a
// tiny network. Two migrants per generation (fresh random scenarios) make
// sure that every generation has something to evaluate.
JobSpec Tiny(const std::string& mode = "scoe", const std::string& extra = "") {
  JobSpec s;
  const std::string text = absl::StrCat(
      "mode: '", mode,
      "' seed: 3 episodes: 12 eval_unit_size: 500 "
      "ga { mu: 4 generations: 2 tournament: 2 migration_rate: 0.5 } "
      "eval { snapshot_every: 4 test_count: 20 hardest_count: 3 } "
      "dqn { network { conv_layers: 2 filters: 8 dense_units: 16 } "
      "replay_capacity: 2000 warmup: 100 batch_size: 8 target_sync: 50 } ");
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  JobSpec more;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(extra, &more))
      << extra;
  s.MergeFrom(more);
  return s;
}

// Drives `c` to the end, recording one event per batch of units: the phase
// and the sizes of its units ("train 4", "generation 6+6"), checking on the way
// that no scenario is evaluated twice for one model version.
struct Trace {
  std::vector<std::string> events;
  std::set<std::pair<int64_t, uint64_t>> evaluated;  // (model version, mask)
  std::vector<int64_t> eval_versions;                // one per eval batch
  int duplicate_evaluations = 0;
};

// Sees every unit when it is handed out.
using UnitObserver = std::function<void(const Coordinator&, const WorkUnit&)>;

void Drive(Coordinator& c, Trace* trace, int max_batches = 1 << 30,
           const UnitObserver& observe = nullptr) {
  UnitRunner runner;
  for (int batch = 0; batch < max_batches && !c.done(); ++batch) {
    std::vector<WorkUnit> units = c.TakeUnits();
    ASSERT_FALSE(units.empty()) << "no work but not done";
    if (observe) {
      for (const WorkUnit& u : units) observe(c, u);
    }
    std::string event = Coordinator::PhaseName(c.phase());
    std::vector<std::string> sizes;
    for (const WorkUnit& u : units) {
      if (u.has_train()) {
        sizes.push_back(absl::StrCat(u.train().scenarios_size()));
        EXPECT_EQ(u.train().new_model_version(), c.model_version() + 1);
      } else {
        sizes.push_back(absl::StrCat(u.eval().scenarios_size()));
        EXPECT_EQ(u.eval().model_version(), c.model_version());
        for (uint64_t m : u.eval().scenarios()) {
          if (!trace->evaluated.insert({u.eval().model_version(), m}).second) {
            ++trace->duplicate_evaluations;
          }
        }
      }
    }
    if (!units[0].has_train())
      trace->eval_versions.push_back(c.model_version());
    trace->events.push_back(
        absl::StrCat(event, " ", absl::StrJoin(sizes, "+")));
    const Model model = c.model();
    for (const WorkUnit& u : units) {
      ASSERT_TRUE(c.Complete(MustRun(runner, u, model)).ok());
    }
  }
}

std::vector<std::string> Phases(const Trace& t) {
  std::vector<std::string> out;
  for (const std::string& e : t.events) {
    const std::vector<std::string> words = absl::StrSplit(e, ' ');
    out.push_back(words[0] == "train" ? e : words[0]);
  }
  return out;
}

std::vector<int64_t> CurveEpisodes(const Coordinator& c) {
  std::vector<int64_t> out;
  for (const CurvePoint& p : c.curve()) out.push_back(p.episodes());
  return out;
}

// Everything of a finished job that must not depend on how it was run
// (wall-clock times aside).
std::string Outcome(const Coordinator& c) {
  std::string out;
  for (const CurvePoint& p : c.curve()) {
    absl::StrAppend(&out, p.episodes(), " ", p.mean_score(), " ",
                    p.success_rate(), " ", p.mean_gap(), " ", p.model_version(),
                    "\n");
  }
  for (const ScoredScenario& h : c.hardest()) {
    absl::StrAppend(&out, "hard ", h.scenario(), " ", h.fitness(), " ",
                    h.success(), "\n");
  }
  for (const EpisodeSummary& e : c.train_episodes()) {
    absl::StrAppend(&out, "ep ", e.score(), " ", e.steps(), "\n");
  }
  absl::StrAppend(&out, c.model().SerializeAsString());
  absl::StrAppend(&out, c.learner().SerializeAsString());
  return out;
}

std::string RoundsText(const Coordinator& c) {
  std::string out;
  for (const CurvePoint& p : c.curve())
    absl::StrAppend(&out, "curve ", p.distinct(), " ", p.mean_distance(), "\n");
  for (const RoundPoint& r : c.rounds()) {
    absl::StrAppend(&out, r.round(), " ", r.first_episode(), " ", r.episodes(),
                    " ", r.replayed(), " ", r.distinct(), " ",
                    r.mean_distance(), "\n");
  }
  return out;
}

uint64_t OutcomeHash(const JobSpec& spec) {
  auto c = MustCreateCoordinator(spec);
  Trace t;
  Drive(*c, &t);
  EXPECT_TRUE(c->done());
  const uint64_t h = GoldenHash(Outcome(*c));
  std::printf("[ info ] outcome hash 0x%016llx\n",
              static_cast<unsigned long long>(h));
  return h;
}

// Golden: the tiny jobs' outcomes (curve scores, hardest scenarios, training
// returns, model and learner bytes) as they were before fitness functions,
// curricula and survivor distance existed. The defaults (fitness score,
// replay fraction 1, population share 1, no minimum distance) must keep them.
TEST(CoordinatorGoldenTest, DefaultJobsUnchanged) {
  EXPECT_EQ(OutcomeHash(Tiny("scoe")), 0xabefdb569a557051ull);
  EXPECT_EQ(OutcomeHash(Tiny("random")), 0x50c6fa81cae7e91bull);
  EXPECT_EQ(OutcomeHash(Tiny("scoe", "ga { distinct: false }")),
            0xfce7812c13c5dd82ull);
  EXPECT_EQ(
      OutcomeHash(Tiny("scoe", "episodes: 10 eval { snapshot_every: 3 }")),
      0x04d115d5d9456b74ull);
}

// The fields that select the paper's behaviour, spelled out, give the
// golden bytes too.
TEST(CoordinatorGoldenTest, ExplicitDefaultsUnchanged) {
  EXPECT_EQ(OutcomeHash(Tiny("scoe",
                             "ga { fitness: 'score' min_distance: 0 } "
                             "curriculum { replay_fraction: 1 "
                             "population_share: 1 }")),
            0xabefdb569a557051ull);
  // min_distance 1 is distinct selection.
  EXPECT_EQ(OutcomeHash(Tiny("scoe", "ga { min_distance: 1 }")),
            0xabefdb569a557051ull);
  // Certify during training is off at 0.
  EXPECT_EQ(OutcomeHash(Tiny("scoe", "eval { certify_every: 0 }")),
            0xabefdb569a557051ull);
}

TEST(CoordinatorTest, ScoePhaseOrder) {
  auto c = MustCreateCoordinator(Tiny("scoe"));
  Trace t;
  Drive(*c, &t);
  ASSERT_TRUE(c->done());
  EXPECT_THAT(
      Phases(t),
      ElementsAre("snapshot", "train 4", "snapshot", "reevaluate", "generation",
                  "generation", "train 4", "snapshot", "reevaluate",
                  "generation", "generation", "train 4", "snapshot", "final"));
  EXPECT_THAT(CurveEpisodes(*c), ElementsAre(0, 4, 8, 12));
  EXPECT_EQ(c->episodes(), 12);
  EXPECT_EQ(c->model_version(), 3);
  EXPECT_EQ(c->time().generations(), 4);
  EXPECT_EQ(c->train_episodes().size(), 12u);
  EXPECT_EQ(c->hardest().size(), 3u);
  EXPECT_EQ(t.duplicate_evaluations, 0);
  // The test set in full at each snapshot (20 distinct scenarios, or fewer if
  // the draw repeated one).
  EXPECT_THAT(t.events[0], HasSubstr("snapshot "));
  // The hardest list is sorted by fitness, distinct.
  for (size_t i = 1; i < c->hardest().size(); ++i) {
    EXPECT_LE(c->hardest()[i - 1].fitness(), c->hardest()[i].fitness());
    EXPECT_NE(c->hardest()[i - 1].scenario(), c->hardest()[i].scenario());
  }
}

TEST(CoordinatorTest, RandomPhaseOrder) {
  auto c = MustCreateCoordinator(Tiny("random"));
  Trace t;
  Drive(*c, &t);
  ASSERT_TRUE(c->done());
  // The final phase has nothing to evaluate in random mode.
  EXPECT_THAT(Phases(t),
              ElementsAre("snapshot", "train 4", "snapshot", "train 4",
                          "snapshot", "train 4", "snapshot"));
  EXPECT_THAT(CurveEpisodes(*c), ElementsAre(0, 4, 8, 12));
  EXPECT_EQ(c->time().generations(), 0);
  EXPECT_TRUE(c->hardest().empty());
}

TEST(CoordinatorTest, SnapshotCadenceWhenRoundsAndSnapshotsDisagree) {
  // mu 4, a snapshot every 3 of 10 episodes: training chunks stop at both
  // snapshot points and round ends.
  auto c = MustCreateCoordinator(
      Tiny("scoe", "episodes: 10 eval { snapshot_every: 3 }"));
  Trace t;
  Drive(*c, &t);
  EXPECT_THAT(
      Phases(t),
      ElementsAre("snapshot", "train 3", "snapshot", "train 1", "reevaluate",
                  "generation", "generation", "train 2", "snapshot", "train 2",
                  "reevaluate", "generation", "generation", "train 1",
                  "snapshot", "train 1", "snapshot", "final"));
  EXPECT_THAT(CurveEpisodes(*c), ElementsAre(0, 3, 6, 9, 10));

  auto r = MustCreateCoordinator(
      Tiny("random", "episodes: 10 eval { snapshot_every: 3 }"));
  Trace tr;
  Drive(*r, &tr);
  EXPECT_THAT(Phases(tr), ElementsAre("snapshot", "train 3", "snapshot",
                                      "train 3", "snapshot", "train 3",
                                      "snapshot", "train 1", "snapshot"));
  EXPECT_THAT(CurveEpisodes(*r), ElementsAre(0, 3, 6, 9, 10));
}

TEST(CoordinatorTest, CachedCandidatesEmitNoUnits) {
  // A 3x4 layout with one obstacle has only a handful of valid scenarios; a
  // test set of 100 draws holds them all. Without migration or mutation
  // every candidate is a copy of a member, so once the snapshot has run,
  // re-evaluation and generations at that model version find everything
  // cached and emit nothing: one evaluation batch per model version.
  JobSpec spec =
      Tiny("scoe",
           "ga { migration_rate: 0 mutation_rate: 0 } eval { test_count: 100 } "
           "layout { rows: 3 cols: 4 start { x: 1 y: 0 } num_obstacles: 1 "
           "max_steps: 30 workstations { type: 'A' cell { x: 0 y: 0 } } "
           "workstations { type: 'B' cell { x: 2 y: 3 } } "
           "items { start_workstation: 0 sequence: 'B' } } "
           "dqn { network { conv_layers: 1 padding: 'same' } }");
  auto c = MustCreateCoordinator(spec);
  std::set<uint64_t> distinct(c->test_set().begin(), c->test_set().end());
  ScenarioSpace space(c->layout());
  ASSERT_EQ(static_cast<int64_t>(distinct.size()), space.CountValid());
  Trace t;
  Drive(*c, &t);
  ASSERT_TRUE(c->done());
  EXPECT_THAT(Phases(t),
              ElementsAre("snapshot", "train 4", "snapshot", "train 4",
                          "snapshot", "train 4", "snapshot"));
  EXPECT_THAT(t.eval_versions, ElementsAre(0, 1, 2, 3));
  EXPECT_EQ(t.duplicate_evaluations, 0);
  // Each snapshot's unit held each distinct scenario once.
  EXPECT_EQ(t.events[0], absl::StrCat("snapshot ", distinct.size()));
  EXPECT_EQ(c->time().evaluations(), 4 * static_cast<int64_t>(distinct.size()));
  EXPECT_GT(c->time().cache_hits(),
            4 * (100 - static_cast<int64_t>(distinct.size())));
  EXPECT_EQ(c->time().generations(), 4);  // the generations did run
  EXPECT_FALSE(c->hardest().empty());
}

// The server's way: a training unit is issued without its learner state,
// which is the job's own object beside it (shared, not copied), and an
// accepted result's state is moved into the job (the result is left without
// one); the job ends as when every unit carries a copy.
TEST(CoordinatorTest, TrainingUnitsShareTheLearnerAndResultsAreMovedIn) {
  auto c = Coordinator::Create(Tiny());
  ASSERT_TRUE(c.ok()) << c.status();
  UnitRunner runner;
  int trained = 0;
  while (!(*c)->done()) {
    std::vector<SharedUnit> units = (*c)->TakeSharedUnits();
    ASSERT_FALSE(units.empty()) << (*c)->status();
    const Model model = (*c)->model();
    for (SharedUnit& u : units) {
      if (!u.unit.has_train()) {
        EXPECT_EQ(u.learner, nullptr);
        ASSERT_TRUE((*c)->Complete(MustRun(runner, u.unit, model)).ok());
        continue;
      }
      EXPECT_FALSE(u.unit.train().has_learner());
      ASSERT_NE(u.learner, nullptr);
      EXPECT_EQ(u.learner.get(), (*c)->shared_learner().get());
      WorkUnit full = u.unit;
      *full.mutable_train()->mutable_learner() = *u.learner;
      UnitResult r = MustRun(runner, full, model);
      const int64_t episodes = r.train().learner().episodes();
      const float* trained_weights = r.train().learner().online().data();
      ASSERT_TRUE((*c)->Complete(std::move(r)).ok());
      // Moved, not copied: the job holds the very weights of the result.
      EXPECT_EQ((*c)->learner().online().data(), trained_weights);
      EXPECT_EQ((*c)->learner().episodes(), episodes);
      EXPECT_EQ(r.train().learner().online_size(), 0);  // NOLINT: moved from
      EXPECT_NE(u.learner.get(), (*c)->shared_learner().get());
      ++trained;
    }
  }
  EXPECT_GT(trained, 0);
  auto reference = Coordinator::Create(Tiny());
  ASSERT_TRUE(reference.ok()) << reference.status();
  Trace t;
  Drive(**reference, &t);
  EXPECT_EQ(Outcome(**c), Outcome(**reference));
}

TEST(CoordinatorTest, CompleteRejectsBadResultsAndChangesNothing) {
  auto c = MustCreateCoordinator(Tiny("scoe", "eval_unit_size: 8"));
  std::vector<WorkUnit> units = c->TakeUnits();
  ASSERT_GE(units.size(), 2u);
  ASSERT_TRUE(units[0].has_eval());
  UnitRunner runner;
  const UnitResult good = MustRun(runner, units[0], c->model());
  auto state = [&] {
    JobCheckpoint cp;
    c->Save(&cp);
    return absl::StrCat(cp.SerializeAsString(), " ", c->outstanding(), " ",
                        static_cast<int>(c->phase()));
  };
  const std::string before = state();
  auto reject = [&](const UnitResult& r, absl::StatusCode code,
                    const std::string& text) {
    const absl::Status s = c->Complete(r);
    EXPECT_EQ(s.code(), code) << s;
    EXPECT_THAT(std::string(s.message()), HasSubstr(text));
    EXPECT_EQ(state(), before);
  };
  UnitResult r = good;
  r.set_unit_id(12345);
  reject(r, absl::StatusCode::kNotFound, "not outstanding");
  r = good;
  r.clear_eval();
  r.mutable_train();
  reject(r, absl::StatusCode::kInvalidArgument, "evaluation unit");
  r = good;
  r.mutable_eval()->mutable_outcomes()->RemoveLast();
  reject(r, absl::StatusCode::kInvalidArgument, "outcomes for");
  r = good;
  r.mutable_eval()->mutable_outcomes(0)->set_steps(0);
  reject(r, absl::StatusCode::kInvalidArgument, "impossible");
  r = good;
  r.mutable_eval()->mutable_outcomes(1)->set_score(1000000);
  reject(r, absl::StatusCode::kInvalidArgument, "impossible");
  r = good;
  r.mutable_eval()->mutable_outcomes(1)->set_success(false);
  r.mutable_eval()->mutable_outcomes(1)->set_steps(3);
  reject(r, absl::StatusCode::kInvalidArgument, "impossible");

  ASSERT_TRUE(c->Complete(good).ok());
  const std::string after = state();
  EXPECT_NE(after, before);
  const absl::Status dup = c->Complete(good);
  EXPECT_EQ(dup.code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(state(), after);

  // Finish the snapshot; then a training unit and a bad train result.
  for (size_t i = 1; i < units.size(); ++i) {
    ASSERT_TRUE(c->Complete(MustRun(runner, units[i], c->model())).ok());
  }
  ASSERT_EQ(c->phase(), Coordinator::Phase::kTrain);
  units = c->TakeUnits();
  ASSERT_EQ(units.size(), 1u);
  const UnitResult train = MustRun(runner, units[0], c->model());
  const std::string in_train = state();
  UnitResult bad = train;
  bad.mutable_train()->mutable_episodes()->RemoveLast();
  const absl::Status s1 = c->Complete(bad);
  EXPECT_THAT(std::string(s1.message()), HasSubstr("does not match the unit"));
  bad = train;
  bad.mutable_train()->mutable_learner()->mutable_online()->RemoveLast();
  EXPECT_FALSE(c->Complete(bad).ok());
  bad = train;
  bad.clear_train();
  bad.mutable_eval();
  EXPECT_THAT(std::string(c->Complete(bad).message()),
              HasSubstr("training unit"));
  EXPECT_EQ(state(), in_train);
  EXPECT_TRUE(c->Complete(train).ok());
  EXPECT_EQ(c->episodes(), 4);
}

// The work counters of the job's TimeBreakdown (all but the wall seconds).
std::string WorkCounters(const Coordinator& c) {
  const TimeBreakdown& t = c.time();
  return absl::StrCat(t.evaluations(), " evaluations, ", t.cache_hits(),
                      " cache hits, ", t.loop_cuts(), " loop cuts, ",
                      t.generations(), " generations, ", t.audit_evaluations(),
                      " audit evaluations");
}

// A restore also counts the same work: the fitness cache of the phase's start
// is in the checkpoint, so nothing already evaluated is evaluated again.
void ExpectRestoresLikeAnUninterruptedRun(const JobSpec& spec) {
  auto ref = MustCreateCoordinator(spec);
  Trace rt;
  Drive(*ref, &rt);
  const std::string expected = Outcome(*ref);
  const int batches = static_cast<int>(rt.events.size());
  ASSERT_GT(batches, 10);
  for (int stop : {0, 1, 3, 4, 6, batches - 2, batches - 1}) {
    for (int completed_before_save : {0, 1}) {
      SCOPED_TRACE(absl::StrCat("stop at batch ", stop, ", ",
                                completed_before_save, " unit completed"));
      auto c = MustCreateCoordinator(spec);
      Trace t;
      Drive(*c, &t, stop);
      ASSERT_FALSE(c->done());
      // Mid-phase: units handed out, maybe some completed, then a crash.
      std::vector<WorkUnit> units = c->TakeUnits();
      ASSERT_FALSE(units.empty());
      UnitRunner runner;
      if (completed_before_save && units.size() > 1) {
        ASSERT_TRUE(c->Complete(MustRun(runner, units[0], c->model())).ok());
      }
      JobCheckpoint cp;
      c->Save(&cp);
      c.reset();
      JobCheckpoint wire;
      ASSERT_TRUE(wire.ParseFromString(cp.SerializeAsString()));
      auto restored = Coordinator::Restore(wire);
      ASSERT_TRUE(restored.ok()) << restored.status();
      Drive(**restored, &t);
      ASSERT_TRUE((*restored)->done());
      EXPECT_EQ(Outcome(**restored), expected);
      EXPECT_EQ(RoundsText(**restored), RoundsText(*ref));
      EXPECT_EQ(WorkCounters(**restored), WorkCounters(*ref));
    }
  }
}

// Mid-round, after generations under one model version: the checkpoint holds
// that version's cache; one without it (as written before the cache was
// kept) still finishes with the same results, evaluating those again.
TEST(CoordinatorTest, CheckpointKeepsTheFitnessCache) {
  const JobSpec spec = Tiny("scoe", "eval_unit_size: 6");
  auto ref = MustCreateCoordinator(spec);
  Trace rt, t;
  Drive(*ref, &rt);
  auto c = MustCreateCoordinator(spec);
  while (!c->done() && c->phase() != Coordinator::Phase::kGeneration) {
    Drive(*c, &t, 1);
  }
  Drive(*c, &t, 1);
  ASSERT_FALSE(c->done());
  JobCheckpoint cp;
  c->Save(&cp);
  ASSERT_TRUE(cp.has_cache_version());
  EXPECT_EQ(cp.cache_version(), c->model_version());
  EXPECT_GE(cp.cache_size(), spec.ga().mu());
  std::set<uint64_t> distinct;
  for (const CachedOutcome& o : cp.cache()) distinct.insert(o.scenario());
  EXPECT_EQ(distinct.size(), static_cast<size_t>(cp.cache_size()));

  auto kept = Coordinator::Restore(cp);
  ASSERT_TRUE(kept.ok()) << kept.status();
  Drive(**kept, &t);
  EXPECT_EQ(Outcome(**kept), Outcome(*ref));
  EXPECT_EQ(WorkCounters(**kept), WorkCounters(*ref));

  JobCheckpoint old = cp;
  old.clear_cache_version();
  old.clear_cache();
  auto redone = Coordinator::Restore(old);
  ASSERT_TRUE(redone.ok()) << redone.status();
  Trace t2;
  Drive(**redone, &t2);
  EXPECT_EQ(Outcome(**redone), Outcome(*ref));
  EXPECT_GT((*redone)->time().evaluations(), ref->time().evaluations());

  JobCheckpoint twice = cp;
  *twice.add_cache() = cp.cache(0);
  EXPECT_THAT(std::string(Coordinator::Restore(twice).status().message()),
              HasSubstr("appears twice"));
}

TEST(CoordinatorTest, RestoreMidPhaseFinishesLikeAnUninterruptedRun) {
  ExpectRestoresLikeAnUninterruptedRun(Tiny("scoe", "eval_unit_size: 6"));
}

// The regret fitness (its optima are not checkpointed, only recomputed), a
// mixed curriculum with half-population rounds (the coin stream and the replay
// position are), and clearing.
TEST(CoordinatorTest, RestoreWithFitnessCurriculumAndClearing) {
  ExpectRestoresLikeAnUninterruptedRun(
      Tiny("scoe",
           "eval_unit_size: 6 ga { fitness: 'regret' min_distance: 4 } "
           "curriculum { replay_fraction: 0.5 population_share: 0.5 }"));
}

// What the server's result log relies on (server/result_log.h): a job's
// checkpoint at a phase boundary, restored, then fed the results accepted
// after it in the order they were accepted (each batch here completed in
// reverse order of its units, as a fleet may hand them in), ends with the
// bytes of the uninterrupted run, whatever phase the log runs into.
TEST(CoordinatorTest, RestoreThenReplayOfTheLoggedResultsEndsLikeTheRun) {
  const JobSpec spec = Tiny("scoe", "eval_unit_size: 6");
  auto ref = MustCreateCoordinator(spec);
  Trace rt;
  Drive(*ref, &rt);
  const std::string expected = Outcome(*ref);
  // The arrival order: every batch's results, last unit first. The
  // checkpoints: the one taken before each batch (a phase boundary).
  auto run = MustCreateCoordinator(spec);
  UnitRunner runner;
  std::vector<UnitResult> log;
  std::vector<std::pair<JobCheckpoint, size_t>> checkpoints;
  while (!run->done()) {
    JobCheckpoint cp;
    run->Save(&cp);
    checkpoints.emplace_back(std::move(cp), log.size());
    std::vector<WorkUnit> units = run->TakeUnits();
    ASSERT_FALSE(units.empty());
    const Model model = run->model();
    for (auto u = units.rbegin(); u != units.rend(); ++u) {
      log.push_back(MustRun(runner, *u, model));
      ASSERT_TRUE(run->Complete(log.back()).ok());
    }
  }
  EXPECT_EQ(Outcome(*run), expected);
  ASSERT_GT(checkpoints.size(), 10u);
  for (size_t k : {size_t{0}, size_t{1}, size_t{3}, checkpoints.size() / 2,
                   checkpoints.size() - 1}) {
    // Replays from checkpoint k to the end of the log, or through the next
    // few batches and then runs the rest.
    for (size_t extra : {size_t{1}, size_t{3}, log.size()}) {
      const auto& [cp, first] = checkpoints[k];
      const size_t last = std::min(log.size(), first + extra * 3);
      SCOPED_TRACE(absl::StrCat("checkpoint ", k, ", log ", first, "..", last));
      JobCheckpoint wire;
      ASSERT_TRUE(wire.ParseFromString(cp.SerializeAsString()));
      auto c = Coordinator::Restore(wire);
      ASSERT_TRUE(c.ok()) << c.status();
      // Handed out and not completed by the log: run after it (the units
      // a server issues again).
      std::map<int64_t, WorkUnit> out;
      for (size_t i = first; i < last; ++i) {
        for (WorkUnit& u : (*c)->TakeUnits()) out[u.unit_id()] = std::move(u);
        ASSERT_TRUE((*c)->Complete(log[i]).ok()) << "record " << i;
        out.erase(log[i].unit_id());
      }
      for (WorkUnit& u : (*c)->TakeUnits()) out[u.unit_id()] = std::move(u);
      const Model model = (*c)->model();
      for (const auto& [id, u] : out)
        ASSERT_TRUE((*c)->Complete(MustRun(runner, u, model)).ok());
      Trace t;
      Drive(**c, &t);
      ASSERT_TRUE((*c)->done());
      EXPECT_EQ(Outcome(**c), expected);
      EXPECT_EQ(RoundsText(**c), RoundsText(*ref));
    }
  }
}

TEST(CoordinatorTest, RestoreRejectsABadCheckpoint) {
  auto c = MustCreateCoordinator(Tiny());
  JobCheckpoint cp;
  c->Save(&cp);
  JobCheckpoint bad = cp;
  bad.set_phase(17);
  EXPECT_FALSE(Coordinator::Restore(bad).ok());
  bad = cp;
  bad.clear_learner();
  EXPECT_FALSE(Coordinator::Restore(bad).ok());
  bad = cp;
  bad.mutable_population()->RemoveLast();
  EXPECT_THAT(std::string(Coordinator::Restore(bad).status().message()),
              HasSubstr("do not fit together"));
  bad = cp;
  bad.set_round_position(5);  // rounds of mu = 4
  EXPECT_FALSE(Coordinator::Restore(bad).ok());
  bad = cp;
  bad.set_round_position(2);
  bad.set_replay_position(3);
  EXPECT_FALSE(Coordinator::Restore(bad).ok());
  EXPECT_TRUE(Coordinator::Restore(cp).ok());
}

// ---- Mixed curricula (curriculum.*) ----

// Drives a SCoE job with replay fraction `p` and checks every training
// episode against the streams: the `curriculum` coin says replay or fresh, a
// replay is the next member of the round's population, a fresh scenario the
// next draw of `train-scenarios`. Returns how many episodes replayed.
int CheckCurriculum(double p, int episodes, const std::string& extra = "",
                    double share = 1) {
  const JobSpec spec =
      Tiny("scoe", absl::StrCat("episodes: ", episodes,
                                " curriculum { replay_fraction: ", p,
                                " population_share: ", share, " } ", extra));
  auto c = MustCreateCoordinator(spec);
  if (c == nullptr) return -1;
  Rng coin = Rng::Derive(spec.seed(), "curriculum");
  Rng fresh = Rng::Derive(spec.seed(), "train-scenarios");
  ScenarioSpace space(c->layout());
  const int round = c->round_episodes();
  int trained = 0, replay_position = 0, replays = 0;
  Trace t;
  Drive(*c, &t, 1 << 30, [&](const Coordinator& c, const WorkUnit& u) {
    if (!u.has_train()) return;
    for (uint64_t m : u.train().scenarios()) {
      if (trained % round == 0) replay_position = 0;
      uint64_t expected;
      if (coin.Bernoulli(p)) {
        expected = c.population()[replay_position++];
        ++replays;
      } else {
        expected = space.Sample(fresh).Mask();
      }
      EXPECT_EQ(m, expected) << "episode " << trained;
      ++trained;
    }
  });
  EXPECT_TRUE(c->done());
  EXPECT_EQ(trained, episodes);
  int logged = 0, logged_episodes = 0;
  for (const RoundPoint& r : c->rounds()) {
    EXPECT_EQ(r.first_episode(), logged_episodes);
    logged += r.replayed();
    logged_episodes += r.episodes();
  }
  EXPECT_EQ(logged, replays);
  EXPECT_EQ(logged_episodes, episodes);
  return replays;
}

TEST(CurriculumTest, EachEpisodeReplaysOrDrawsFreshAsTheStreamsSay) {
  EXPECT_EQ(CheckCurriculum(1.0, 12), 12);
  EXPECT_EQ(CheckCurriculum(0.0, 12), 0);
  const int mixed = CheckCurriculum(0.5, 12);
  EXPECT_GT(mixed, 0);
  EXPECT_LT(mixed, 12);
  // Rounds of 2 episodes (half of mu 4), a snapshot every 3: chunks cut by
  // both, the replay position carried across chunks of a round.
  const int half = CheckCurriculum(0.5, 10, "eval { snapshot_every: 3 }", 0.5);
  EXPECT_GT(half, 0);
  EXPECT_LT(half, 10);
}

TEST(CurriculumTest, TheReplayedShareIsTheFraction) {
  // 300 episodes per fraction; the count is Binomial(300, p): within four
  // standard deviations (the seed is fixed, so this is exact, not flaky).
  for (double p : {0.25, 0.5}) {
    SCOPED_TRACE(p);
    const int n = 300;
    const int replays = CheckCurriculum(
        p, n,
        "ga { generations: 1 } eval { snapshot_every: 300 test_count: 5 }");
    const double sd = std::sqrt(n * p * (1 - p));
    EXPECT_NEAR(replays, n * p, 4 * sd);
  }
}

// With replay fraction 0 every episode is the random baseline's: the same
// `train-scenarios` draws in the same order, so the learner trains on exactly
// what mode random trains on. Only the model version numbers (SCoE's rounds
// cut training into more units) and the time spent on evolution differ.
TEST(CurriculumTest, ReplayFractionZeroTrainsWhatRandomModeTrains) {
  const std::string extra = "episodes: 10 eval { snapshot_every: 3 }";
  auto scoe = MustCreateCoordinator(
      Tiny("scoe", absl::StrCat(extra, " curriculum { replay_fraction: 0 }")));
  auto random = MustCreateCoordinator(Tiny("random", extra));
  Trace ts, tr;
  Drive(*scoe, &ts);
  Drive(*random, &tr);
  ASSERT_TRUE(scoe->done() && random->done());
  EXPECT_GT(scoe->time().generations(), 0);
  EXPECT_GT(scoe->model_version(), random->model_version());
  LearnerState a = scoe->learner(), b = random->learner();
  a.clear_model_version();
  b.clear_model_version();
  EXPECT_EQ(a.SerializeAsString(), b.SerializeAsString());
  ASSERT_EQ(scoe->train_episodes().size(), random->train_episodes().size());
  for (size_t i = 0; i < scoe->train_episodes().size(); ++i) {
    EXPECT_EQ(scoe->train_episodes()[i].SerializeAsString(),
              random->train_episodes()[i].SerializeAsString());
  }
  ASSERT_EQ(scoe->curve().size(), random->curve().size());
  for (size_t i = 0; i < scoe->curve().size(); ++i) {
    EXPECT_EQ(scoe->curve()[i].episodes(), random->curve()[i].episodes());
    EXPECT_EQ(scoe->curve()[i].mean_score(), random->curve()[i].mean_score());
    EXPECT_EQ(scoe->curve()[i].success_rate(),
              random->curve()[i].success_rate());
    EXPECT_EQ(scoe->curve()[i].mean_gap(), random->curve()[i].mean_gap());
  }
}

TEST(CurriculumTest, PopulationShareTrainsTheFittestShareEachRound) {
  auto c = MustCreateCoordinator(
      Tiny("scoe", "curriculum { population_share: 0.5 }"));
  EXPECT_EQ(c->round_episodes(), 2);
  Trace t;
  std::vector<std::vector<uint64_t>> trained, populations;
  Drive(*c, &t, 1 << 30, [&](const Coordinator& c, const WorkUnit& u) {
    if (!u.has_train()) return;
    trained.emplace_back(u.train().scenarios().begin(),
                         u.train().scenarios().end());
    populations.push_back(c.population());
  });
  ASSERT_TRUE(c->done());
  EXPECT_THAT(Phases(t),
              ElementsAre("snapshot", "train 2", "reevaluate", "generation",
                          "generation", "train 2", "snapshot", "reevaluate",
                          "generation", "generation", "train 2", "reevaluate",
                          "generation", "generation", "train 2", "snapshot",
                          "reevaluate", "generation", "generation", "train 2",
                          "reevaluate", "generation", "generation", "train 2",
                          "snapshot", "final"));
  ASSERT_EQ(c->rounds().size(), 6u);
  for (size_t r = 0; r < trained.size(); ++r) {
    // The first two members: after a generation, the two fittest.
    EXPECT_THAT(trained[r], ElementsAre(populations[r][0], populations[r][1]));
    EXPECT_EQ(c->rounds()[r].round(), static_cast<int>(r));
    EXPECT_EQ(c->rounds()[r].first_episode(), static_cast<int64_t>(2 * r));
    EXPECT_EQ(c->rounds()[r].episodes(), 2);
    EXPECT_EQ(c->rounds()[r].replayed(), 2);
  }
  EXPECT_EQ(MustCreateCoordinator(
                Tiny("scoe", "curriculum { population_share: 0.01 }"))
                ->round_episodes(),
            1);
  EXPECT_EQ(MustCreateCoordinator(
                Tiny("scoe", "curriculum { population_share: 0.3 }"))
                ->round_episodes(),
            1);
  EXPECT_EQ(MustCreateCoordinator(
                Tiny("scoe", "curriculum { population_share: 0.4 }"))
                ->round_episodes(),
            2);
}

// ---- Diversity measures and clearing ----

int NaiveDistinct(const std::vector<uint64_t>& pop) {
  return static_cast<int>(std::set<uint64_t>(pop.begin(), pop.end()).size());
}

double NaiveMeanDistance(const std::vector<uint64_t>& pop) {
  double sum = 0;
  int pairs = 0;
  for (size_t i = 0; i < pop.size(); ++i) {
    for (size_t j = i + 1; j < pop.size(); ++j) {
      const Scenario a = ScenarioFromMask(pop[i]), b = ScenarioFromMask(pop[j]);
      int shared = 0;
      for (int x = 0; x < a.size; ++x) {
        for (int y = 0; y < b.size; ++y) shared += a.cells[x] == b.cells[y];
      }
      sum += a.size + b.size - 2 * shared;
      ++pairs;
    }
  }
  return pairs == 0 ? 0 : sum / pairs;
}

TEST(DiversityTest, RoundsAndCurveMeasureTheTrainedPopulation) {
  for (const std::string& extra :
       {std::string(""), std::string("ga { distinct: false }"),
        std::string("ga { min_distance: 4 }")}) {
    SCOPED_TRACE(extra);
    auto c = MustCreateCoordinator(Tiny("scoe", extra));
    std::vector<std::vector<uint64_t>> populations;
    Trace t;
    Drive(*c, &t, 1 << 30, [&](const Coordinator& c, const WorkUnit& u) {
      if (u.has_train()) populations.push_back(c.population());
    });
    ASSERT_TRUE(c->done());
    ASSERT_EQ(c->rounds().size(), populations.size());
    for (size_t r = 0; r < populations.size(); ++r) {
      EXPECT_EQ(c->rounds()[r].distinct(), NaiveDistinct(populations[r]));
      EXPECT_DOUBLE_EQ(c->rounds()[r].mean_distance(),
                       NaiveMeanDistance(populations[r]));
      // A snapshot after round r's training measures round r's population.
      EXPECT_EQ(c->curve()[r + 1].distinct(), c->rounds()[r].distinct());
      EXPECT_EQ(c->curve()[r + 1].mean_distance(),
                c->rounds()[r].mean_distance());
    }
    EXPECT_EQ(c->curve()[0].distinct(), NaiveDistinct(populations[0]));
    if (extra.find("min_distance") != std::string::npos) {
      // Evolved populations (rounds 1, 2) keep survivors 4 apart.
      for (size_t r = 1; r < populations.size(); ++r) {
        for (size_t i = 0; i < populations[r].size(); ++i) {
          for (size_t j = i + 1; j < populations[r].size(); ++j) {
            EXPECT_GE(ScenarioDistance(populations[r][i], populations[r][j]),
                      4);
          }
        }
      }
    }
  }
  auto random = MustCreateCoordinator(Tiny("random"));
  Trace t;
  Drive(*random, &t);
  EXPECT_TRUE(random->rounds().empty());
  for (const CurvePoint& p : random->curve()) EXPECT_EQ(p.distinct(), 0);
}

// ---- Fitness functions (ga.fitness) ----

// Every hardest scenario's fitness, recomputed from the final greedy agent's
// outcome and the solver's optimum.
void ExpectHardestFitness(const Coordinator& c) {
  ASSERT_FALSE(c.hardest().empty());
  EvalUnit unit;
  unit.set_model_version(c.model_version());
  for (const ScoredScenario& h : c.hardest()) unit.add_scenarios(h.scenario());
  UnitRunner runner;
  auto outcomes = runner.RunEval(unit, c.model());
  ASSERT_TRUE(outcomes.ok()) << outcomes.status();
  Solver solver(c.layout());
  auto suite = SuiteFromJob(c);
  ASSERT_TRUE(suite.ok()) << suite.status();
  auto index = ScenarioIndex::Build(c.layout());
  ASSERT_TRUE(index.ok()) << index.status();
  ASSERT_EQ(suite->cases_size(), unit.scenarios_size());
  const ScoreBounds b = ScoreBoundsOf(c.layout());
  const int span = static_cast<int>(b.hi - b.lo + 1);
  bool seen_success = false;
  for (int i = 0; i < unit.scenarios_size(); ++i) {
    const EpisodeSummary& o = outcomes->outcomes(i);
    auto optimum = solver.OptimalScore(ScenarioFromMask(unit.scenarios(i)));
    ASSERT_TRUE(optimum.ok());
    const int regret = *optimum - o.score();
    EXPECT_GE(regret, 0);
    EXPECT_EQ(c.hardest()[i].success(), o.success());
    EXPECT_EQ(c.hardest()[i].score(), o.score());
    // The suite keeps the greedy score, whatever the GA minimised.
    EXPECT_EQ(suite->cases(i).fitness(), o.score());
    EXPECT_EQ(suite->cases(i).optimum(), *optimum);
    ASSERT_TRUE(suite->cases(i).has_id());
    EXPECT_EQ(*index->MaskOf(suite->cases(i).id()), unit.scenarios(i));
    if (c.spec().ga().fitness() == "regret") {
      EXPECT_EQ(c.hardest()[i].fitness(), -regret);
    } else {
      ASSERT_EQ(c.spec().ga().fitness(), "failure");
      EXPECT_EQ(c.hardest()[i].fitness(), (o.success() ? span : 0) - regret);
      // Unsolved first.
      if (o.success()) seen_success = true;
      if (seen_success) {
        EXPECT_TRUE(o.success());
      }
    }
  }
  // `scoe suite run` accepts the suite, and refuses a case whose id is not
  // its scenario's (or is out of range).
  ASSERT_TRUE(RunSuite(*suite, c.model()).ok());
  TestSuite wrong = *suite;
  wrong.mutable_cases(0)->set_id((suite->cases(0).id() + 1) %
                                 static_cast<int32_t>(index->count()));
  auto refused = RunSuite(wrong, c.model());
  ASSERT_FALSE(refused.ok());
  EXPECT_THAT(refused.status().message(),
              HasSubstr(absl::StrCat("cases[0].id: ", wrong.cases(0).id(),
                                     " is not the id of scenario \"",
                                     suite->cases(0).scenario(), "\"")));
  wrong.mutable_cases(0)->set_id(-3);
  EXPECT_FALSE(RunSuite(wrong, c.model()).ok());
  // Without ids (suites written before them) it plays as before.
  for (SuiteCase& sc : *wrong.mutable_cases()) sc.clear_id();
  EXPECT_TRUE(RunSuite(wrong, c.model()).ok());
}

TEST(FitnessJobTest, RegretAndFailureAreMeasuredAgainstTheExactOptimum) {
  const std::string more = "episodes: 8 eval { hardest_count: 4 }";
  auto score = MustCreateCoordinator(Tiny("scoe", more));
  auto regret = MustCreateCoordinator(
      Tiny("scoe", absl::StrCat(more, " ga { fitness: 'regret' }")));
  auto failure = MustCreateCoordinator(
      Tiny("scoe", absl::StrCat(more, " ga { fitness: 'failure' }")));
  Trace t1, t2, t3;
  Drive(*score, &t1);
  Drive(*regret, &t2);
  Drive(*failure, &t3);
  ExpectHardestFitness(*regret);
  ExpectHardestFitness(*failure);
  // The fitness steers the GA: other populations, other training. (This
  // agent solves nothing yet, so failure ranks as regret does.)
  EXPECT_NE(GoldenHash(Outcome(*regret)), GoldenHash(Outcome(*score)));
}

// A 2x5 layout with one obstacle (tests/solver_test.cc's kTwoRows) and
// max_steps 8: an obstacle at (0,1) forces a 9-step plan, so that scenario
// has no exact optimum within the episode; every other one has.
JobSpec TwoRows(const std::string& fitness, uint64_t seed, uint64_t test_seed) {
  return Tiny(
      "scoe",
      absl::StrCat("seed: ", seed, " ga { fitness: '", fitness,
                   "' } eval { test_count: 1 test_seed: ", test_seed,
                   " } layout { rows: 2 cols: 5 start { x: 0 y: 2 } "
                   "num_obstacles: 1 max_steps: 8 "
                   "workstations { type: 'A' cell { x: 0 y: 0 } } "
                   "workstations { type: 'B' cell { x: 0 y: 4 } } "
                   "items { start_workstation: 0 sequence: 'B' } } "
                   "dqn { network { conv_layers: 1 padding: 'same' } }"));
}

TEST(FitnessJobTest, AScenarioWithoutAnOptimumStopsTheJobWithAClearError) {
  // A test seed whose one test scenario has a plan (else creation fails).
  // Other test seeds draw (0,1), and the job cannot be created.
  uint64_t test_seed = 0;
  int refused = 0;
  for (uint64_t s = 1; s <= 10; ++s) {
    auto c = Coordinator::Create(TwoRows("regret", 1, s));
    if (c.ok()) {
      if (test_seed == 0) test_seed = s;
    } else {
      ++refused;
      EXPECT_THAT(
          std::string(c.status().message()),
          HasSubstr("scenario 0,1: the shortest plan takes 9 actions, more "
                    "than max_steps 8"));
    }
  }
  ASSERT_NE(test_seed, 0u);
  EXPECT_GT(refused, 0);
  int failed = 0;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    auto job = RunJob(TwoRows("regret", seed, test_seed), 1, nullptr);
    if (job.ok()) continue;  // this GA never met (0,1)
    ++failed;
    EXPECT_EQ(job.status().code(), absl::StatusCode::kFailedPrecondition);
    EXPECT_THAT(std::string(job.status().message()),
                HasSubstr("ga.fitness 'regret' needs the exact optimum"));
    EXPECT_THAT(std::string(job.status().message()), HasSubstr("0,1"));
    EXPECT_THAT(std::string(job.status().message()),
                HasSubstr("raise layout.max_steps"));
    // The paper's fitness needs no optimum: the same job runs to the end.
    auto score = RunJob(TwoRows("score", seed, test_seed), 1, nullptr);
    ASSERT_TRUE(score.ok()) << score.status();
    EXPECT_TRUE((*score)->done());
  }
  EXPECT_GT(failed, 0);
}

// ---- Curricula beside the GA (curriculum.kind plr, accel, sfl) ----

// Tiny curricula: plr and accel fill half a buffer of 8 and train chunks of
// 2 episodes; sfl samples 10 scenarios, keeps 4 and refreshes every 4
// episodes. Two rollouts per scenario for learnability.
JobSpec TinyCurriculum(const std::string& kind, const std::string& score,
                       const std::string& extra = "") {
  const std::string own =
      kind == "sfl" ? "sfl_samples: 10 sfl_keep: 4 sfl_refresh_every: 4"
                    : "buffer_size: 8";
  return Tiny("scoe", absl::StrCat("curriculum { kind: '", kind, "' score: '",
                                   score, "' chunk_episodes: 2 rollouts: 2 ",
                                   own, " } ", extra));
}

std::string CurriculumOutcome(const Coordinator& c) {
  return absl::StrCat(Outcome(c), RoundsText(c),
                      c.curriculum_state().SerializeAsString());
}

TEST(CurriculaTest, EachKindAndScoreRunsToTheEndDeterministically) {
  std::set<std::string> outcomes;
  for (const std::string kind : {"plr", "accel", "sfl"}) {
    for (const std::string score : {"regret", "learnability", "pvl", "maxmc"}) {
      SCOPED_TRACE(absl::StrCat(kind, " ", score));
      const JobSpec spec = TinyCurriculum(kind, score);
      auto c = MustCreateCoordinator(spec);
      ASSERT_NE(c, nullptr);
      Trace t;
      int trained = 0, outside_buffer = 0;
      Drive(*c, &t, 1 << 30, [&](const Coordinator& c, const WorkUnit& u) {
        if (!u.has_train()) return;
        const std::set<uint64_t> buffer(c.population().begin(),
                                        c.population().end());
        for (uint64_t m : u.train().scenarios()) {
          ++trained;
          outside_buffer += buffer.count(m) == 0;
        }
      });
      ASSERT_TRUE(c->done()) << c->status();
      EXPECT_EQ(trained, 12);
      EXPECT_EQ(c->episodes(), 12);
      EXPECT_EQ(c->train_episodes().size(), 12u);
      EXPECT_THAT(CurveEpisodes(*c), ElementsAre(0, 4, 8, 12));
      EXPECT_THAT(Phases(t), ::testing::Contains("score"));
      EXPECT_FALSE(c->hardest().empty());
      EXPECT_GT(c->curriculum_state().buffer_size(), 0);
      EXPECT_EQ(c->time().generations(), 0);
      int replayed = 0;
      for (const RoundPoint& r : c->rounds()) replayed += r.replayed();
      if (kind == "sfl") {
        // A mix: some episodes from the buffer, some fresh.
        EXPECT_LE(c->curriculum_state().buffer_size(), 4);
        EXPECT_EQ(outside_buffer, trained - replayed);
      } else {
        // PLR-perp: only replayed levels are trained on.
        EXPECT_EQ(outside_buffer, 0);
        EXPECT_EQ(replayed, 12);
        EXPECT_LE(c->curriculum_state().buffer_size(), 8);
      }
      // Two runs, the same bytes.
      auto again = MustCreateCoordinator(spec);
      Trace t2;
      Drive(*again, &t2);
      EXPECT_EQ(CurriculumOutcome(*again), CurriculumOutcome(*c));
      outcomes.insert(CurriculumOutcome(*c));
    }
  }
  // Every kind and score trains on something of its own.
  EXPECT_EQ(outcomes.size(), 12u);
}

TEST(CurriculaTest, PlrReplaysAndScoresAsConfigured) {
  // Fill 4 (min_fill 0.5 of 8), then chunks of 2: the phases.
  auto c = MustCreateCoordinator(TinyCurriculum("plr", "regret"));
  Trace t;
  Drive(*c, &t);
  ASSERT_TRUE(c->done());
  const std::vector<std::string> phases = Phases(t);
  ASSERT_GE(phases.size(), 4u);
  EXPECT_EQ(phases[0], "snapshot");
  EXPECT_EQ(phases[1], "score");  // the fill: 4 fresh levels
  EXPECT_EQ(t.events[1], "score 4");
  EXPECT_EQ(phases[2], "train 2");
  EXPECT_EQ(c->rounds().size(), 6u);
  // The staleness clock counts every decision: 4 fills, 12 replays and the
  // fresh levels scored beside them.
  EXPECT_GE(c->curriculum_state().decisions(), 16);
  // Regret scores are exact: optimum minus greedy score of the final
  // model, for the levels rescored after the last chunk (none) or scored
  // before: every score is a possible regret (non-negative integer).
  for (const CurriculumLevel& l : c->curriculum_state().buffer()) {
    EXPECT_GE(l.score(), 0);
    EXPECT_EQ(l.score(), std::floor(l.score()));
  }
}

TEST(CurriculaTest, AccelEditsDifferFromPlr) {
  auto plr = RunJob(TinyCurriculum("plr", "pvl"), 1, nullptr);
  auto accel = RunJob(TinyCurriculum("accel", "pvl"), 1, nullptr);
  ASSERT_TRUE(plr.ok() && accel.ok());
  EXPECT_NE(CurriculumOutcome(**plr), CurriculumOutcome(**accel));
}

TEST(CurriculaTest, RestoreMidPhaseFinishesLikeAnUninterruptedRun) {
  for (const std::string kind : {"plr", "accel", "sfl"}) {
    SCOPED_TRACE(kind);
    ExpectRestoresLikeAnUninterruptedRun(TinyCurriculum(
        kind, kind == "sfl" ? "learnability" : "maxmc", "eval_unit_size: 3"));
  }
}

TEST(CurriculaTest, ThreadsAndUnitSizesDoNotMatter) {
  for (const std::string kind : {"plr", "accel", "sfl"}) {
    SCOPED_TRACE(kind);
    const JobSpec spec = TinyCurriculum(kind, "learnability");
    auto one = RunJob(spec, 1, nullptr);
    auto two = RunJob(spec, 2, nullptr);
    JobSpec small = spec;
    small.set_eval_unit_size(3);
    auto split = RunJob(small, 2, nullptr);
    ASSERT_TRUE(one.ok() && two.ok() && split.ok());
    EXPECT_EQ(CurriculumOutcome(**one), CurriculumOutcome(**two));
    EXPECT_EQ(CurriculumOutcome(**one), CurriculumOutcome(**split));
  }
}

TEST(CurriculaTest, OldSpecsResolveAsBefore) {
  auto r = ResolveJobSpec(Tiny("scoe"));
  ASSERT_TRUE(r.ok());
  Curriculum expected;
  expected.set_replay_fraction(1);
  expected.set_population_share(1);
  EXPECT_EQ(r->curriculum().SerializeAsString(), expected.SerializeAsString());
  auto plr = ResolveJobSpec(TinyCurriculum("plr", "pvl"));
  ASSERT_TRUE(plr.ok()) << plr.status();
  EXPECT_EQ(plr->curriculum().temperature(), 0.3);
  EXPECT_EQ(plr->curriculum().staleness(), 0.3);
  EXPECT_EQ(plr->curriculum().replay_prob(), 0.8);
  EXPECT_FALSE(plr->curriculum().has_sfl_samples());
  auto sfl = ResolveJobSpec(Tiny("scoe", "curriculum { kind: 'sfl' }"));
  ASSERT_TRUE(sfl.ok()) << sfl.status();
  EXPECT_EQ(sfl->curriculum().score(), "learnability");
  EXPECT_EQ(sfl->curriculum().sfl_samples(), 2000);
  EXPECT_EQ(sfl->curriculum().sfl_keep(), 200);
}

TEST(CurriculaTest, BadConfigsAreRejectedWithTheField) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"curriculum { kind: 'paired' }", "curriculum.kind: 'paired'"},
      {"curriculum { kind: 'plr' score: 'ucb' }", "curriculum.score: 'ucb'"},
      {"curriculum { kind: 'plr' buffer_size: 0 }", "curriculum.buffer_size"},
      {"curriculum { kind: 'plr' temperature: 0 }", "curriculum.temperature"},
      {"curriculum { kind: 'plr' staleness: 1.5 }", "curriculum.staleness"},
      {"curriculum { kind: 'plr' replay_prob: 0 }", "curriculum.replay_prob"},
      {"curriculum { kind: 'plr' min_fill: 2 }", "curriculum.min_fill"},
      {"curriculum { kind: 'plr' chunk_episodes: 0 }",
       "curriculum.chunk_episodes"},
      {"curriculum { kind: 'plr' rollouts: 0 }", "curriculum.rollouts"},
      {"curriculum { kind: 'sfl' rollout_epsilon: 2 }",
       "curriculum.rollout_epsilon"},
      {"curriculum { kind: 'accel' edits: 0 }", "curriculum.edits"},
      {"curriculum { kind: 'sfl' sfl_samples: 10 sfl_keep: 11 }",
       "curriculum.sfl_keep"},
      {"curriculum { kind: 'sfl' sfl_buffer_fraction: -1 }",
       "curriculum.sfl_buffer_fraction"},
      {"curriculum { kind: 'plr' sfl_samples: 10 }",
       "curriculum.sfl_samples: only for curriculum.kind sfl"},
      {"curriculum { kind: 'plr' edits: 2 }",
       "curriculum.edits: only for curriculum.kind accel"},
      {"curriculum { kind: 'sfl' buffer_size: 2 }",
       "curriculum.buffer_size: only for curriculum.kind plr or accel"},
      {"curriculum { score: 'pvl' }", "belong to curriculum.kind plr"},
  };
  for (const auto& [extra, text] : cases) {
    SCOPED_TRACE(extra);
    auto r = Coordinator::Create(Tiny("scoe", extra));
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(r.status().message()), HasSubstr(text));
  }
  auto random =
      Coordinator::Create(Tiny("random", "curriculum { kind: 'plr' }"));
  ASSERT_FALSE(random.ok());
  EXPECT_THAT(std::string(random.status().message()),
              HasSubstr("curriculum.kind: 'plr' needs mode scoe"));
  // A plr checkpoint without its curriculum state is refused.
  auto c = MustCreateCoordinator(TinyCurriculum("plr", "pvl"));
  JobCheckpoint cp;
  c->Save(&cp);
  cp.clear_curriculum_state();
  EXPECT_THAT(std::string(Coordinator::Restore(cp).status().message()),
              HasSubstr("curriculum_state"));
}

}  // namespace
}  // namespace scoe
