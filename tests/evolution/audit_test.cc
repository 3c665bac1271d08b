// The audit of the approximate scores (eval.audit_every, the coordinator's
// kAudit phase; common/evolution/audit.h): the statistics on hand-computed
// cases, when the phase runs and what it compares, that its rows are a
// from-scratch computation of the units' terms, that a job trains the same
// with it as without it, that its bytes do not depend on threads or on a
// restore in the middle of an audit, the worst-1% share, audit.csv, and bad
// values refused by name. Tiny jobs on the small layout (48 valid
// scenarios).
#include "common/evolution/audit.h"

#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/eval/certify.h"
#include "common/eval/optima_cache.h"
#include "common/evolution/coordinator.h"
#include "common/evolution/job_spec.h"
#include "common/learner/dqn.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/small_job.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::scoe::testing::MustCreateCoordinator;
using ::scoe::testing::MustRun;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// ---- The statistics ----

TEST(AuditStatsTest, AverageRanksShareTies) {
  EXPECT_THAT(AverageRanks(std::vector<double>{3, 1, 3}),
              ElementsAre(2.5, 1, 2.5));
  EXPECT_THAT(AverageRanks(std::vector<double>{10, 20, 20, 20, 5}),
              ElementsAre(2, 4, 4, 4, 1));
  EXPECT_THAT(AverageRanks(std::vector<double>{}), ElementsAre());
}

TEST(AuditStatsTest, SpearmanByHand) {
  const std::vector<double> up = {1, 2, 3, 4}, down = {9, 7, 5, -1};
  EXPECT_DOUBLE_EQ(Spearman(up, up), 1);
  EXPECT_DOUBLE_EQ(Spearman(up, down), -1);
  // Monotone transforms do not matter: only ranks do.
  EXPECT_DOUBLE_EQ(Spearman(up, std::vector<double>{1, 10, 100, 1000}), 1);
  // Ties: ranks {1, 2.5, 2.5, 4} against {1, 2, 3, 4}: sum of products 4.5,
  // sums of squares 4.5 and 5, rho = 4.5 / sqrt(22.5) = sqrt(0.9).
  EXPECT_NEAR(Spearman(std::vector<double>{1, 2, 2, 3}, up), std::sqrt(0.9),
              1e-15);
  // {1,2,3,4,5} against {2,1,4,3,5}: d^2 sums to 4, rho = 1 - 6*4/(5*24).
  EXPECT_NEAR(Spearman(std::vector<double>{1, 2, 3, 4, 5},
                       std::vector<double>{2, 1, 4, 3, 5}),
              0.8, 1e-15);
  // Undefined: a constant side, or fewer than two values.
  EXPECT_TRUE(std::isnan(Spearman(std::vector<double>{2, 2, 2, 2}, up)));
  EXPECT_TRUE(std::isnan(Spearman(up, std::vector<double>{0, 0, 0, 0})));
  EXPECT_TRUE(
      std::isnan(Spearman(std::vector<double>{1}, std::vector<double>{1})));
}

TEST(AuditStatsTest, TopKIsAShareRoundedUp) {
  EXPECT_EQ(TopK(1000, 0.1), 100);
  EXPECT_EQ(TopK(10, 0.3), 3);  // 0.3 * 10 is 3.0000000000000004 in doubles
  EXPECT_EQ(TopK(15, 0.1), 2);
  EXPECT_EQ(TopK(5, 0.1), 1);
  EXPECT_EQ(TopK(10, 1), 10);
  EXPECT_EQ(TopK(0, 0.1), 0);
}

