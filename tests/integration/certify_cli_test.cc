// `scoe certify --server` (docs/distributed.md, "Certify as a job") with
// real processes: a scoe-server with a tokens file, one scoe-worker
// evaluator, and the CLI. The report of an uploaded ONNX file and of a
// model.pb equals what `scoe certify` prints locally for the same file
// (JSON, every figure and the worst list); --detach prints a job id that
// `scoe watch` follows; a file over the limit, a corrupt file and a viewer
// token are refused by name and leave the server without a job.
#include <filesystem>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/evolution/job_spec.h"
#include "common/interop/onnx_export.h"
#include "common/learner/dqn.h"
#include "google/protobuf/util/json_util.h"
#include "google/protobuf/util/message_differencer.h"
#include "proto/certify.pb.h"
#include "tests/integration/harness.h"
#include "tests/testing/small_model.h"

namespace scoe::it {
namespace {

// The CertifyReport a `scoe certify --json` run printed (its output also
// holds stderr: the JSON object is from the first line "{" to the last "}").
CertifyReport ParseReport(const std::string& out) {
  CertifyReport r;
  const size_t begin = out.find("{\n");
  const size_t end = out.rfind("\n}");
  EXPECT_NE(begin, std::string::npos) << out;
  EXPECT_NE(end, std::string::npos) << out;
  if (begin == std::string::npos || end == std::string::npos) return r;
  const auto s = google::protobuf::util::JsonStringToMessage(
      out.substr(begin, end + 2 - begin), &r);
  EXPECT_TRUE(s.ok()) << s.ToString() << "\n" << out;
  return r;
}

// Without what differs by construction: the run's timing and the atlas
// (built by the job's certify phase only).
CertifyReport Figures(CertifyReport r) {
  r.clear_timing();
  r.clear_atlas();
  return r;
}

class CertifyCli : public ProcessTest {
 protected:
  void SetUp() override {
    ProcessTest::SetUp();
    // The server's optima cache (inherited by the processes it spawns).
    setenv("XDG_CACHE_HOME", (dir_ + "/cache").c_str(), 1);
    admin_ = SecretFile("admin.token", "admin-secret-1\n");
    viewer_ = SecretFile("viewer.token", "viewer-secret-1\n");
    const std::string tokens =
        SecretFile("tokens",
                   "admin admin-secret-1\nviewer viewer-secret-1\n"
                   "worker worker-secret-1\n");
    StartServer(0, {"--tokens-file", tokens});
    setenv("SCOE_TOKEN", "worker-secret-1", 1);
    StartWorker("evaluator");
    unsetenv("SCOE_TOKEN");

    const Model model = testing::BrieflyTrainedSmallModel(500);
    model_ = dir_ + "/model.pb";
    std::ofstream(model_, std::ios::binary) << model.SerializeAsString();
    auto onnx = ModelToOnnx(model);
    ASSERT_TRUE(onnx.ok()) << onnx.status();
    onnx_ = dir_ + "/model.onnx";
    std::ofstream(onnx_, std::ios::binary) << *onnx;
  }

  std::vector<std::string> Remote(std::vector<std::string> args,
                                  const std::string& token_file) {
    args = ProcessTest::Remote(std::move(args));
    args.insert(args.end(), {"--token-file", token_file});
    return args;
  }
  // No job on the server, none in its data directory.
  void ExpectNoJob() {
    std::string out;
    EXPECT_EQ(Cli(Remote({"list"}, admin_), &out), 0) << out;
    EXPECT_EQ(out.find("\nj"), std::string::npos) << out;
    std::error_code ec;
    const std::string jobs = dir_ + "/data/jobs";
    if (std::filesystem::exists(jobs, ec)) {
      EXPECT_TRUE(std::filesystem::is_empty(jobs, ec));
    }
  }

