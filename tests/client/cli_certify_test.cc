// `scoe certify` end to end: the real binary on a small layout and a briefly
// trained model (seconds, not minutes). Its JSON report equals what the
// library computes the slow way; the optima cache is written, reused, and
// rebuilt when corrupt; hardest.csv is ranked; bad input exits 2 with a
// message naming the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/solver.h"
#include "common/eval/certify.h"
#include "common/learner/dqn.h"
#include "google/protobuf/util/json_util.h"
#include "proto/certify.pb.h"
#include "tests/testing/cli_run.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

using cli_test::Result;
using cli_test::RunScoe;
using cli_test::TempPath;
using cli_test::WriteFile;
using ::testing::HasSubstr;
using ::testing::Not;

class CliCertifyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(TempPath("certify"));
    std::filesystem::create_directories(*dir_);
    WriteFile(Path("layout.textproto"), kSmallLayout);
    WriteFile(Path("dqn.textproto"), kSmallFastOverrides);
    const Result r =
        RunScoe({"train", "--layout", Path("layout.textproto"), "--preset",
                 "fast", "--config", Path("dqn.textproto"), "--episodes", "300",
                 "--seed", "3", "--out", Path("model.pb")});
    ASSERT_EQ(r.code, 0) << r.err;
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::string Path(const std::string& name) {
    return absl::StrCat(*dir_, "/", name);
  }
  static std::string* dir_;
};
std::string* CliCertifyTest::dir_ = nullptr;

CertifyReport ParseReport(const Result& r) {
  CertifyReport report;
  const auto s = google::protobuf::util::JsonStringToMessage(r.out, &report);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\n" << r.out << "\n" << r.err;
  return report;
}

TEST_F(CliCertifyTest, JsonEqualsTheLibraryAndTheCacheIsReused) {
  const std::string cache = Path("cache");
  const std::vector<std::string> cmd = {
      "certify", "--model", Path("model.pb"), "--json",
      "--worst", "5",       "--cache-dir",    cache};
  const Result first = RunScoe(cmd);
  ASSERT_EQ(first.code, 0) << first.err;
  EXPECT_THAT(first.err, HasSubstr("no optima cached for this layout yet"));
  const CertifyReport r = ParseReport(first);

  // The slow way, from the same model file.
  Model model;
  ASSERT_TRUE(ReadBinaryProto(Path("model.pb"), &model).ok());
  auto layout = LayoutFromProto(model.layout());
  ASSERT_TRUE(layout.ok());
  auto net = NetworkFromModel(model, *layout);
  ASSERT_TRUE(net.ok());
  const std::vector<uint64_t> masks = ScenarioSpace(*layout).EnumerateMasks();
  Solver solver(*layout);
  std::vector<int> optima;
  std::vector<EpisodeOutcome> outcomes;
  int successes = 0;
  double score_sum = 0;
  for (uint64_t m : masks) {
    optima.push_back(*solver.OptimalScore(ScenarioFromMask(m)));
    outcomes.push_back(EvaluateOne(*net, *layout, m));
    successes += outcomes.back().success;
    score_sum += outcomes.back().score;
  }
  EXPECT_EQ(r.scenarios(), 48);
  EXPECT_EQ(r.successes(), successes);
  EXPECT_EQ(r.failed(), 48 - successes);
  EXPECT_NEAR(r.score().mean(), score_sum / 48, 1e-9);
  EXPECT_EQ(r.model_episodes(), 300);
  const ScenarioIndex index = ScenarioIndex::FromEnumeration(*layout, masks);
  const CertifyReport expected =
      BuildReport(*layout, masks, optima, outcomes, 5, &index);
  EXPECT_EQ(r.score().DebugString(), expected.score().DebugString());
  EXPECT_EQ(r.gap().DebugString(), expected.gap().DebugString());
  ASSERT_EQ(r.worst_size(), 5);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(r.worst(k).DebugString(), expected.worst(k).DebugString()) << k;
    // Each carries its scenario id: its position in the enumeration.
    ASSERT_TRUE(r.worst(k).has_id()) << k;
    EXPECT_EQ(FormatScenario(*layout, ScenarioFromMask(masks[r.worst(k).id()])),
              r.worst(k).scenario());
  }
  EXPECT_THAT(first.out, HasSubstr("\"id\": "));
  EXPECT_THAT(r.timing().optima_source(), HasSubstr("saved to " + cache));

  // Second run: the optima come from the cache, the figures are the same.
  const Result second = RunScoe(cmd);
  ASSERT_EQ(second.code, 0) << second.err;
  EXPECT_EQ(second.err, "");
  const CertifyReport again = ParseReport(second);
  EXPECT_THAT(again.timing().optima_source(), HasSubstr("the cache " + cache));
  EXPECT_EQ(again.score().DebugString(), r.score().DebugString());
  EXPECT_EQ(again.gap().DebugString(), r.gap().DebugString());

  // A corrupt cache file is reported and rebuilt.
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(cache)) {
    files.push_back(e.path().string());
  }
  ASSERT_EQ(files.size(), 1u);
  WriteFile(files[0], "not a cache");
  const Result third = RunScoe(cmd);
  ASSERT_EQ(third.code, 0) << third.err;
  EXPECT_THAT(third.err, HasSubstr(files[0]));
  EXPECT_THAT(third.err, HasSubstr("computing the optima again"));
  EXPECT_EQ(ParseReport(third).gap().DebugString(), r.gap().DebugString());
  EXPECT_THAT(ParseReport(RunScoe(cmd)).timing().optima_source(),
              HasSubstr("the cache"));

  // --no-cache neither reads nor writes it.
  const std::string unused = Path("unused-cache");
  const Result off =
      RunScoe({"certify", "--model", Path("model.pb"), "--json", "--no-cache",
               "--cache-dir", unused, "--threads", "1", "--batch", "3"});
  ASSERT_EQ(off.code, 0) << off.err;
  EXPECT_FALSE(std::filesystem::exists(unused));
  EXPECT_EQ(ParseReport(off).gap().DebugString(), r.gap().DebugString());
}