TEST(AuditStatsTest, TopOverlapByHandWithTiesShared) {
  const std::vector<double> a = {5, 4, 3, 2, 1};
  EXPECT_DOUBLE_EQ(TopOverlap(a, a, 2), 1);
  EXPECT_DOUBLE_EQ(TopOverlap(a, std::vector<double>{1, 2, 3, 4, 5}, 2), 0);
  EXPECT_DOUBLE_EQ(TopOverlap(a, std::vector<double>{5, 1, 3, 4, 2}, 2), 0.5);
  // All tied: each of the four is in the top 2 with weight 1/2; regret's
  // top 2 is {0, 1}: (1/2 + 1/2) / 2.
  EXPECT_DOUBLE_EQ(TopOverlap(std::vector<double>{1, 1, 1, 1},
                              std::vector<double>{4, 3, 2, 1}, 2),
                   0.5);
  // One above the cut, two at it sharing the last place: (1 + 1/2) / 2.
  EXPECT_DOUBLE_EQ(TopOverlap(std::vector<double>{3, 2, 2, 0},
                              std::vector<double>{3, 2, 1, 0}, 2),
                   0.75);
  // Ties on both sides: weights {1, 1/2, 1/2, 0} and {2/3, 2/3, 2/3, 0}
  // (three tied for the two places) with k = 2: (2/3 + 1/3 + 1/3) / 2.
  EXPECT_NEAR(TopOverlap(std::vector<double>{3, 2, 2, 0},
                         std::vector<double>{1, 1, 1, 0}, 2),
              2.0 / 3, 1e-15);
  // The order of the scenarios does not matter.
  EXPECT_DOUBLE_EQ(TopOverlap(std::vector<double>{0, 2, 3, 2},
                              std::vector<double>{0, 2, 3, 1}, 2),
                   0.75);
  EXPECT_DOUBLE_EQ(TopOverlap(a, a, 0), 0);
  EXPECT_DOUBLE_EQ(TopOverlap(a, a, 9), 1);  // k capped at n
}

// ---- The phase ----

// The audit at 0, 8 and 12 (the last) of the small job
// (tests/testing/small_job.h) over a sample of 30 draws.
constexpr char kAudit[] = "eval { audit_every: 8 audit_sample: 30 } ";
// With certification too (every `every` episodes).
std::string AuditAndCertify(int every) {
  return absl::StrCat(
      "eval { audit_every: 8 audit_sample: 30 certify_every: ", every, " } ");
}

// The arms of the experiment: mode random, the GA, and the curricula.
struct Arm {
  const char* name;
  const char* mode;
  const char* curriculum;
};
const Arm kArms[] = {
    {"random", "random", ""},
    {"ga", "scoe", ""},
    {"plr", "scoe",
     "curriculum { kind: 'plr' score: 'pvl' chunk_episodes: 2 rollouts: 2 "
     "buffer_size: 8 }"},
    {"accel", "scoe",
     "curriculum { kind: 'accel' score: 'regret' chunk_episodes: 2 "
     "buffer_size: 8 }"},
    {"sfl", "scoe",
     "curriculum { kind: 'sfl' chunk_episodes: 2 rollouts: 2 sfl_samples: 10 "
     "sfl_keep: 4 sfl_refresh_every: 4 }"},
};

class AuditPhaseTest : public ::testing::Test {
 protected:
  // Certification keeps the optima in the user's cache: here, a fresh one.
  void SetUp() override {
    ASSERT_TRUE(cache_.ok()) << cache_.error();
    setenv("XDG_CACHE_HOME", cache_.path().c_str(), 1);
  }
  TempDir cache_{"scoe-audit-phase-"};
};

// What the job trained and reports apart from the audit and wall-clock
// time: every curve figure, rounds, hardest, training returns, buffer,
// population, model and learner, and (`counters`) the evaluation counters.
// A restore does not keep those counters (the fitness cache and the score
// terms are not saved, so a restored job evaluates again what an
// uninterrupted one finds cached), with or without the audit.
std::string Training(const Coordinator& c, bool counters = true) {
  std::string out;
  for (CurvePoint p : c.curve()) {
    p.clear_train_seconds();
    p.clear_whole_space_seconds();
    p.clear_worst1_scenarios();
    p.clear_worst1_held();
    p.clear_worst1_members();
    absl::StrAppend(&out, p.SerializeAsString(), "|");
  }
  for (const RoundPoint& r : c.rounds())
    absl::StrAppend(&out, r.SerializeAsString(), "|");
  for (const ScoredScenario& h : c.hardest())
    absl::StrAppend(&out, h.SerializeAsString(), "|");
  for (const EpisodeSummary& e : c.train_episodes())
    absl::StrAppend(&out, e.SerializeAsString(), "|");
  for (uint64_t m : c.population()) absl::StrAppend(&out, m, ",");
  if (counters) {
    absl::StrAppend(&out, "|", c.time().evaluations(), " ",
                    c.time().cache_hits(), " ", c.time().loop_cuts(), "|");
  }
  return absl::StrCat(out, c.curriculum_state().SerializeAsString(),
                      c.model().SerializeAsString(),
                      c.learner().SerializeAsString());
}

