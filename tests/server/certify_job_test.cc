// Certify as a job of the service (JobSpec mode "certify", docs/
// distributed.md "Certify as a job"): an uploaded model, ONNX or the
// project's own, certified by an evaluator Worker against a real Hub served
// on loopback, must give the report `scoe certify` computes locally (the
// same figures and worst list); the Lab's progress carries its failure
// atlas; refused uploads (corrupt bytes, wrong shapes, too large, a token
// that is not admin) create nothing, in memory or in the data directory;
// and a job interrupted by a server restart resumes and ends with the same
// report. The small layout (48 valid scenarios), the optima cache in a
// temporary directory.
#include <stdlib.h>

#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario_index.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/evolution/job_spec.h"
#include "common/interop/onnx_export.h"
#include "common/interop/onnx_import.h"
#include "common/learner/dqn.h"
#include "common/results/results_files.h"
#include "gmock/gmock.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/server/rpc_fixture.h"
#include "tests/testing/small_model.h"
#include "worker/worker.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

constexpr char kAdmin[] = "admin-token-0123456789";
constexpr char kViewer[] = "viewer-token-0123456789";
constexpr char kWorker[] = "worker-token-0123456789";

// A model of the small layout that succeeds on some scenarios and fails
// others, at model version 3.
Model TrainedModel() { return testing::BrieflyTrainedSmallModel(500, 3); }

// What `scoe certify` computes for `model` (client/certify_commands.cc:
// RunLocalCertify, its default of 10 worst scenarios), without the fields
// that name the run (model file, timing).
CertifyReport LocalReport(const Model& model) {
  auto layout = LayoutFromProto(model.layout());
  EXPECT_TRUE(layout.ok()) << layout.status();
  auto net = NetworkFromModel(model, *layout);
  EXPECT_TRUE(net.ok()) << net.status();
  auto masks = EnumerateWholeSpace(*layout);
  EXPECT_TRUE(masks.ok()) << masks.status();
  const ScenarioIndex index = ScenarioIndex::FromEnumeration(*layout, *masks);
  auto optima = SolveAll(*layout, *masks, 1, nullptr);
  EXPECT_TRUE(optima.ok()) << optima.status();
  const std::vector<EpisodeOutcome> outcomes =
      EvaluateAll(*layout, *net, *masks, 1, 500, nullptr);
  CertifyReport r = BuildReport(*layout, *masks, *optima, outcomes, 10, &index);
  r.set_model_version(model.version());
  r.set_model_episodes(model.episodes());
  return r;
}

// A served report without what local certify does not compute (the atlas)
// or sets from its own run (model file name, timing).
CertifyReport Figures(CertifyReport r) {
  r.clear_atlas();
  r.clear_model();
  r.clear_timing();
  return r;
}

class CertifyJobTest : public testing::RpcFixture {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    setenv("XDG_CACHE_HOME", (tmp_.path() + "/cache").c_str(), 1);
    ASSERT_NO_FATAL_FAILURE(StartServer());
  }
  void TearDown() override { StopServer(); }

  // RpcFixture's server with an admin, a viewer and a worker token, on the
  // same data directory each time.
  void StartServer() {
    auto tokens = rpc::TokenTable::Parse(
        absl::StrCat("admin ", kAdmin, "\nviewer ", kViewer, "\nworker ",
                     kWorker, "\n"),
        "test tokens");
    ASSERT_TRUE(tokens.ok()) << tokens.status();
    RpcFixture::StartServer(*std::move(tokens));
  }
  void StopServer() {
    StopWorker();
    RpcFixture::TearDown();
    hub_.reset();
  }

  // An evaluator Worker on a thread of its own.
  void StartEvaluator() {
    worker::WorkerOptions o;
    o.client.server = address_;
    o.client.token = kWorker;
    o.role = v1::ROLE_EVALUATOR;
    o.name = "evaluator-1";
    auto w = worker::Worker::Create(std::move(o));
    ASSERT_TRUE(w.ok()) << w.status();
    worker_ = *std::move(w);
    worker_thread_ = std::thread([this]() { worker_->Run().IgnoreError(); });
  }
  void StopWorker() {
    if (!worker_) return;
    worker_->Stop();
    worker_->Stop();
    worker_thread_.join();
    worker_.reset();
  }

  grpc::Status Submit(const JobSpec& spec, const std::string& token,
                      v1::SubmitResponse* resp) {
    v1::SubmitRequest req;
    *req.mutable_spec() = spec;
    auto ctx = rpc::MakeContext(token, absl::Seconds(60));
    return jobs_->Submit(ctx.get(), req, resp);
  }
  std::string MustSubmit(const JobSpec& spec) {
    v1::SubmitResponse resp;
    const grpc::Status s = Submit(spec, kAdmin, &resp);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return resp.job_id();
  }

  v1::JobStatus WaitForEnd(const std::string& job) {
    const absl::Time end = absl::Now() + absl::Seconds(120);
    int64_t seq = 0;
    v1::JobStatus st;
    while (absl::Now() < end) {
      auto s = hub_->WaitForChange(job, &seq, end - absl::Now());
      if (!s.ok()) {
        ADD_FAILURE() << s.status();
        break;
      }
      st = *s;
      if (st.state() != v1::JOB_STATE_RUNNING &&
          st.state() != v1::JOB_STATE_QUEUED) {
        break;
      }
    }
    return st;
  }

  // The job's certify.pb result.
  CertifyReport ServedReport(const std::string& job) {
    auto files = hub_->FetchResults(job);
    EXPECT_TRUE(files.ok()) << files.status();
    CertifyReport r;
    if (!files.ok()) return r;
    for (const v1::ResultFile& f : files->files()) {
      if (f.name() == kCertifyFile) {
        EXPECT_TRUE(r.ParseFromString(f.content()));
        return r;
      }
    }
    ADD_FAILURE() << "no certify.pb in the results of " << job;
    return r;
  }

  // Nothing of any job: none listed, nothing under the data directory's
  // jobs/.
  void ExpectNoJob() {
    EXPECT_EQ(hub_->List().jobs_size(), 0);
    std::error_code ec;
    const std::string jobs = data_dir() + "/jobs";
    if (std::filesystem::exists(jobs, ec)) {
      EXPECT_TRUE(std::filesystem::is_empty(jobs, ec)) << jobs;
    }
  }

  std::string data_dir() const { return tmp_.path() + "/data"; }

  std::unique_ptr<worker::Worker> worker_;
  std::thread worker_thread_;
};

