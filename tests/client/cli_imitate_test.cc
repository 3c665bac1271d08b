// `scoe imitate` and `scoe certify-split` end to end on the small layout:
// the cloned planner's model is what `scoe certify` plays, the run is a
// function of its seed, the split's halves add up to the whole space and
// match the library's split, and bad input exits 2 naming the problem.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/file_io.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/imitation/scenario_split.h"
#include "google/protobuf/struct.pb.h"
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

class CliImitateTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempPath("imitate");
    std::filesystem::create_directories(dir_);
    WriteFile(Path("layout.textproto"), kSmallLayout);
    WriteFile(Path("dqn.textproto"), kSmallFastOverrides);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Path(const std::string& name) const {
    return absl::StrCat(dir_, "/", name);
  }
  Result Imitate(const std::string& out, const std::string& seed,
                 const std::string& half = "all") const {
    return RunScoe({"imitate",
                    "--layout",
                    Path("layout.textproto"),
                    "--config",
                    Path("dqn.textproto"),
                    "--out",
                    out,
                    "--seed",
                    seed,
                    "--half",
                    half,
                    "--scenarios",
                    "20",
                    "--steps",
                    "800",
                    "--dagger-rounds",
                    "2",
                    "--dagger-scenarios",
                    "48",
                    "--dagger-steps",
                    "400",
                    "--batch",
                    "32"});
  }
  std::string dir_;
};

CertifyReport Parse(const std::string& json) {
  CertifyReport r;
  const auto s = google::protobuf::util::JsonStringToMessage(json, &r);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\n" << json;
  return r;
}

TEST_F(CliImitateTest, ClonedModelIsCertifiedAndTheHalvesAddUp) {
  const Result r = Imitate(Path("model.pb"), "3");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("model: "));
  const Result again = Imitate(Path("again.pb"), "3");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(*ReadFile(Path("model.pb")), *ReadFile(Path("again.pb")));
  const Result other = Imitate(Path("other.pb"), "4");
  ASSERT_EQ(other.code, 0) << other.err;
  EXPECT_NE(*ReadFile(Path("model.pb")), *ReadFile(Path("other.pb")));

  const Result certify =
      RunScoe({"certify", "--model", Path("model.pb"), "--json", "--threads",
               "1", "--cache-dir", Path("cache")});
  ASSERT_EQ(certify.code, 0) << certify.err;
  const CertifyReport whole = Parse(certify.out);
  // The planner cloned on all 48 scenarios: every one with a plan solved.
  EXPECT_EQ(whole.successes(), whole.scenarios() - whole.without_plan());

  const Result split = RunScoe({"certify-split", "--model", Path("model.pb"),
                                "--json", "--threads", "1"});
  ASSERT_EQ(split.code, 0) << split.err;
  google::protobuf::Struct parts;
  ASSERT_TRUE(
      google::protobuf::util::JsonStringToMessage(split.out, &parts).ok())
      << split.out;
  auto report = [&](const std::string& half) {
    EXPECT_TRUE(parts.fields().contains(half)) << half;
    std::string text;
    EXPECT_TRUE(google::protobuf::util::MessageToJsonString(
                    parts.fields().at(half), &text)
                    .ok());
    return Parse(text);
  };
  const CertifyReport all = report("all");
  const CertifyReport training = report("training");
  const CertifyReport sealed = report("sealed");
  EXPECT_EQ(all.scenarios(), whole.scenarios());
  EXPECT_EQ(all.successes(), whole.successes());
  EXPECT_EQ(training.scenarios() + sealed.scenarios(), all.scenarios());
  EXPECT_EQ(training.successes() + sealed.successes(), all.successes());
  auto layout = ParseLayout(kSmallLayout, "small");
  ASSERT_TRUE(layout.ok());
  const auto masks = ScenarioSpace(*layout).EnumerateMasks();
  EXPECT_EQ(training.scenarios(),
            static_cast<int>(
                MasksInSelection(HalfSelection::kTraining, masks).size()));
  EXPECT_GT(training.scenarios(), 0);
  EXPECT_GT(sealed.scenarios(), 0);
}

TEST_F(CliImitateTest, BadInputExitsTwoNamingTheProblem) {
  const Result sealed = Imitate(Path("m.pb"), "1", "sealed");
  EXPECT_EQ(sealed.code, 2);
  EXPECT_THAT(sealed.err,
              HasSubstr("--half: 'sealed' (allowed: training, all"));
  const Result unknown = Imitate(Path("m.pb"), "1", "test");
  EXPECT_EQ(unknown.code, 2);
  EXPECT_THAT(unknown.err, HasSubstr("--half: 'test'"));
  const Result missing =
      RunScoe({"certify-split", "--model", Path("nonexistent.pb")});
  EXPECT_EQ(missing.code, 2);
  EXPECT_THAT(missing.err, HasSubstr("nonexistent.pb"));
}

}  // namespace
}  // namespace scoe