// The audit's rows and worst-1% figures.
std::string AuditBytes(const Coordinator& c) {
  std::string out;
  for (const AuditRow& r : c.audit())
    absl::StrAppend(&out, r.SerializeAsString(), "|");
  for (const CurvePoint& p : c.curve()) {
    absl::StrAppend(&out, p.worst1_scenarios(), " ", p.worst1_held(), " ",
                    p.worst1_members(), "|");
  }
  return out;
}

TEST_F(AuditPhaseTest, AuditsAfterTheSnapshotsAtMultiplesAndTheLast) {
  for (const Arm& arm : kArms) {
    SCOPED_TRACE(arm.name);
    auto c = MustCreateCoordinator(
        SmallJob(arm.mode, absl::StrCat(kAudit, arm.curriculum)));
    EXPECT_FALSE(c->audit_sample().empty());
    EXPECT_LE(c->audit_sample().size(), 30u);
    std::vector<std::string> phases;
    UnitRunner runner;
    while (!c->done()) {
      const std::vector<WorkUnit> units = c->TakeUnits();
      ASSERT_FALSE(units.empty()) << c->status();
      phases.push_back(
          absl::StrCat(Coordinator::PhaseName(c->phase()), "@", c->episodes()));
      if (c->phase() == Coordinator::Phase::kAudit) {
        for (const WorkUnit& u : units) {
          // Every term, with the audit's own rollout stream.
          EXPECT_GT(u.eval().rollouts(), 0);
          EXPECT_TRUE(u.eval().value_terms());
          EXPECT_EQ(u.eval().rollout_seed(),
                    Rng::Derive(3, "audit-rollouts",
                                static_cast<uint64_t>(c->model_version()))
                        .Next());
        }
      }
      const Model model = c->model();
      for (const WorkUnit& u : units) {
        ASSERT_TRUE(c->Complete(MustRun(runner, u, model)).ok());
      }
    }
    std::vector<std::string> audited;
    for (size_t i = 0; i < phases.size(); ++i) {
      if (absl::StartsWith(phases[i], "audit")) {
        audited.push_back(phases[i]);
        EXPECT_THAT(phases[i - 1], HasSubstr("snapshot"));
      }
    }
    EXPECT_THAT(audited, ElementsAre("audit@0", "audit@8", "audit@12"));
    // Random has no buffer: the sample only. The curricula hold nothing
    // before their first scoring phase, so their first audit has no buffer
    // rows.
    std::map<std::string, int> rows;
    for (const AuditRow& r : c->audit()) {
      ++rows[absl::StrCat(r.episodes(), " ", r.set())];
      EXPECT_THAT(r.score(), ::testing::AnyOf("learnability", "pvl", "maxmc"));
      EXPECT_EQ(r.k(), TopK(r.scenarios(), 0.1));
      EXPECT_GE(r.top_overlap(), 0);
      EXPECT_LE(r.top_overlap(), 1);
      if (r.has_spearman()) {
        EXPECT_GE(r.spearman(), -1);
        EXPECT_LE(r.spearman(), 1);
      }
    }
    for (int e : {0, 8, 12}) {
      EXPECT_EQ(rows[absl::StrCat(e, " sample")], 3);
      const bool empty_at_0 = std::string(arm.name) != "ga";
      const int buffer =
          std::string(arm.mode) == "random" || (e == 0 && empty_at_0) ? 0 : 3;
      EXPECT_EQ(rows[absl::StrCat(e, " buffer")], buffer) << e;
    }
  }
}