TEST_F(CliCertifyTest, TableAndHardest) {
  // Three scenarios of the layout in a results directory's format.
  const FactoryLayout layout = *ParseLayout(kSmallLayout, "layout");
  const std::vector<uint64_t> masks = ScenarioSpace(layout).EnumerateMasks();
  std::string csv = "rank,scenario,fitness,success,id\n";
  for (int i : {0, 20, 47}) {
    absl::StrAppend(&csv, i + 1, ",\"",
                    FormatScenario(layout, ScenarioFromMask(masks[i])),
                    "\",-100,0,", i, "\n");
  }
  const std::string results = Path("results");
  std::filesystem::create_directories(results);
  WriteFile(results + "/hardest.csv", csv);
  const Result json =
      RunScoe({"certify", "--model", Path("model.pb"), "--json", "--hardest",
               results + "/hardest.csv", "--cache-dir", Path("cache2")});
  ASSERT_EQ(json.code, 0) << json.err;
  const CertifyReport r = ParseReport(json);
  const HardestCheck& h = r.hardest();
  EXPECT_EQ(h.count(), 3);
  EXPECT_EQ(h.worst1_size(), 1);  // ceil(48 / 100)
  ASSERT_EQ(h.scenarios_size(), 3);
  // The ranks, and the worst-1% count, from the report's own worst list.
  int in = 0;
  for (const CertifiedScenario& c : h.scenarios()) {
    EXPECT_GE(c.rank(), 1);
    EXPECT_LE(c.rank(), 48);
    in += c.score() <= h.worst1_threshold();
  }
  EXPECT_EQ(h.in_worst1(), in);
  EXPECT_EQ(h.worst1_threshold(), static_cast<int>(r.score().min()));
  EXPECT_EQ(h.scenarios(1).scenario(),
            FormatScenario(layout, ScenarioFromMask(masks[20])));
  EXPECT_EQ(h.scenarios(0).id(), 0);
  EXPECT_EQ(h.scenarios(1).id(), 20);
  EXPECT_EQ(h.scenarios(2).id(), 47);

  // The directory works as well; the table names what it shows.
  const Result table =
      RunScoe({"certify", "--model", Path("model.pb"), "--hardest", results,
               "--worst", "0", "--cache-dir", Path("cache2")});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_THAT(table.out, HasSubstr("scenarios        48 (every valid one)"));
  EXPECT_THAT(table.out, HasSubstr("CVaR1%"));
  EXPECT_THAT(table.out, HasSubstr("optimality gap"));
  EXPECT_THAT(table.out, HasSubstr(" steps       id\n"));
  EXPECT_THAT(table.out, Not(HasSubstr("worst scenarios")));  // --worst 0
  EXPECT_THAT(table.out, HasSubstr(absl::StrCat(
                             results, "/hardest.csv: ", h.in_worst1(),
                             " of 3 scenarios are among the worst 1%")));
}

