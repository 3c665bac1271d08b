// The roles of every rpc over a real channel: scoe-server's gRPC server
// (RpcServer, as scoe-server builds it) on loopback with a tokens file of
// one admin, one worker and one viewer token; every rpc of every scoe service
// (read from the services' descriptors, so a new rpc without a row here
// fails) called with each role's token, with no token and with a wrong one.
// The tokens file's and the secret files' own rules are tests/rpc/.
#include <unistd.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "gmock/gmock.h"
#include "google/protobuf/descriptor.h"
#include "gtest/gtest.h"
#include "proto/health.grpc.pb.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/tokens.h"
#include "rpc/transport.h"
#include "server/hub.h"
#include "server/rpc_server.h"
#include "server/services.h"
#include "tests/server/rpc_fixture.h"
#include "tests/testing/hub_checks.h"

namespace scoe {
namespace {

using rpc::TokenRole;
using rpc::TokenTable;
using ::testing::HasSubstr;

// -------------------------------------------------------- the role table --

constexpr char kAdmin[] = "admin-7d1f", kWorker[] = "worker-3c9a",
               kViewer[] = "viewer-55e2";

class RolesTest : public testing::RpcFixture {
 protected:
  void SetUp() override {
    auto tokens =
        TokenTable::Parse(absl::StrCat("admin ", kAdmin, "\nworker ", kWorker,
                                       "\nviewer ", kViewer, "\n"),
                          "tokens");
    ASSERT_TRUE(tokens.ok()) << tokens.status();
    ASSERT_NO_FATAL_FAILURE(StartServer(*tokens));
    v1::SubmitRequest sub;
    *sub.mutable_spec() = testing::TinyJobSpec();
    auto job = hub_->Submit(sub);
    ASSERT_TRUE(job.ok()) << job.status();
    job_ = job->job_id();
    v1::RegisterRequest reg;
    reg.set_role(v1::ROLE_EVALUATOR);
    auto w = hub_->Register(reg, "test");
    ASSERT_TRUE(w.ok());
    worker_id_ = w->worker_id();
  }

  // One rpc: who may call it, the code an allowed caller gets for the request
  // the test sends (a status past the role check, from the Hub), and the call.
  struct Row {
    std::set<TokenRole> roles;
    grpc::StatusCode allowed_code;
    std::function<grpc::Status(grpc::ClientContext*)> call;
  };

  template <typename Stub, typename Req, typename Resp>
  static std::function<grpc::Status(grpc::ClientContext*)> Unary(
      Stub* stub,
      grpc::Status (Stub::*method)(grpc::ClientContext*, const Req&, Resp*),
      Req req) {
    return [stub, method, req](grpc::ClientContext* ctx) {
      Resp resp;
      return (stub->*method)(ctx, req, &resp);
    };
  }

