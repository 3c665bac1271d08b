// Certify during training (eval.certify_every, the coordinator's kCertify
// phase): when it runs, that its figures are `scoe certify`'s for the model of
// the moment, that the job's bytes do not depend on the thread count or on a
// restore in the middle of a certification, that curve.csv gains its columns
// only when it is on, and that bad values are refused by name. Tiny jobs on
// the small layout (48 valid scenarios), the optima cache in a temporary
// directory.
#include <stdlib.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/eval/failure_atlas.h"
#include "common/evolution/coordinator.h"
#include "common/learner/dqn.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/coordinator_driving.h"
#include "tests/testing/small_job.h"
#include "tests/testing/small_layout.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::scoe::testing::MustCreateCoordinator;
using ::scoe::testing::MustRun;
using ::scoe::testing::Outcome;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// The small job (tests/testing/small_job.h), certified at 0, 8 and 12 (the
// last) in units of 5 scenarios (10 units) unless `extra` says otherwise.
JobSpec Job(const std::string& mode = "scoe",
            const std::string& extra = "eval { certify_every: 8 }") {
  return SmallJob(mode, extra);
}

class CertifyPhaseTest : public ::testing::Test {
 protected:
  // The coordinator keeps the optima in the user's cache: here, a fresh one.
  void SetUp() override {
    ASSERT_TRUE(cache_.ok()) << cache_.error();
    setenv("XDG_CACHE_HOME", cache_.path().c_str(), 1);
  }
  TempDir cache_{"scoe-certify-phase-"};
};

// The latest certification is kept whole (its figures and the failure atlas
// of common/eval/failure_atlas.h), agrees with its curve point, and survives
// a checkpoint.
TEST_F(CertifyPhaseTest, KeepsTheLatestReportWithItsFailureAtlas) {
  auto c = MustCreateCoordinator(Job("scoe"));
  EXPECT_EQ(c->last_certify().scenarios(), 0);
  Drive(*c);
  ASSERT_TRUE(c->done());
  const CertifyReport& r = c->last_certify();
  const CurvePoint& last = c->curve().back();
  EXPECT_EQ(r.scenarios(), 48);
  EXPECT_EQ(r.failed(), last.whole_space_failed());
  EXPECT_DOUBLE_EQ(r.success_rate(), last.whole_space_success_rate());
  EXPECT_EQ(r.model_version(), c->model_version());
  EXPECT_EQ(r.model_episodes(), 12);
  const FailureAtlas& a = r.atlas();
  EXPECT_EQ(a.failed(), r.failed());
  EXPECT_EQ(a.rows(), 3);
  EXPECT_EQ(a.cols(), 5);
  ASSERT_EQ(a.obstacle_counts_size(), 15);
  int obstacles = 0;
  for (const int n : a.obstacle_counts()) obstacles += n;
  EXPECT_EQ(obstacles, 2 * r.failed());  // two obstacles per scenario
  EXPECT_EQ(a.worst_size(), std::min(r.failed(), kAtlasWorst));
  for (const AtlasFailure& f : a.worst()) {
    EXPECT_FALSE(f.scenario().success());
    // Its id is its position in the whole space.
    ASSERT_TRUE(f.scenario().has_id());
    uint64_t mask = 0;
    for (const int cell : f.obstacles()) mask |= uint64_t{1} << cell;
    EXPECT_EQ(c->whole_space()->masks[f.scenario().id()], mask);
  }
  JobCheckpoint cp;
  c->Save(&cp);
  auto back = Coordinator::Restore(cp);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ((*back)->last_certify().SerializeAsString(), r.SerializeAsString());
}

