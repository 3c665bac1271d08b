// Sweep files (common/experiment/sweep.h, common/experiment/sweep_results.h):
// expansion order, field paths and value types, job and sweep ids (with golden
// values, so an accidental change of naming is caught), every refusal, and the
// sweep's results directory helpers.
#include "common/experiment/sweep.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/content_hash.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/evolution/job_spec.h"
#include "common/experiment/sweep_results.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

SweepSpec Sweep(const std::string& text) {
  SweepSpec s;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  return s;
}

ExpandedSweep Expand(const std::string& text) {
  auto e = ExpandSweep(Sweep(text));
  EXPECT_TRUE(e.ok()) << e.status() << "\n" << text;
  return e.ok() ? *e : ExpandedSweep();
}

std::string ExpandError(const std::string& text, int max_jobs = kMaxSweepJobs) {
  auto e = ExpandSweep(Sweep(text), max_jobs);
  EXPECT_FALSE(e.ok()) << "accepted: " << text;
  if (!e.ok()) {
    EXPECT_EQ(e.status().code(), absl::StatusCode::kInvalidArgument);
  }
  return e.ok() ? "" : std::string(e.status().message());
}

std::vector<std::string> Labels(const ExpandedSweep& e) {
  std::vector<std::string> out;
  for (const SweepJob& j : e.jobs) out.push_back(j.label);
  return out;
}

constexpr char kModeSeed[] = R"(
name: "fig456"
base { preset: "quick" episodes: 40 }
axes { field: "mode" values: ["scoe", "random"] }
axes { field: "seed" range { from: 1 to: 3 } }
)";

TEST(SweepTest, ProductOrderFirstAxisSlowest) {
  const ExpandedSweep e = Expand(kModeSeed);
  EXPECT_THAT(e.fields, ElementsAre("mode", "seed"));
  EXPECT_THAT(Labels(e),
              ElementsAre("mode=scoe,seed=1", "mode=scoe,seed=2",
                          "mode=scoe,seed=3", "mode=random,seed=1",
                          "mode=random,seed=2", "mode=random,seed=3"));
  ASSERT_EQ(e.jobs.size(), 6u);
  EXPECT_THAT(e.jobs[4].values, ElementsAre("random", "2"));
}

TEST(SweepTest, EachJobIsTheBaseWithItsValuesResolved) {
  const ExpandedSweep e = Expand(kModeSeed);
  for (const SweepJob& j : e.jobs) {
    SCOPED_TRACE(j.label);
    JobSpec manual;
    manual.set_preset("quick");
    manual.set_episodes(40);
    manual.set_mode(j.values[0]);
    manual.set_seed(std::stoull(j.values[1]));
    manual.set_name("fig456 " + j.label);
    auto resolved = ResolveJobSpec(manual);
    ASSERT_TRUE(resolved.ok());
    EXPECT_TRUE(
        google::protobuf::util::MessageDifferencer::Equals(*resolved, j.spec));
    // Resolving again changes nothing (what the server and a restart do).
    auto again = ResolveJobSpec(j.spec);
    ASSERT_TRUE(again.ok());
    EXPECT_TRUE(
        google::protobuf::util::MessageDifferencer::Equals(*again, j.spec));
  }
}

TEST(SweepTest, FieldPathsOfEveryType) {
  const ExpandedSweep e = Expand(R"(
base { preset: "quick" }
axes { field: "ga.mu" values: ["10", "20"] }
axes { field: "dqn.learning_rate" values: ["5e-4", "0.001"] }
axes { field: "eval.test_seed" values: ["18446744073709551615"] }
axes { field: "ga.distinct" values: ["false"] }
axes { field: "dqn.network.padding" values: ["same"] }
axes { field: "preset" values: ["quick"] }
axes { field: "ga.migration_rate" values: ["0.1"] }
)");
  ASSERT_EQ(e.jobs.size(), 4u);
  const JobSpec& s = e.jobs[1].spec;
  EXPECT_EQ(s.ga().mu(), 10);
  EXPECT_EQ(s.ga().lambda(), 10);  // follows mu, as in a config file
  EXPECT_FLOAT_EQ(s.dqn().learning_rate(), 0.001f);
  EXPECT_EQ(s.eval().test_seed(), 18446744073709551615ull);
  EXPECT_FALSE(s.ga().distinct());
  EXPECT_EQ(s.dqn().network().padding(), "same");
  EXPECT_DOUBLE_EQ(s.ga().migration_rate(), 0.1);
  // Canonical value text: the shortest that reads back to the same value.
  EXPECT_THAT(e.jobs[0].values,
              ElementsAre("10", "0.0005", "18446744073709551615", "false",
                          "same", "quick", "0.1"));
  EXPECT_EQ(e.jobs[3].label,
            "ga.mu=20,dqn.learning_rate=0.001,eval.test_seed="
            "18446744073709551615,ga.distinct=false,dqn.network.padding=same,"
            "preset=quick,ga.migration_rate=0.1");
}