  // Keyed by the method's full name, "/scoe.v1.JobService/Submit".
  std::map<std::string, Row> Table() {
    using R = TokenRole;
    using W = v1::WorkerService::Stub;
    using J = v1::JobService::Stub;
    const std::set<R> workers = {R::kAdmin, R::kWorker},
                      viewers = {R::kAdmin, R::kViewer}, admins = {R::kAdmin};
    std::map<std::string, Row> t;
    const std::string w = "/scoe.v1.WorkerService/", j = "/scoe.v1.JobService/";
    v1::RegisterRequest reg;
    reg.set_role(v1::ROLE_EVALUATOR);
    reg.set_name("roles-test");
    t[w + "Register"] = {workers, grpc::StatusCode::OK,
                         Unary(workers_.get(), &W::Register, reg)};
    v1::LeaseUnitRequest lease;
    lease.set_worker_id(worker_id_);
    t[w + "LeaseUnit"] = {workers, grpc::StatusCode::OK,
                          Unary(workers_.get(), &W::LeaseUnit, lease)};
    v1::ExtendLeaseRequest extend;
    extend.set_worker_id(worker_id_);
    extend.set_lease_id(987654321);
    t[w + "ExtendLease"] = {workers, grpc::StatusCode::NOT_FOUND,
                            Unary(workers_.get(), &W::ExtendLease, extend)};
    v1::CompleteUnitRequest complete;
    complete.set_worker_id(worker_id_);
    complete.mutable_result()->set_job_id(job_);
    complete.mutable_result()->set_unit_id(987654321);
    complete.mutable_result()->mutable_eval();
    t[w + "CompleteUnit"] = {workers, grpc::StatusCode::NOT_FOUND,
                             Unary(workers_.get(), &W::CompleteUnit, complete)};
    v1::GetModelRequest model;
    model.set_job_id(job_);
    model.set_version(hub_->Get(job_)->model_version());
    t[w + "GetModel"] = {workers, grpc::StatusCode::OK,
                         Unary(workers_.get(), &W::GetModel, model)};

    v1::SubmitRequest submit;
    *submit.mutable_spec() = testing::TinyJobSpec();
    t[j + "Submit"] = {admins, grpc::StatusCode::OK,
                       Unary(jobs_.get(), &J::Submit, submit)};
    v1::GetJobRequest get;
    get.set_job_id(job_);
    t[j + "Get"] = {viewers, grpc::StatusCode::OK,
                    Unary(jobs_.get(), &J::Get, get)};
    t[j + "Watch"] = {viewers, grpc::StatusCode::OK,
                      [this](grpc::ClientContext* ctx) {
                        v1::WatchRequest req;
                        req.set_job_id(job_);
                        auto reader = jobs_->Watch(ctx, req);
                        v1::JobStatus first;
                        if (reader->Read(&first)) {
                          // The stream works: that is all the row asks.
                          ctx->TryCancel();
                          reader->Finish();
                          return grpc::Status::OK;
                        }
                        return reader->Finish();
                      }};
    t[j + "List"] = {viewers, grpc::StatusCode::OK,
                     Unary(jobs_.get(), &J::List, v1::ListRequest())};
    v1::CancelRequest cancel;
    cancel.set_job_id("j404");
    t[j + "Cancel"] = {admins, grpc::StatusCode::NOT_FOUND,
                       Unary(jobs_.get(), &J::Cancel, cancel)};
    v1::FetchResultsRequest fetch;
    fetch.set_job_id(job_);
    t[j + "FetchResults"] = {viewers, grpc::StatusCode::FAILED_PRECONDITION,
                             Unary(jobs_.get(), &J::FetchResults, fetch)};
    t[j + "SubmitSweep"] = {
        admins, grpc::StatusCode::INVALID_ARGUMENT,
        Unary(jobs_.get(), &J::SubmitSweep, v1::SubmitSweepRequest())};
    v1::GetSweepRequest sweep;
    sweep.set_sweep_id("s0000000000000000");
    t[j + "GetSweep"] = {viewers, grpc::StatusCode::NOT_FOUND,
                         Unary(jobs_.get(), &J::GetSweep, sweep)};
    t[j + "ListSweeps"] = {
        viewers, grpc::StatusCode::OK,
        Unary(jobs_.get(), &J::ListSweeps, v1::ListSweepsRequest())};
    return t;
  }

  // Every method of the scoe services, by full name, from their descriptors.
  static std::vector<std::string> AllMethods() {
    std::vector<std::string> out;
    for (const char* name : {v1::WorkerService::service_full_name(),
                             v1::JobService::service_full_name()}) {
      const google::protobuf::ServiceDescriptor* s =
          google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
              name);
      EXPECT_NE(s, nullptr) << name;
      if (s == nullptr) continue;
      for (int i = 0; i < s->method_count(); ++i) {
        out.push_back(
            absl::StrCat("/", s->full_name(), "/", s->method(i)->name()));
      }
    }
    return out;
  }