TEST_F(CertifyPhaseTest, CertifiesAfterTheSnapshotsAtMultiplesAndTheLast) {
  for (const std::string mode : {"scoe", "random"}) {
    SCOPED_TRACE(mode);
    auto c = MustCreateCoordinator(Job(mode));
    ASSERT_NE(c->whole_space(), nullptr);
    ASSERT_EQ(c->whole_space()->masks.size(), 48u);
    std::vector<std::string> phases;
    // At each certify phase: what `scoe certify` says of the model.
    std::vector<CertifyReport> expected;
    UnitRunner runner;
    while (!c->done()) {
      const std::vector<WorkUnit> units = c->TakeUnits();
      ASSERT_FALSE(units.empty());
      phases.push_back(
          absl::StrCat(Coordinator::PhaseName(c->phase()), "@", c->episodes()));
      const Model model = c->model();
      if (c->phase() == Coordinator::Phase::kCertify) {
        EXPECT_EQ(units.size(), 10u);  // 48 scenarios in units of 5
        auto net = NetworkFromModel(model, c->layout());
        ASSERT_TRUE(net.ok());
        const WholeSpace& w = *c->whole_space();
        expected.push_back(BuildReport(
            c->layout(), w.masks, w.optima,
            EvaluateAll(c->layout(), *net, w.masks, 1, 500, nullptr), 0));
      }
      for (const WorkUnit& u : units) {
        ASSERT_TRUE(c->Complete(MustRun(runner, u, model)).ok());
      }
    }
    std::vector<std::string> certified;
    for (size_t i = 0; i < phases.size(); ++i) {
      if (absl::StartsWith(phases[i], "certify")) {
        certified.push_back(phases[i]);
        EXPECT_THAT(phases[i - 1], HasSubstr("snapshot"));
      }
    }
    EXPECT_THAT(certified, ElementsAre("certify@0", "certify@8", "certify@12"));
    ASSERT_EQ(c->curve().size(), 4u);
    std::vector<int64_t> with;
    for (const CurvePoint& p : c->curve()) {
      EXPECT_EQ(p.has_whole_space_failed(), p.has_whole_space_success_rate());
      if (p.has_whole_space_success_rate()) with.push_back(p.episodes());
    }
    EXPECT_THAT(with, ElementsAre(0, 8, 12));
    for (size_t k = 0; k < expected.size(); ++k) {
      const CurvePoint& p = c->curve()[k == 0 ? 0 : k + 1];
      const CertifyReport& r = expected[k];
      EXPECT_EQ(p.whole_space_success_rate(), r.success_rate());
      EXPECT_EQ(p.whole_space_failed(), r.failed());
      EXPECT_EQ(p.whole_space_mean_score(), r.score().mean());
      EXPECT_EQ(p.whole_space_mean_gap(), r.gap().mean());
      EXPECT_EQ(p.whole_space_loop_cuts(), r.loop_cuts());
      EXPECT_GE(p.whole_space_seconds(), 0);
    }
    // The trained model is not the untrained one: the figures moved.
    EXPECT_NE(expected.front().score().mean(), expected.back().score().mean());
    // Certify units are not test-set or GA evaluations.
    auto plain = MustCreateCoordinator(Job(mode, ""));
    Drive(*plain);
    EXPECT_EQ(c->time().evaluations(), plain->time().evaluations());
  }
}

TEST_F(CertifyPhaseTest, SameBytesOnOneOrThreeThreadsAndAfterARestore) {
  const JobSpec spec = Job();
  auto one = RunJob(spec, 1, nullptr);
  ASSERT_TRUE(one.ok()) << one.status();
  auto three = RunJob(spec, 3, nullptr);
  ASSERT_TRUE(three.ok()) << three.status();
  const std::string expected = Outcome(**one);
  EXPECT_EQ(Outcome(**three), expected);
  // Restores in the middle of each certify phase (0, 3 or 9 of its 10 units
  // completed) and right at its start.
  std::vector<std::string> phases;
  auto ref = MustCreateCoordinator(spec);
  Drive(*ref, &phases);
  EXPECT_EQ(Outcome(*ref), expected);
  int restores = 0;
  for (size_t stop = 0; stop < phases.size(); ++stop) {
    if (phases[stop] != "certify") continue;
    for (int completed : {0, 3, 9}) {
      SCOPED_TRACE(absl::StrCat("batch ", stop, ", ", completed, " done"));
      auto restored =
          FinishAfterARestore(spec, static_cast<int>(stop),
                              Coordinator::Phase::kCertify, completed);
      ASSERT_NE(restored, nullptr);
      EXPECT_EQ(Outcome(*restored), expected);
      ++restores;
    }
  }
  EXPECT_EQ(restores, 9);  // three certify phases
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A results file without its wall-clock figures: curve.csv's train_seconds
// and whole_space_seconds columns, summary.txt's *_seconds lines.
std::string WithoutWallClock(const std::string& name, const std::string& text) {
  std::vector<std::string> out;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    if (name == "summary.txt" && absl::StrContains(line, "_seconds")) continue;
    if (name == "curve.csv") {
      std::vector<std::string> cells = absl::StrSplit(line, ',');
      if (cells.size() == 14) cells.pop_back();
      if (cells.size() > 1) cells.erase(cells.begin() + 1);
      out.push_back(absl::StrJoin(cells, ","));
      continue;
    }
    out.push_back(std::string(line));
  }
  return absl::StrJoin(out, "\n");
}

const char* const kResultFiles[] = {
    "curve.csv",       "rounds.csv", "train.csv",  "hardest.csv", "hardest.txt",
    "suite.textproto", "model.pb",   "learner.pb", "summary.txt"};