TEST(SweepTest, LayoutAxisChangesTheShippedLayout) {
  const ExpandedSweep e = Expand(R"(
base { preset: "quick" }
axes { field: "layout.max_steps" values: ["100", "200"] }
)");
  ASSERT_EQ(e.jobs.size(), 2u);
  EXPECT_EQ(e.jobs[0].spec.layout().max_steps(), 100);
  EXPECT_EQ(e.jobs[1].spec.layout().max_steps(), 200);
  EXPECT_EQ(e.jobs[0].spec.layout().workstations_size(),
            DefaultLayout().source.workstations_size());
}

TEST(SweepTest, RangesWithAStep) {
  const ExpandedSweep e = Expand(R"(
axes { field: "ga.generations" range { from: 0 to: 25 step: 10 } }
)");
  EXPECT_THAT(Labels(e), ElementsAre("ga.generations=0", "ga.generations=10",
                                     "ga.generations=20"));
  // Unset preset: standard, as for `scoe run`.
  EXPECT_EQ(e.jobs[0].spec.preset(), "standard");
}

TEST(SweepTest, NamesAJobAfterTheSweepUnlessTheBaseHasOne) {
  EXPECT_EQ(Expand(kModeSeed).jobs[0].spec.name(), "fig456 mode=scoe,seed=1");
  EXPECT_EQ(
      Expand(R"(axes { field: "seed" values: ["4"] })").jobs[0].spec.name(),
      "seed=4");
  EXPECT_EQ(
      Expand(R"(base { name: "mine" } axes { field: "seed" values: ["4"] })")
          .jobs[0]
          .spec.name(),
      "mine");
}

TEST(SweepTest, LabelsEscapeEveryUnsafeByte) {
  EXPECT_EQ(SweepLabel({"name", "seed"}, {"a b/c%=,\xc3\xa9", "1"}),
            "name=a%20b%2Fc%25%3D%2C%C3%A9,seed=1");
  EXPECT_EQ(SweepLabel({"mode"}, {"scoe.v2_x+y-z"}), "mode=scoe.v2_x+y-z");
}