JobSpec OnnxJob(const std::string& bytes) {
  JobSpec spec;
  spec.set_mode("certify");
  spec.set_certify_onnx(bytes);
  return spec;
}

JobSpec ModelJob(const Model& model) {
  JobSpec spec;
  spec.set_mode("certify");
  *spec.mutable_certify_model() = model;
  return spec;
}

TEST_F(CertifyJobTest, AnOnnxUploadGivesTheReportOfLocalCertify) {
  const Model model = TrainedModel();
  auto onnx = ModelToOnnx(model);
  ASSERT_TRUE(onnx.ok()) << onnx.status();
  const std::string job = MustSubmit(OnnxJob(*onnx));
  ASSERT_FALSE(job.empty());
  // No evaluator yet: the job waits in its certify phase, its units queued.
  auto waiting = hub_->Get(job);
  ASSERT_TRUE(waiting.ok()) << waiting.status();
  EXPECT_EQ(waiting->mode(), "certify");
  EXPECT_EQ(waiting->phase(), "certify");
  EXPECT_GT(waiting->units_queued(), 0);

  ASSERT_NO_FATAL_FAILURE(StartEvaluator());
  const v1::JobStatus st = WaitForEnd(job);
  ASSERT_EQ(st.state(), v1::JOB_STATE_SUCCEEDED) << st.error();
  EXPECT_EQ(st.model_version(), 3);
  EXPECT_TRUE(st.last_test().has_whole_space_success_rate());

  // The model the importer makes of the file is the one certified: local
  // certify of the same file gives the same figures.
  auto imported = ModelFromOnnx(*onnx);
  ASSERT_TRUE(imported.ok()) << imported.status();
  const CertifyReport local = LocalReport(*imported);
  const CertifyReport served = ServedReport(job);
  EXPECT_EQ(served.scenarios(), 48);
  EXPECT_GT(served.successes(), 0);
  EXPECT_GT(served.failed(), 0);
  EXPECT_EQ(served.worst_size(), 10);
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(Figures(served), local)) << diff;

  // The Lab's progress of the job carries the report with its atlas.
  auto progress = hub_->Progress(job);
  ASSERT_TRUE(progress.ok()) << progress.status();
  EXPECT_EQ(progress->last_certify().scenarios(), 48);
  EXPECT_EQ(progress->last_certify().atlas().failed(), served.failed());
}

TEST_F(CertifyJobTest, AModelUploadGivesTheSameReport) {
  const Model model = TrainedModel();
  const std::string job = MustSubmit(ModelJob(model));
  ASSERT_NO_FATAL_FAILURE(StartEvaluator());
  const v1::JobStatus st = WaitForEnd(job);
  ASSERT_EQ(st.state(), v1::JOB_STATE_SUCCEEDED) << st.error();
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(Figures(ServedReport(job)), LocalReport(model)))
      << diff;
}