TEST_F(CertifyPhaseTest, ZeroIsOffAndLeavesTheResultsUnchanged) {
  const TempDir out("scoe-certify-off-");
  ASSERT_TRUE(out.ok());
  auto unset = RunJob(Job("scoe", ""), 2, nullptr);
  auto zero = RunJob(Job("scoe", "eval { certify_every: 0 }"), 2, nullptr);
  ASSERT_TRUE(unset.ok() && zero.ok());
  EXPECT_EQ((*zero)->whole_space(), nullptr);
  ASSERT_TRUE(WriteResults(**unset, out.path() + "/unset").ok());
  ASSERT_TRUE(WriteResults(**zero, out.path() + "/zero").ok());
  for (const char* f : kResultFiles) {
    SCOPED_TRACE(f);
    const std::string a = ReadAll(out.path() + "/unset/" + f);
    ASSERT_FALSE(a.empty());
    EXPECT_EQ(WithoutWallClock(f, ReadAll(out.path() + "/zero/" + f)),
              WithoutWallClock(f, a));
  }
  EXPECT_TRUE(absl::StartsWith(
      ReadAll(out.path() + "/unset/curve.csv"),
      "episodes,train_seconds,mean_score,success_rate,mean_gap,model_version,"
      "distinct,mean_distance\n"));
}

TEST_F(CertifyPhaseTest, CurveCsvGainsTheWholeSpaceColumnsLast) {
  const TempDir out("scoe-certify-csv-");
  ASSERT_TRUE(out.ok());
  auto job = RunJob(Job(), 2, nullptr);
  ASSERT_TRUE(job.ok()) << job.status();
  ASSERT_TRUE(WriteResults(**job, out.path()).ok());
  const std::vector<std::string> lines = absl::StrSplit(
      ReadAll(out.path() + "/curve.csv"), '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(lines[0],
            "episodes,train_seconds,mean_score,success_rate,mean_gap,"
            "model_version,distinct,mean_distance,whole_space_success_rate,"
            "whole_space_failed,whole_space_mean_score,whole_space_mean_gap,"
            "whole_space_loop_cuts,whole_space_seconds");
  EXPECT_TRUE(absl::EndsWith(lines[2], ",nan,nan,nan,nan,nan,nan"));  // 4
  for (int row : {1, 3, 4}) {
    const CurvePoint& p = (*job)->curve()[row - 1];
    const std::vector<std::string> cells = absl::StrSplit(lines[row], ',');
    ASSERT_EQ(cells.size(), 14u);
    EXPECT_EQ(cells[8], absl::StrFormat("%.6f", p.whole_space_success_rate()));
    EXPECT_EQ(cells[9], absl::StrCat(p.whole_space_failed()));
    EXPECT_EQ(cells[12], absl::StrCat(p.whole_space_loop_cuts()));
  }
  // The same bytes with one thread, wall-clock columns aside.
  auto again = RunJob(Job(), 1, nullptr);
  ASSERT_TRUE(again.ok());
  ASSERT_TRUE(WriteResults(**again, out.path() + "/again").ok());
  for (const char* f : kResultFiles) {
    SCOPED_TRACE(f);
    EXPECT_EQ(WithoutWallClock(f, ReadAll(out.path() + "/again/" + f)),
              WithoutWallClock(f, ReadAll(out.path() + "/" + f)));
  }
}

TEST_F(CertifyPhaseTest, BadValuesAreRefusedByName) {
  const std::string range =
      "is out of range (allowed 0 = off, or a multiple of "
      "eval.snapshot_every 4 up to 10000000)";
  for (const std::string v : {"-4", "6", "20000000"}) {
    auto c = Coordinator::Create(
        Job("scoe", absl::StrCat("eval { certify_every: ", v, " }")));
    ASSERT_FALSE(c.ok()) << v;
    EXPECT_THAT(c.status().message(),
                HasSubstr(absl::StrCat("eval.certify_every: ", v, " ", range)));
  }
  for (const std::string v : {"0", "100001"}) {
    auto c = Coordinator::Create(
        Job("scoe", absl::StrCat("eval { certify_unit_size: ", v, " }")));
    ASSERT_FALSE(c.ok()) << v;
    EXPECT_THAT(c.status().message(),
                HasSubstr(absl::StrCat("eval.certify_unit_size: ", v,
                                       " is out of range (allowed 1 to "
                                       "100000)")));
  }
  // A space too large to hold whole: 8 obstacles on 7x8.
  JobSpec spec = Job("scoe", "eval { certify_every: 4 }");
  spec.mutable_layout()->set_rows(7);
  spec.mutable_layout()->set_cols(8);
  spec.mutable_layout()->set_num_obstacles(8);
  auto c = Coordinator::Create(spec);
  ASSERT_FALSE(c.ok());
  EXPECT_THAT(c.status().message(),
              HasSubstr("eval.certify_every: the layout has 752538150 "
                        "obstacle sets to check"));
  // A checkpoint in kCertify of a job that does not certify.
  auto plain = MustCreateCoordinator(Job("scoe", ""));
  JobCheckpoint cp;
  plain->Save(&cp);
  cp.set_phase(static_cast<int>(Coordinator::Phase::kCertify));
  EXPECT_THAT(std::string(Coordinator::Restore(cp).status().message()),
              HasSubstr("checkpoint.phase: 7"));
}

}  // namespace
}  // namespace scoe