// The rows are what the statistics make of the audit units' terms and the
// exact optima, computed here from scratch.
TEST_F(AuditPhaseTest, RowsAreTheStatisticsOfTheUnitsTerms) {
  auto c = MustCreateCoordinator(SmallJob("scoe", kAudit));
  UnitRunner runner;
  SolvedOptima optima(c->layout());
  int audits = 0;
  while (!c->done()) {
    const std::vector<WorkUnit> units = c->TakeUnits();
    ASSERT_FALSE(units.empty());
    const bool audit = c->phase() == Coordinator::Phase::kAudit;
    const std::vector<uint64_t> population = c->population();
    const size_t before = c->audit().size();
    std::map<uint64_t, std::vector<double>> terms;  // regret, learn, pvl, mc
    const Model model = c->model();
    for (const WorkUnit& u : units) {
      const UnitResult r = MustRun(runner, u, model);
      if (audit) {
        for (int i = 0; i < u.eval().scenarios_size(); ++i) {
          const uint64_t m = u.eval().scenarios(i);
          const EvalResult& e = r.eval();
          terms[m] = {Regret(e.outcomes(i), *optima.Get(m)),
                      Learnability(e.rollout_successes(i), u.eval().rollouts()),
                      e.pvl(i), MaxMc(e.greedy_return(i), e.mean_value(i))};
        }
      }
      ASSERT_TRUE(c->Complete(r).ok());
    }
    if (!audit) continue;
    ++audits;
    std::vector<uint64_t> buffer;
    for (uint64_t m : population) {
      if (std::find(buffer.begin(), buffer.end(), m) == buffer.end())
        buffer.push_back(m);
    }
    std::vector<AuditRow> expected;
    for (const auto& [set, masks] :
         {std::pair<std::string, std::vector<uint64_t>>{"buffer", buffer},
          {"sample", c->audit_sample()}}) {
      std::vector<double> regret;
      for (uint64_t m : masks) regret.push_back(terms.at(m)[0]);
      int col = 1;
      for (const char* score : {"learnability", "pvl", "maxmc"}) {
        std::vector<double> v;
        for (uint64_t m : masks) v.push_back(terms.at(m)[col]);
        ++col;
        AuditRow row;
        row.set_set(set);
        row.set_score(score);
        row.set_scenarios(static_cast<int>(masks.size()));
        row.set_k(TopK(row.scenarios(), 0.1));
        const double rho = Spearman(v, regret);
        if (!std::isnan(rho)) row.set_spearman(rho);
        row.set_top_overlap(TopOverlap(v, regret, row.k()));
        expected.push_back(row);
      }
    }
    ASSERT_EQ(c->audit().size(), before + expected.size());
    for (size_t i = 0; i < expected.size(); ++i) {
      AuditRow got = c->audit()[before + i];
      EXPECT_EQ(got.episodes(), c->episodes());
      got.clear_episodes();
      got.clear_model_version();
      EXPECT_EQ(got.SerializeAsString(), expected[i].SerializeAsString())
          << got.DebugString() << " vs " << expected[i].DebugString();
    }
  }
  EXPECT_EQ(audits, 3);
}

TEST_F(AuditPhaseTest, AJobTrainsTheSameWithTheAuditAsWithout) {
  for (const Arm& arm : kArms) {
    SCOPED_TRACE(arm.name);
    // With certification too, so that the worst-1% figures are recorded.
    auto off = RunJob(
        SmallJob(arm.mode,
                 absl::StrCat("eval { certify_every: 8 } ", arm.curriculum)),
        2, nullptr);
    auto on = RunJob(
        SmallJob(arm.mode, absl::StrCat(AuditAndCertify(8), arm.curriculum)), 2,
        nullptr);
    ASSERT_TRUE(off.ok() && on.ok());
    EXPECT_TRUE((*off)->audit().empty());
    EXPECT_FALSE((*on)->audit().empty());
    EXPECT_GT((*on)->time().audit_evaluations(), 0);
    EXPECT_EQ((*off)->time().audit_evaluations(), 0);
    EXPECT_EQ(Training(**on), Training(**off));
  }
}

TEST_F(AuditPhaseTest, SameBytesOnOneOrThreeThreadsAndAfterARestore) {
  for (const Arm& arm : kArms) {
    SCOPED_TRACE(arm.name);
    const JobSpec spec =
        SmallJob(arm.mode, absl::StrCat(kAudit, arm.curriculum));
    auto one = RunJob(spec, 1, nullptr);
    auto three = RunJob(spec, 3, nullptr);
    ASSERT_TRUE(one.ok() && three.ok());
    const std::string expected =
        absl::StrCat(Training(**one), AuditBytes(**one));
    EXPECT_EQ(absl::StrCat(Training(**three), AuditBytes(**three)), expected);
    std::vector<std::string> phases;
    auto ref = MustCreateCoordinator(spec);
    Drive(*ref, &phases);
    EXPECT_EQ(absl::StrCat(Training(*ref), AuditBytes(*ref)), expected);
    int restores = 0;
    for (size_t stop = 0; stop < phases.size(); ++stop) {
      if (phases[stop] != "audit") continue;
      for (int completed : {0, 1}) {
        SCOPED_TRACE(absl::StrCat("batch ", stop, ", ", completed, " done"));
        auto restored =
            FinishAfterARestore(spec, static_cast<int>(stop),
                                Coordinator::Phase::kAudit, completed);
        ASSERT_NE(restored, nullptr);
        EXPECT_EQ(
            absl::StrCat(Training(*restored, false), AuditBytes(*restored)),
            absl::StrCat(Training(**one, false), AuditBytes(**one)));
        ++restores;
      }
    }
    EXPECT_EQ(restores, 6);  // three audits
  }
}