// --members: how much of the worst 1% a results directory's buffer holds,
// checked against the report's own list of every scenario and --hardest on
// the same scenarios.
TEST_F(CliCertifyTest, MembersOfABuffer) {
  const FactoryLayout layout = *ParseLayout(kSmallLayout, "layout");
  const std::vector<uint64_t> masks = ScenarioSpace(layout).EnumerateMasks();
  std::string buffer = "slot,scenario,score,last_sampled\n";
  std::string hardest = "rank,scenario,fitness,success\n";
  int slot = 0;
  for (int i : {0, 20, 47, 20}) {  // one duplicate
    const std::string sc = FormatScenario(layout, ScenarioFromMask(masks[i]));
    ++slot;
    absl::StrAppend(&buffer, slot, ",\"", sc, "\",0.5,", slot, "\n");
    if (slot < 4) absl::StrAppend(&hardest, slot, ",\"", sc, "\",-1,0\n");
  }
  const std::string results = Path("buffer-results");
  std::filesystem::create_directories(results);
  WriteFile(results + "/buffer.csv", buffer);
  WriteFile(results + "/hardest.csv", hardest);
  const Result json =
      RunScoe({"certify", "--model", Path("model.pb"), "--json", "--worst",
               "48", "--members", results, "--hardest",
               results + "/hardest.csv", "--cache-dir", Path("cache3")});
  ASSERT_EQ(json.code, 0) << json.err;
  const CertifyReport r = ParseReport(json);
  ASSERT_TRUE(r.has_members());
  const MembersCheck& m = r.members();
  EXPECT_EQ(m.source(), results + "/buffer.csv");
  EXPECT_EQ(m.rows(), 4);
  EXPECT_EQ(m.distinct(), 3);
  EXPECT_EQ(m.worst1_size(), 1);
  EXPECT_EQ(m.worst1_threshold(), static_cast<int>(r.score().min()));
  int in_worst = 0;
  ASSERT_EQ(r.worst_size(), 48);
  for (const CertifiedScenario& c : r.worst()) {
    in_worst += c.score() <= m.worst1_threshold();
  }
  EXPECT_EQ(m.worst1_scenarios(), in_worst);
  EXPECT_EQ(m.held(), r.hardest().in_worst1());
  EXPECT_DOUBLE_EQ(m.share(), static_cast<double>(m.held()) / in_worst);

  const Result table =
      RunScoe({"certify", "--model", Path("model.pb"), "--members",
               results + "/buffer.csv", "--cache-dir", Path("cache3")});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_THAT(table.out,
              HasSubstr(absl::StrCat(
                  results, "/buffer.csv: held ", m.held(), " of the worst 1% (",
                  in_worst, " scenarios: score <= ", m.worst1_threshold(),
                  "; 3 distinct of 4 rows)")));

  // Bad files are errors naming the file and the line.
  WriteFile(Path("no-column.csv"), "slot,cells\n1,\"0,1;0,2\"\n");
  WriteFile(Path("unquoted.csv"), "slot,scenario\n1,0\n");
  WriteFile(Path("no-rows.csv"), "slot,scenario\n");
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"no-column.csv",
       "no-column.csv line 1: \"slot,cells\" has no scenario "
       "column"},
      {"unquoted.csv", "unquoted.csv line 2: \"1,0\" has no quoted scenario"},
      {"no-rows.csv", "no-rows.csv has no scenarios"},
  };
  for (const auto& [file, message] : bad) {
    const Result e =
        RunScoe({"certify", "--model", Path("model.pb"), "--members",
                 Path(file), "--cache-dir", Path("cache3")});
    EXPECT_EQ(e.code, 2) << e.err;
    EXPECT_THAT(e.err, HasSubstr(message));
  }
}