// Golden names: these change only when the naming scheme, the job spec's
// resolution (presets, defaults) or the shipped layout changes, and each of
// those changes what a job computes.
TEST(SweepTest, GoldenIds) {
  EXPECT_EQ(Sha256Hex("abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  const ExpandedSweep e = Expand(kModeSeed);
  ASSERT_EQ(e.jobs.size(), 6u);
  EXPECT_EQ(e.id, "s515cb3ef2ab119af");
  EXPECT_EQ(e.jobs[0].id, "15411149d7f1e790");
  EXPECT_EQ(e.jobs[5].id, "1f6460ac875356f0");
  // The id is the documented hash of the documented bytes.
  for (const SweepJob& j : e.jobs) {
    EXPECT_EQ(j.id, Sha256Hex(JobIdentityBytes(j.spec)).substr(0, 16));
  }
  std::string lines;
  for (const SweepJob& j : e.jobs)
    absl::StrAppend(&lines, j.label, " ", j.id, "\n");
  EXPECT_EQ(e.id, "s" + Sha256Hex(lines).substr(0, 16));
}

TEST(SweepTest, IdsIgnoreNamesAndFollowTheComputation) {
  const ExpandedSweep a = Expand(kModeSeed);
  std::string renamed = kModeSeed;
  renamed.replace(renamed.find("fig456"), 6, "other");
  const ExpandedSweep b = Expand(renamed);
  EXPECT_EQ(a.id, b.id);
  for (size_t i = 0; i < a.jobs.size(); ++i) {
    EXPECT_EQ(a.jobs[i].id, b.jobs[i].id);
    EXPECT_NE(a.jobs[i].spec.name(), b.jobs[i].spec.name());
  }
  // One episode more is another computation: every id changes.
  std::string longer = kModeSeed;
  longer.replace(longer.find("episodes: 40"), 12, "episodes: 41");
  const ExpandedSweep c = Expand(longer);
  EXPECT_NE(a.id, c.id);
  for (size_t i = 0; i < a.jobs.size(); ++i)
    EXPECT_NE(a.jobs[i].id, c.jobs[i].id);
  // A job has the same id in any sweep it is part of.
  const ExpandedSweep d = Expand(R"(
name: "fig456"
base { preset: "quick" episodes: 40 mode: "random" }
axes { field: "seed" values: ["2"] }
)");
  EXPECT_EQ(d.jobs[0].id, a.jobs[4].id);
}

TEST(SweepTest, RefusesBadSweepFiles) {
  struct Case {
    std::string text, error;
  };
  const std::vector<Case> cases = {
      {"base { preset: 'quick' }", "a sweep needs at least one axis"},
      {"axes { field: '' values: ['1'] }", "axis 1: `field` is empty"},
      {"axes { field: 'nope' values: ['1'] }",
       "axis nope: JobSpec has no field 'nope' (fields: name, mode, seed"},
      {"axes { field: 'ga.mux' values: ['1'] }",
       "axis ga.mux: ga has no field 'mux' (fields: mu, lambda"},
      {"axes { field: 'ga' values: ['1'] }",
       "axis ga: ga is a message; name one of its fields"},
      {"axes { field: 'seed.x' values: ['1'] }",
       "axis seed.x: seed is not a message"},
      {"axes { field: 'layout.workstations' values: ['1'] }",
       "layout.workstations is a repeated field"},
      {"axes { field: 'ga.mu' values: ['ten'] }",
       "axis ga.mu: 'ten' is not an integer (allowed -2147483648 to "
       "2147483647)"},
      {"axes { field: 'ga.mu' values: ['3000000000'] }",
       "axis ga.mu: 3000000000 is out of range"},
      {"axes { field: 'seed' values: ['-1'] }",
       "axis seed: -1 is out of range (allowed 0 to 18446744073709551615)"},
      {"axes { field: 'dqn.learning_rate' values: ['fast'] }",
       "axis dqn.learning_rate: 'fast' is not a number"},
      {"axes { field: 'ga.mutation_rate' values: ['nan'] }",
       "axis ga.mutation_rate: nan is out of range"},
      {"axes { field: 'ga.distinct' values: ['yes'] }",
       "axis ga.distinct: 'yes' is not a bool (allowed true, false)"},
      {"axes { field: 'seed' }", "axis seed: no values"},
      {"axes { field: 'seed' range { from: 5 to: 1 } }",
       "axis seed: range 5..1 is empty"},
      {"axes { field: 'seed' range { from: 1 to: 5 step: 0 } }",
       "axis seed: range step 0 is out of range"},
      {"axes { field: 'seed' values: ['1'] range { from: 1 to: 2 } }",
       "axis seed: give `values` or `range`, not both"},
      {"axes { field: 'dqn.learning_rate' range { from: 1 to: 2 } }",
       "axis dqn.learning_rate: a range needs an integer field "
       "(dqn.learning_rate is float)"},
      {"axes { field: 'seed' values: ['1'] } axes { field: 'mode' values: "
       "['scoe'] } axes { field: 'seed' values: ['2'] }",
       "axis seed: the field is already axis 1"},
      {"axes { field: 'seed' values: ['1', '2', '01'] }",
       "axis seed: the value '01' repeats '1'"},
      {"axes { field: 'dqn.learning_rate' values: ['0.001', '1e-3'] }",
       "the value '1e-3' repeats '0.001'"},
      {"axes { field: 'seed' range { from: 1 to: 1001 } }",
       "axis seed: range 1..1001 has 1001 values (a sweep has at most 1000 "
       "jobs)"},
      {"axes { field: 'seed' range { from: -9223372036854775808 to: "
       "9223372036854775807 } }",
       "has 18446744073709551616 values"},
      {"axes { field: 'seed' range { from: 1 to: 40 } } axes { field: "
       "'ga.mu' range { from: 10 to: 39 } }",
       "the axes give 1200 jobs (40 x 30); a sweep has at most 1000"},
      {"axes { field: 'ga.mu' values: ['10', '1'] }",
       "job 2 of 2 (ga.mu=1): ga.mu: 1 is out of range (allowed 2 to "
       "100000)"},
      {"axes { field: 'mode' values: ['scoe', 'evolve'] }",
       "job 2 of 2 (mode=evolve): mode: 'evolve' (allowed: scoe, random, "
       "certify)"},
      {"axes { field: 'preset' values: ['quick', 'fastest'] }",
       "job 2 of 2 (preset=fastest): unknown preset 'fastest'"},
      {"axes { field: 'preset' values: ['standard', ''] }",
       "job 2 of 2 (preset=) and job 1 (preset=standard) resolve to the same "
       "spec"},
      {"axes { field: 'name' values: ['a', 'b'] }", "resolve to the same spec"},
      {"axes { field: 'mode' values: ['" + std::string(300, 'x') + "'] }",
       "its label is 305 bytes (at most 200"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    EXPECT_THAT(ExpandError(c.text), HasSubstr(c.error));
  }
  std::string many;
  for (int i = 0; i < 17; ++i) many += "axes { field: 'seed' values: ['1'] } ";
  EXPECT_THAT(ExpandError(many),
              HasSubstr("the sweep has 17 axes (at most 16)"));
  // The cap is a parameter (the fuzz target keeps inputs fast with it).
  EXPECT_THAT(ExpandError("axes { field: 'seed' range { from: 1 to: 3 } }", 2),
              HasSubstr("has 3 values (a sweep has at most 2 jobs)"));
}

TEST(SweepTest, ShippedSweepFilesExpand) {
  struct Shipped {
    std::string file;
    size_t jobs;
    std::string first_label;
  };
  for (const auto& [file, jobs, first_label] :
       std::vector<Shipped>{{"example", 6, "mode=scoe,seed=1"},
                            {"fig456", 10, "mode=scoe,seed=1"},
                            {"search-quick-base", 10, "mode=scoe,seed=1"},
                            {"search-quick-variant", 5, "seed=1"}}) {
    SCOPED_TRACE(file);
    auto spec = ReadSweepSpec(absl::StrCat(
        SCOE_SOURCE_DIR,
        file.rfind("search-", 0) == 0 ? "/experiments/search/" : "/sweeps/",
        file, ".textproto"));
    ASSERT_TRUE(spec.ok()) << spec.status();
    auto e = ExpandSweep(*spec);
    ASSERT_TRUE(e.ok()) << e.status();
    EXPECT_EQ(e->jobs.size(), jobs);
    EXPECT_EQ(e->jobs[0].label, first_label);
  }
}

// The `certified` preset is exactly the counterexample arm of the
// experiment that chose it (experiments/certified/certified.textproto, its
// jobs with curriculum.kind counterexample), seed for seed, but for the
// preset's name and the job's name.
TEST(SweepTest, CertifiedIsTheExperimentsBestArm) {
  auto sweep = ReadSweepSpec(absl::StrCat(
      SCOE_SOURCE_DIR, "/experiments/certified/certified.textproto"));
  ASSERT_TRUE(sweep.ok()) << sweep.status();
  auto e = ExpandSweep(*sweep);
  ASSERT_TRUE(e.ok()) << e.status();
  int arms = 0;
  for (const SweepJob& job : e->jobs) {
    if (job.spec.curriculum().kind() != "counterexample") continue;
    SCOPED_TRACE(job.label);
    ++arms;
    JobSpec overrides;
    overrides.set_preset("certified");
    overrides.set_seed(job.spec.seed());
    auto preset = ResolveJobSpec(overrides);
    ASSERT_TRUE(preset.ok()) << preset.status();
    JobSpec a = *preset, b = job.spec;
    EXPECT_EQ(a.preset(), "certified");
    a.clear_preset();
    b.clear_preset();
    b.clear_name();  // the sweep names its jobs
    EXPECT_TRUE(google::protobuf::util::MessageDifferencer::Equals(a, b))
        << a.DebugString() << "\nvs\n"
        << b.DebugString();
  }
  EXPECT_EQ(arms, 5);
}

TEST(SweepTest, ReadSweepSpecNamesTheFile) {
  auto r = ReadSweepSpec("/nonexistent/sweep.textproto");
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()),
              HasSubstr("/nonexistent/sweep.textproto"));
}

class SweepResultsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    dir_ = tmp_.path();
  }
  // A results directory with every file WriteResults writes (contents
  // made up) for `spec`.
  void FakeResults(const std::string& dir, const JobSpec& spec,
                   const std::string& summary) {
    ASSERT_EQ(::mkdir(dir.c_str(), 0755), 0);
    ASSERT_TRUE(
        WriteFileAtomic(dir + "/spec.textproto", ToTextProto(spec)).ok());
    for (const char* f :
         {"curve.csv", "train.csv", "hardest.csv", "hardest.txt", "model.pb",
          "learner.pb", "suite.textproto"}) {
      ASSERT_TRUE(WriteFileAtomic(dir + "/" + f, "x").ok());
    }
    ASSERT_TRUE(WriteFileAtomic(dir + "/summary.txt", summary).ok());
  }
  TempDir tmp_{"scoe-sweep-test-"};
  std::string dir_;
};