// At a certified snapshot the job records how many of the agent's true
// worst 1% its buffer holds: what CheckHardest says of the model of the
// moment and the distinct members.
TEST_F(AuditPhaseTest, RecordsTheShareOfTheWorstOnePercentTheBufferHolds) {
  for (const Arm& arm : {kArms[1], kArms[2]}) {
    SCOPED_TRACE(arm.name);
    auto c = MustCreateCoordinator(
        SmallJob(arm.mode, absl::StrCat(AuditAndCertify(4), arm.curriculum)));
    UnitRunner runner;
    std::vector<HardestCheck> expected;
    std::vector<int> members;
    while (!c->done()) {
      const std::vector<WorkUnit> units = c->TakeUnits();
      ASSERT_FALSE(units.empty());
      const Model model = c->model();
      if (c->phase() == Coordinator::Phase::kCertify) {
        std::vector<uint64_t> distinct;
        for (uint64_t m : c->population()) {
          if (std::find(distinct.begin(), distinct.end(), m) == distinct.end())
            distinct.push_back(m);
        }
        auto net = NetworkFromModel(model, c->layout());
        ASSERT_TRUE(net.ok());
        const WholeSpace& w = *c->whole_space();
        auto check = CheckHardest(
            c->layout(), w.masks, w.optima,
            EvaluateAll(c->layout(), *net, w.masks, 1, 500, nullptr), distinct);
        ASSERT_TRUE(check.ok());
        expected.push_back(*check);
        members.push_back(static_cast<int>(distinct.size()));
      }
      for (const WorkUnit& u : units) {
        ASSERT_TRUE(c->Complete(MustRun(runner, u, model)).ok());
      }
    }
    ASSERT_EQ(expected.size(), 4u);  // 0, 4, 8, 12
    ASSERT_EQ(c->curve().size(), 4u);
    for (size_t i = 0; i < expected.size(); ++i) {
      const CurvePoint& p = c->curve()[i];
      ASSERT_TRUE(p.has_worst1_scenarios());
      EXPECT_EQ(p.worst1_held(), expected[i].in_worst1());
      EXPECT_EQ(p.worst1_members(), members[i]);
      // ceil(48 / 100) = 1 scenario, plus every tie at its score.
      EXPECT_GE(p.worst1_scenarios(), 1);
      EXPECT_LE(p.worst1_held(), std::min(p.worst1_scenarios(), members[i]));
    }
    // Without the audit, no worst-1% figures.
    auto plain = RunJob(
        SmallJob(arm.mode,
                 absl::StrCat("eval { certify_every: 4 } ", arm.curriculum)),
        1, nullptr);
    ASSERT_TRUE(plain.ok());
    for (const CurvePoint& p : (*plain)->curve()) {
      EXPECT_FALSE(p.has_worst1_scenarios());
    }
  }
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST_F(AuditPhaseTest, WritesAuditCsvAndWorst1Csv) {
  const TempDir out("scoe-audit-csv-");
  ASSERT_TRUE(out.ok());
  auto job = RunJob(SmallJob("scoe", AuditAndCertify(8)), 2, nullptr);
  ASSERT_TRUE(job.ok()) << job.status();
  ASSERT_TRUE(WriteResults(**job, out.path()).ok());
  const std::vector<std::string> lines = absl::StrSplit(
      ReadAll(out.path() + "/audit.csv"), '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 1 + (*job)->audit().size());
  EXPECT_EQ(lines[0],
            "episodes,model_version,set,score,scenarios,k,spearman,"
            "top_overlap");
  for (size_t i = 1; i < lines.size(); ++i) {
    const AuditRow& r = (*job)->audit()[i - 1];
    const std::vector<std::string> cells = absl::StrSplit(lines[i], ',');
    ASSERT_EQ(cells.size(), 8u) << lines[i];
    EXPECT_EQ(cells[0], absl::StrCat(r.episodes()));
    EXPECT_EQ(cells[2], r.set());
    EXPECT_EQ(cells[3], r.score());
    EXPECT_EQ(cells[4], absl::StrCat(r.scenarios()));
    EXPECT_EQ(cells[6],
              r.has_spearman() ? absl::StrFormat("%.6f", r.spearman()) : "");
    EXPECT_EQ(cells[7], absl::StrFormat("%.6f", r.top_overlap()));
  }
  const std::vector<std::string> worst = absl::StrSplit(
      ReadAll(out.path() + "/worst1.csv"), '\n', absl::SkipEmpty());
  ASSERT_EQ(worst.size(), 4u);  // certified at 0, 8, 12
  EXPECT_EQ(worst[0],
            "episodes,model_version,worst1_scenarios,members,held,share");
  // Without the audit neither file is written.
  auto plain =
      RunJob(SmallJob("scoe", "eval { certify_every: 8 }"), 2, nullptr);
  ASSERT_TRUE(plain.ok());
  ASSERT_TRUE(WriteResults(**plain, out.path() + "/plain").ok());
  EXPECT_FALSE(std::ifstream(out.path() + "/plain/audit.csv").good());
  EXPECT_FALSE(std::ifstream(out.path() + "/plain/worst1.csv").good());
}

TEST_F(AuditPhaseTest, BadValuesAreRefusedByName) {
  const std::string range =
      "is out of range (allowed 0 = off, or a multiple of "
      "eval.snapshot_every 4 up to 10000000)";
  for (const std::string v : {"-4", "6", "20000000"}) {
    auto c = Coordinator::Create(
        SmallJob("scoe", absl::StrCat("eval { audit_every: ", v, " }")));
    ASSERT_FALSE(c.ok()) << v;
    EXPECT_THAT(c.status().message(),
                HasSubstr(absl::StrCat("eval.audit_every: ", v, " ", range)));
  }
  for (const std::string v : {"0", "1000001"}) {
    auto c = Coordinator::Create(SmallJob(
        "scoe", absl::StrCat("eval { audit_every: 4 audit_sample: ", v, " }")));
    ASSERT_FALSE(c.ok()) << v;
    EXPECT_THAT(c.status().message(),
                HasSubstr(absl::StrCat("eval.audit_sample: ", v,
                                       " is out of range (allowed 1 to "
                                       "1000000)")));
  }
  for (const std::string v : {"0", "1.5", "-0.1"}) {
    auto c = Coordinator::Create(SmallJob(
        "scoe",
        absl::StrCat("eval { audit_every: 4 audit_top_share: ", v, " }")));
    ASSERT_FALSE(c.ok()) << v;
    EXPECT_THAT(c.status().message(),
                HasSubstr(absl::StrCat("eval.audit_top_share: ", v,
                                       " is out of range (allowed more than "
                                       "0, up to 1)")));
  }
  // Off by default, and a resolved spec without it gains no audit fields.
  auto plain = ResolveJobSpec(SmallJob("scoe", ""));
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain->eval().has_audit_every());
  EXPECT_FALSE(plain->eval().has_audit_sample());
  EXPECT_FALSE(plain->eval().has_audit_top_share());
  auto on = ResolveJobSpec(SmallJob("scoe", "eval { audit_every: 4 }"));
  ASSERT_TRUE(on.ok());
  EXPECT_EQ(on->eval().audit_sample(), 1000);
  EXPECT_EQ(on->eval().audit_top_share(), 0.1);
  // A checkpoint in kAudit of a job that does not audit.
  auto job = MustCreateCoordinator(SmallJob("scoe", ""));
  JobCheckpoint cp;
  job->Save(&cp);
  cp.set_phase(static_cast<int>(Coordinator::Phase::kAudit));
  EXPECT_THAT(std::string(Coordinator::Restore(cp).status().message()),
              HasSubstr("checkpoint.phase: 8"));
}

}  // namespace
}  // namespace scoe