TEST_F(CliCertifyTest, BadInputExits2NamingTheProblem) {
  struct Case {
    std::vector<std::string> args;
    std::vector<std::string> messages;
  };
  const std::string model = Path("model.pb");
  const std::string missing = Path("no-such-model.pb");
  std::string other = kSmallLayout;
  other.replace(other.find("max_steps: 30"), 13, "max_steps: 29");
  WriteFile(Path("other.textproto"), other);
  WriteFile(Path("bad.csv"),
            "rank,scenario,fitness,success\n1,\"0,1;0,2\",5,0\n2,oops\n");
  WriteFile(Path("invalid.csv"),
            "rank,scenario,fitness,success\n1,\"0,0;0,1\",5,0\n");
  WriteFile(Path("empty.csv"), "rank,scenario,fitness,success\n");
  // The scenario 0,1;0,2 has id 0 in the small layout.
  WriteFile(Path("wrong-id.csv"),
            "rank,scenario,fitness,success,id\n1,\"0,1;0,2\",5,0,7\n");
  // A layout whose space is too large to hold whole: 8 obstacles on 7x8.
  std::string big = kSmallLayout;
  big.replace(big.find("rows: 3 cols: 5"), 15, "rows: 7 cols: 8");
  big.replace(big.find("num_obstacles: 2"), 16, "num_obstacles: 8");
  WriteFile(Path("big.textproto"), big);
  const Result trained =
      RunScoe({"train", "--layout", Path("big.textproto"), "--preset", "fast",
               "--config", Path("dqn.textproto"), "--episodes", "1", "--out",
               Path("big.pb")});
  ASSERT_EQ(trained.code, 0) << trained.err;
  const std::vector<Case> cases = {
      {{"certify", "--model", Path("big.pb")},
       {"752538150 obstacle sets to check (52 candidate cells choose 8)",
        "at most 20000000"}},
      {{"certify", "--model", missing}, {missing, "cannot open"}},
      {{"certify", "--model", Path("layout.textproto")},
       {"is not a valid scoe.Model file"}},
      {{"certify", "--model", model, "--layout", Path("other.textproto")},
       {"is not the layout model", "max_steps"}},
      {{"certify", "--model", model, "--layout", Path("nope.textproto")},
       {"nope.textproto"}},
      {{"certify", "--model", model, "--worst", "-1"},
       {"--worst: -1 is out of range (allowed 0 to 100000)"}},
      {{"certify", "--model", model, "--hardest", Path("bad.csv")},
       {"bad.csv line 3: \"2,oops\" is not a row"}},
      {{"certify", "--model", model, "--hardest", Path("invalid.csv")},
       {"invalid.csv line 2", "obstacle on workstation W0"}},
      {{"certify", "--model", model, "--hardest", Path("empty.csv")},
       {"has no scenarios"}},
      {{"certify", "--model", model, "--hardest", Path("wrong-id.csv")},
       {"wrong-id.csv line 2: id 7 is not the id of scenario \"0,1;0,2\" (0 "
        "in the model's layout)"}},
      {{"certify", "--model", model, "--hardest", Path("none.csv")},
       {"none.csv"}},
  };
  for (const Case& c : cases) {
    const Result r = RunScoe(c.args);
    const std::string what = absl::StrCat(c.args.back(), "\n", r.err);
    EXPECT_EQ(r.code, 2) << what;
    EXPECT_EQ(r.out, "") << what;
    for (const std::string& m : c.messages) {
      EXPECT_THAT(r.err, HasSubstr(m)) << what;
    }
  }
}

}  // namespace
}  // namespace scoe