  std::string job_, worker_id_;
};

TEST_F(RolesTest, EveryRpcWithEveryRoleNoTokenAndAWrongToken) {
  const std::map<std::string, Row> table = Table();
  const std::vector<std::string> methods = AllMethods();
  ASSERT_GE(methods.size(), 14u);
  struct Caller {
    std::string name, token;
    std::optional<TokenRole> role;
  };
  const Caller callers[] = {{"admin", kAdmin, TokenRole::kAdmin},
                            {"worker", kWorker, TokenRole::kWorker},
                            {"viewer", kViewer, TokenRole::kViewer},
                            {"no token", "", std::nullopt},
                            {"a wrong token", "wrong-0000", std::nullopt}};
  for (const std::string& m : methods) {
    auto row = table.find(m);
    ASSERT_NE(row, table.end())
        << m << " has no row in this test: give it its roles here and in "
        << "MethodRoles() (server/services.cc)";
    for (const Caller& c : callers) {
      auto ctx = rpc::MakeContext(c.token, absl::Seconds(20));
      const grpc::Status s = row->second.call(ctx.get());
      const std::string who = m + " by " + c.name + ": " + s.error_message();
      if (!c.role) {
        EXPECT_EQ(s.error_code(), grpc::StatusCode::UNAUTHENTICATED) << who;
        EXPECT_FALSE(s.error_message().empty()) << who;
      } else if (row->second.roles.count(*c.role) > 0) {
        EXPECT_EQ(s.error_code(), row->second.allowed_code) << who;
      } else {
        EXPECT_EQ(s.error_code(), grpc::StatusCode::PERMISSION_DENIED) << who;
        EXPECT_THAT(
            s.error_message(),
            HasSubstr(absl::StrCat("role ", c.name, " may not call ", m)))
            << who;
      }
    }
  }
}

TEST_F(RolesTest, TheServersRoleTableNamesExactlyTheRpcsThereAre) {
  std::set<std::string> served;
  for (const std::string& m : AllMethods()) served.insert(m);
  std::set<std::string> known;
  for (const auto& [m, roles] : MethodRoles()) {
    known.insert(m);
    EXPECT_NE(std::find(roles.begin(), roles.end(), TokenRole::kAdmin),
              roles.end())
        << m << ": admin may call everything";
  }
  EXPECT_EQ(served, known);
}

TEST_F(RolesTest, HealthNeedsNoToken) {
  auto health = grpc::health::v1::Health::NewStub(channel_);
  for (const std::string& service :
       {std::string(), std::string("scoe.v1.WorkerService"),
        std::string("scoe.v1.JobService")}) {
    grpc::health::v1::HealthCheckRequest req;
    req.set_service(service);
    grpc::health::v1::HealthCheckResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(10));
    const grpc::Status s = health->Check(ctx.get(), req, &resp);
    EXPECT_TRUE(s.ok()) << service << ": " << s.error_message();
    EXPECT_EQ(resp.status(), grpc::health::v1::HealthCheckResponse::SERVING);
  }
}

// Without tokens (no --token-file, no --tokens-file) every rpc is open, as
// before roles existed; --token-file's one token is an admin token.
TEST(Roles, AnOpenServerAndASingleTokenServer) {
  TempDir tmp("scoe-roles-open-");
  ASSERT_TRUE(tmp.ok());
  HubOptions o;
  o.data_dir = tmp.path() + "/data";
  Hub hub(o);
  ASSERT_TRUE(hub.Start().ok());
  for (const bool open : {true, false}) {
    auto server = RpcServer::Start(
        &hub, open ? TokenTable() : TokenTable::SingleAdmin("only-one"),
        "127.0.0.1:0", grpc::InsecureServerCredentials());
    ASSERT_TRUE(server.ok()) << server.status();
    rpc::ClientOptions c;
    c.server = absl::StrCat("127.0.0.1:", (*server)->port());
    auto jobs = v1::JobService::NewStub(*rpc::MakeChannel(c));
    v1::SubmitRequest sub;
    *sub.mutable_spec() = testing::TinyJobSpec();
    v1::SubmitResponse resp;
    auto none = rpc::MakeContext("", absl::Seconds(20));
    EXPECT_EQ(jobs->Submit(none.get(), sub, &resp).error_code(),
              open ? grpc::StatusCode::OK : grpc::StatusCode::UNAUTHENTICATED);
    auto admin = rpc::MakeContext("only-one", absl::Seconds(20));
    EXPECT_TRUE(jobs->Submit(admin.get(), sub, &resp).ok());
  }
  hub.Shutdown();
}

}  // namespace
}  // namespace scoe