  std::string admin_, viewer_, model_, onnx_;
};

TEST_F(CertifyCli, TheServedReportIsLocalCertifys) {
  for (const std::string& flag : {"--onnx", "--model"}) {
    SCOPED_TRACE(flag);
    const std::string file = flag == "--onnx" ? onnx_ : model_;
    std::string local_out, remote_out;
    ASSERT_EQ(Cli({"certify", flag, file, "--json", "--cache-dir",
                   dir_ + "/local-cache"},
                  &local_out),
              0)
        << local_out;
    ASSERT_EQ(Cli(Remote({"certify", flag, file, "--json"}, admin_),
                  &remote_out, milliseconds(120000)),
              0)
        << remote_out;
    const CertifyReport local = ParseReport(local_out);
    const CertifyReport remote = ParseReport(remote_out);
    EXPECT_EQ(local.scenarios(), 48);
    EXPECT_EQ(remote.worst_size(), 10);
    std::string diff;
    google::protobuf::util::MessageDifferencer d;
    d.ReportDifferencesToString(&diff);
    EXPECT_TRUE(d.Compare(Figures(remote), Figures(local))) << diff;
  }
  // The table too, but for its time line (a certify job's report has none).
  std::string local_out, remote_out;
  ASSERT_EQ(
      Cli({"certify", "--onnx", onnx_, "--cache-dir", dir_ + "/local-cache"},
          &local_out),
      0);
  ASSERT_EQ(Cli(Remote({"certify", "--onnx", onnx_}, admin_), &remote_out,
                milliseconds(120000)),
            0)
      << remote_out;
  const std::string head = "model            ";
  const size_t a = local_out.find(head), b = remote_out.find(head);
  ASSERT_NE(a, std::string::npos) << local_out;
  ASSERT_NE(b, std::string::npos) << remote_out;
  auto table = [](const std::string& s) {
    const size_t end = s.find("\ntime ");
    return end == std::string::npos ? s : s.substr(0, end);
  };
  EXPECT_EQ(table(remote_out.substr(b)), table(local_out.substr(a)));
}

TEST_F(CertifyCli, DetachPrintsTheJobIdThatWatchFollows) {
  std::string out;
  ASSERT_EQ(Cli(Remote({"certify", "--onnx", onnx_, "--detach"}, admin_), &out),
            0)
      << out;
  std::vector<std::string> lines = absl::StrSplit(out, '\n', absl::SkipEmpty());
  ASSERT_FALSE(lines.empty());
  const std::string job = lines.back();
  ASSERT_EQ(job.substr(0, 1), "j") << out;
  EXPECT_EQ(Cli(Remote({"watch", job}, viewer_), &out, milliseconds(120000)), 0)
      << out;
  EXPECT_NE(out.find("succeeded"), std::string::npos) << out;
  EXPECT_EQ(Cli(Remote({"status", job}, viewer_), &out), 0) << out;
  EXPECT_NE(out.find("certify"), std::string::npos) << out;
}

TEST_F(CertifyCli, RefusalsNameWhyAndLeaveNoJob) {
  std::string out;
  // A viewer may not submit.
  EXPECT_EQ(Cli(Remote({"certify", "--onnx", onnx_}, viewer_), &out), 2);
  EXPECT_NE(out.find("PERMISSION_DENIED"), std::string::npos) << out;
  // Corrupt bytes: the server's importer says why.
  const std::string bad = SecretFile("bad.onnx", "not an onnx model", 0644);
  EXPECT_EQ(Cli(Remote({"certify", "--onnx", bad}, admin_), &out), 2);
  EXPECT_NE(out.find("INVALID_ARGUMENT: invalid job spec: certify_onnx: "),
            std::string::npos)
      << out;
  // Over the limit: refused before anything is sent, naming the limit.
  const std::string big = dir_ + "/big.onnx";
  { std::ofstream create(big); }
  std::filesystem::resize_file(
      big, static_cast<std::uintmax_t>(kMaxCertifyUploadBytes) + 1);
  EXPECT_EQ(Cli(Remote({"certify", "--onnx", big}, admin_), &out), 2);
  EXPECT_NE(out.find(absl::StrCat("over the limit of a certify upload (",
                                  kMaxCertifyUploadBytes, " bytes)")),
            std::string::npos)
      << out;
  ExpectNoJob();
}

}  // namespace
}  // namespace scoe::it