TEST_F(SweepResultsTest, CompleteOnlyWithEveryFileAndTheSameJob) {
  const ExpandedSweep e = Expand(kModeSeed);
  const SweepJob& job = e.jobs[0];
  const std::string d = dir_ + "/" + job.label;
  EXPECT_FALSE(*HasCompleteResults(d, job.id));  // missing
  FakeResults(d, job.spec, "episodes 40\n");
  EXPECT_TRUE(*HasCompleteResults(d, job.id));
  ::unlink((d + "/model.pb").c_str());
  EXPECT_FALSE(*HasCompleteResults(d, job.id));  // interrupted
  auto other = HasCompleteResults(d, e.jobs[1].id);
  ASSERT_FALSE(other.ok());
  EXPECT_EQ(other.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_THAT(std::string(other.status().message()),
              HasSubstr("holds the results of another job"));
}

TEST_F(SweepResultsTest, CsvHasOneRowPerJobWithTheSummaryFigures) {
  const ExpandedSweep e = Expand(kModeSeed);
  FakeResults(dir_ + "/a", e.jobs[0].spec,
              "mode scoe\nseed 1\nepisodes 40\nfinal_mean_score -12.500\n"
              "final_success_rate 0.2500\nfinal_mean_gap 300.000\n"
              "train_seconds 1.500\nreevaluate_seconds 0.100\n"
              "generation_seconds 0.200\nsnapshot_seconds 0.300\n"
              "evaluations 99\ncache_hits 7\nloop_cuts 3\ngenerations 6\n");
  auto csv = SweepCsv({"mode", "seed"},
                      {{{"scoe", "1"}, "abc", "succeeded", dir_ + "/a"},
                       {{"a,\"b", "2"}, "def", "queued", dir_ + "/b"}});
  ASSERT_TRUE(csv.ok()) << csv.status();
  EXPECT_EQ(*csv,
            "mode,seed,job_id,state,episodes,final_mean_score,final_success_"
            "rate,final_mean_gap,train_seconds,reevaluate_seconds,generation_"
            "seconds,snapshot_seconds,evaluations,cache_hits,generations\n"
            "scoe,1,abc,succeeded,40,-12.500,0.2500,300.000,1.500,0.100,0.200,"
            "0.300,99,7,6\n"
            "\"a,\"\"b\",2,def,queued,,,,,,,,,,,\n");
}

}  // namespace
}  // namespace scoe