TEST_F(CertifyJobTest, RefusedUploadsNameWhyAndStoreNothing) {
  const Model model = TrainedModel();
  auto onnx = ModelToOnnx(model);
  ASSERT_TRUE(onnx.ok()) << onnx.status();
  Model short_params = model;
  short_params.mutable_params()->Truncate(model.params_size() - 1);
  Model too_large = model;
  too_large.mutable_params()->Resize(
      static_cast<int>(kMaxCertifyUploadBytes / sizeof(float)) + 1, 0.0f);
  struct Case {
    const char* what;
    JobSpec spec;
    const char* token;
    grpc::StatusCode code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"garbage", OnnxJob("this is not an onnx file"), kAdmin,
       grpc::StatusCode::INVALID_ARGUMENT, "certify_onnx: "},
      {"truncated", OnnxJob(onnx->substr(0, onnx->size() / 2)), kAdmin,
       grpc::StatusCode::INVALID_ARGUMENT, "certify_onnx: "},
      {"wrong shapes", ModelJob(short_params), kAdmin,
       grpc::StatusCode::INVALID_ARGUMENT, "certify_model: "},
      {"onnx too large", OnnxJob(std::string(kMaxCertifyUploadBytes + 1, 'x')),
       kAdmin, grpc::StatusCode::INVALID_ARGUMENT,
       absl::StrCat("at most ", kMaxCertifyUploadBytes)},
      {"model too large", ModelJob(too_large), kAdmin,
       grpc::StatusCode::INVALID_ARGUMENT,
       absl::StrCat("at most ", kMaxCertifyUploadBytes)},
      {"no model", ModelJob(Model()), kAdmin,
       grpc::StatusCode::INVALID_ARGUMENT, "certify_model"},
      {"viewer token", OnnxJob(*onnx), kViewer,
       grpc::StatusCode::PERMISSION_DENIED, "viewer"},
      {"worker token", ModelJob(model), kWorker,
       grpc::StatusCode::PERMISSION_DENIED, "worker"},
      {"no token", OnnxJob(*onnx), "", grpc::StatusCode::UNAUTHENTICATED, ""},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    v1::SubmitResponse resp;
    const grpc::Status s = Submit(c.spec, c.token, &resp);
    EXPECT_EQ(s.error_code(), c.code) << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(c.message));
    EXPECT_TRUE(resp.job_id().empty());
    ExpectNoJob();
  }
  // A model in a job of another mode is refused too.
  JobSpec scoe = ModelJob(model);
  scoe.set_mode("scoe");
  v1::SubmitResponse resp;
  const grpc::Status s = Submit(scoe, kAdmin, &resp);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(s.error_message(), HasSubstr("only mode certify"));
  ExpectNoJob();
}

TEST_F(CertifyJobTest, AJobResumesAfterARestartWithTheSameReport) {
  const Model model = TrainedModel();
  auto onnx = ModelToOnnx(model);
  ASSERT_TRUE(onnx.ok()) << onnx.status();
  const std::string job = MustSubmit(OnnxJob(*onnx));
  ASSERT_FALSE(job.empty());
  // Stopped before any unit ran: the job and its model are on disk only.
  StopServer();
  ASSERT_NO_FATAL_FAILURE(StartServer());
  auto resumed = hub_->Get(job);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(resumed->phase(), "certify");
  EXPECT_EQ(resumed->restarts(), 1);
  ASSERT_NO_FATAL_FAILURE(StartEvaluator());
  const v1::JobStatus st = WaitForEnd(job);
  ASSERT_EQ(st.state(), v1::JOB_STATE_SUCCEEDED) << st.error();
  auto imported = ModelFromOnnx(*onnx);
  ASSERT_TRUE(imported.ok()) << imported.status();
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(Figures(ServedReport(job)), LocalReport(*imported)))
      << diff;
}

}  // namespace
}  // namespace scoe

namespace scoe {
namespace {

// The resolution of mode certify (common/evolution/job_spec.cc): the model
// decides the layout and the episodes; what a certify job cannot have is
// refused by name.
TEST(CertifyJobSpecTest, TheModelDecidesAndTheRestIsRefusedByName) {
  const Model model = testing::BrieflyTrainedSmallModel(20, 2);
  auto spec = ResolveJobSpec(ModelJob(model));
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_EQ(spec->episodes(), 20);
  EXPECT_EQ(spec->layout().rows(), 3);
  EXPECT_EQ(spec->eval().certify_every(), spec->eval().snapshot_every());

  JobSpec episodes = ModelJob(model);
  episodes.set_episodes(100);
  EXPECT_THAT(std::string(ResolveJobSpec(episodes).status().message()),
              HasSubstr("episodes: set in a certify job"));
  JobSpec audit = ModelJob(model);
  audit.mutable_eval()->set_audit_every(250);
  EXPECT_THAT(std::string(ResolveJobSpec(audit).status().message()),
              HasSubstr("eval.audit_every: set in a certify job"));
  JobSpec other_layout = ModelJob(model);
  *other_layout.mutable_layout() = DefaultLayout().source;
  EXPECT_THAT(std::string(ResolveJobSpec(other_layout).status().message()),
              HasSubstr("layout: not the layout of certify_model"));
  JobSpec unimported = OnnxJob("bytes");
  EXPECT_THAT(std::string(ResolveJobSpec(unimported).status().message()),
              HasSubstr("certify_onnx: not imported"));
}

}  // namespace
}  // namespace scoe
