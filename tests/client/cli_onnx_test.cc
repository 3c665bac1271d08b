// `scoe export` and the --onnx agents end to end: the real binary on a small
// layout and a briefly trained model. The export of a model certifies,
// replays and runs a suite exactly as the model does (the same JSON report,
// the same lines); a corrupt or mismatched file exits 2 with a message
// naming the file and the problem, before any episode runs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "google/protobuf/util/json_util.h"
#include "proto/certify.pb.h"
#include "proto/dqn.pb.h"
#include "tests/testing/cli_run.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

using cli_test::Result;
using cli_test::RunScoe;
using cli_test::TempPath;
using cli_test::WriteFile;
using ::testing::HasSubstr;

class CliOnnxTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(TempPath("onnx"));
    std::filesystem::create_directories(*dir_);
    WriteFile(Path("layout.textproto"), kSmallLayout);
    WriteFile(Path("dqn.textproto"), kSmallFastOverrides);
    const Result train =
        RunScoe({"train", "--layout", Path("layout.textproto"), "--preset",
                 "fast", "--config", Path("dqn.textproto"), "--episodes", "500",
                 "--seed", "3", "--out", Path("model.pb")});
    ASSERT_EQ(train.code, 0) << train.err;
    const Result exported = RunScoe(
        {"export", "--model", Path("model.pb"), "--onnx", Path("model.onnx")});
    ASSERT_EQ(exported.code, 0) << exported.err;
    EXPECT_THAT(exported.out, HasSubstr("opset 13"));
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
std::string* CliOnnxTest::dir_ = nullptr;

CertifyReport Certify(const std::vector<std::string>& agent,
                      const std::string& cache) {
  std::vector<std::string> cmd = {"certify", "--json",      "--worst",
                                  "48",      "--cache-dir", cache};
  cmd.insert(cmd.end(), agent.begin(), agent.end());
  const Result r = RunScoe(cmd);
  EXPECT_EQ(r.code, 0) << r.err;
  CertifyReport report;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(r.out, &report).ok())
      << r.out;
  return report;
}

TEST_F(CliOnnxTest, TheExportCertifiesExactlyLikeTheModel) {
  CertifyReport native = Certify({"--model", Path("model.pb")}, Path("cache"));
  CertifyReport onnx = Certify({"--onnx", Path("model.onnx")}, Path("cache"));
  // --layout with an exported file: the stored layout, which it equals.
  CertifyReport given = Certify(
      {"--onnx", Path("model.onnx"), "--layout", Path("layout.textproto")},
      Path("cache"));
  EXPECT_EQ(onnx.model(), Path("model.onnx"));
  EXPECT_EQ(onnx.model_episodes(), 500);
  EXPECT_GT(native.successes(), 0);
  EXPECT_GT(native.failed(), 0);
  for (CertifyReport* r : {&native, &onnx, &given}) {
    r->clear_timing();
    r->clear_model();
  }
  EXPECT_EQ(onnx.SerializeAsString(), native.SerializeAsString());
  EXPECT_EQ(given.SerializeAsString(), native.SerializeAsString());
}

TEST_F(CliOnnxTest, ReplayAndSuiteRunGiveTheModelsLines) {
  // The worst scenario of the space and two others.
  const CertifyReport r = Certify({"--model", Path("model.pb")}, Path("cache"));
  ASSERT_GE(r.worst_size(), 3);
  // The suite's layout as `scoe run` writes it: the model's, resolved.
  Model model;
  ASSERT_TRUE(ReadBinaryProto(Path("model.pb"), &model).ok());
  std::string suite = "format_version: 1 name: 'onnx' layout { ";
  absl::StrAppend(&suite, ToTextProto(model.layout()), " }\n");
  for (int k = 0; k < 3; ++k) {
    absl::StrAppend(&suite, "cases { scenario: '", r.worst(k).scenario(),
                    "' }\n");
    const Result a = RunScoe({"replay", "--model", Path("model.pb"),
                              "--scenario", r.worst(k).scenario()});
    const Result b = RunScoe({"replay", "--onnx", Path("model.onnx"),
                              "--scenario", r.worst(k).scenario()});
    ASSERT_EQ(a.code, 0) << a.err;
    ASSERT_EQ(b.code, 0) << b.err;
    EXPECT_EQ(a.out, b.out);
    EXPECT_THAT(a.out, HasSubstr(absl::StrCat(
                           "{\"score\": ", r.worst(k).score(), ",")));
  }
  WriteFile(Path("suite.textproto"), suite);
  const Result a = RunScoe({"suite", "run", "--suite", Path("suite.textproto"),
                            "--model", Path("model.pb")});
  const Result b = RunScoe({"suite", "run", "--suite", Path("suite.textproto"),
                            "--onnx", Path("model.onnx")});
  EXPECT_EQ(a.code, 1) << a.err;  // not every case passes
  EXPECT_EQ(b.code, 1) << b.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_THAT(b.out, HasSubstr("of 3 passed"));
}

TEST_F(CliOnnxTest, BadFilesExitTwoNamingTheFileAndTheProblem) {
  WriteFile(Path("junk.onnx"), "definitely not protobuf \xff\xff\xff");
  Result r = RunScoe({"certify", "--onnx", Path("junk.onnx")});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("onnx '" + Path("junk.onnx") + "': not an ONNX model"));
  EXPECT_EQ(r.out, "");
  // Another layout than the one stored in the file.
  WriteFile(Path("other.textproto"),
            absl::StrCat(kSmallLayout, "rewards { move: -2 }\n"));
  r = RunScoe({"certify", "--onnx", Path("model.onnx"), "--layout",
               Path("other.textproto")});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("not the one stored in the file's"));
  // Exactly one agent.
  r = RunScoe(
      {"certify", "--onnx", Path("model.onnx"), "--model", Path("model.pb")});
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.err, HasSubstr("[--model,--onnx]"));
  // export of something that is not a model.
  r = RunScoe(
      {"export", "--model", Path("junk.onnx"), "--onnx", Path("out.onnx")});
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(std::filesystem::exists(Path("out.onnx")));
}

}  // namespace
}  // namespace scoe
