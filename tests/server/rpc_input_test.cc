// Bad input to the server over a real channel (issue 25 item 6), beyond what
// the hub fuzz target feeds the Hub directly: scoe-server's gRPC server
// (RpcServer) on loopback with one small running job, then messages at and
// above the message size limit, bytes that are not the request type, unknown
// job ids for every rpc that takes one, completions for units never issued,
// of the wrong shape or from another worker, and wrong model versions. Each
// must be refused with a status naming the problem and leave every job's
// status (List over the wire, the hub fuzz invariant of
// tests/testing/hub_checks.h) exactly as it was.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/runner/unit_runner.h"
#include "gmock/gmock.h"
#include "google/protobuf/descriptor.h"
#include "grpcpp/generic/generic_stub.h"
#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "server/hub.h"
#include "server/rpc_server.h"
#include "tests/server/rpc_fixture.h"
#include "tests/testing/hub_checks.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

class RpcInputTest : public testing::RpcFixture {
 protected:
  void SetUp() override {
    ASSERT_NO_FATAL_FAILURE(StartServer(rpc::TokenTable()));
    v1::SubmitRequest sub;
    *sub.mutable_spec() = testing::TinyJobSpec();
    v1::SubmitResponse job;
    ASSERT_TRUE(
        Call(&v1::JobService::Stub::Submit, jobs_.get(), sub, &job).ok());
    job_ = job.job_id();
    for (v1::Role role : {v1::ROLE_LEARNER, v1::ROLE_EVALUATOR}) {
      v1::RegisterRequest reg;
      reg.set_role(role);
      reg.set_name("input-test");
      v1::RegisterResponse me;
      ASSERT_TRUE(
          Call(&v1::WorkerService::Stub::Register, workers_.get(), reg, &me)
              .ok());
      (role == v1::ROLE_LEARNER ? learner_ : evaluator_) = me.worker_id();
    }
  }

  template <typename Stub, typename Req, typename Resp>
  static grpc::Status Call(grpc::Status (Stub::*method)(grpc::ClientContext*,
                                                        const Req&, Resp*),
                           Stub* stub, const Req& req, Resp* resp) {
    auto ctx = rpc::MakeContext("", absl::Seconds(60));
    return (stub->*method)(ctx.get(), req, resp);
  }

  // Every job's status as `scoe list` sees it, over the wire.
  v1::ListResponse Statuses() {
    v1::ListResponse all;
    const grpc::Status s =
        Call(&v1::JobService::Stub::List, jobs_.get(), v1::ListRequest(), &all);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return testing::StableStatuses(all);
  }

  // `s` is `code` with a message holding `names`, and no job changed since
  // `before`.
  void ExpectRefused(const grpc::Status& s, grpc::StatusCode code,
                     const std::string& names, const v1::ListResponse& before,
                     const std::string& what) {
    EXPECT_EQ(s.error_code(), code) << what << ": " << s.error_message();
    EXPECT_THAT(s.error_message(), HasSubstr(names)) << what;
    EXPECT_EQ(testing::StatusDiff(before, Statuses()), "") << what;
  }

  // Leases units until one of `role` comes (the job's first phase may be
  // either kind); fails the test after a few seconds.
  v1::LeaseUnitResponse Lease(const std::string& worker) {
    v1::LeaseUnitRequest req;
    req.set_worker_id(worker);
    req.set_wait_ms(5000);
    v1::LeaseUnitResponse resp;
    const grpc::Status s =
        Call(&v1::WorkerService::Stub::LeaseUnit, workers_.get(), req, &resp);
    EXPECT_TRUE(s.ok()) << s.error_message();
    return resp;
  }

  // The honest result of `u` (runs it, as a worker would).
  UnitResult Run(const WorkUnit& u) {
    UnitResult r;
    r.set_job_id(u.job_id());
    r.set_unit_id(u.unit_id());
    if (u.has_train()) {
      auto t = runner_.RunTrain(u.train());
      EXPECT_TRUE(t.ok()) << t.status();
      if (t.ok()) *r.mutable_train() = *t;
    } else {
      v1::GetModelRequest m;
      m.set_job_id(u.job_id());
      m.set_version(u.eval().model_version());
      v1::GetModelResponse model;
      EXPECT_TRUE(
          Call(&v1::WorkerService::Stub::GetModel, workers_.get(), m, &model)
              .ok());
      auto e = runner_.RunEval(u.eval(), model.model());
      EXPECT_TRUE(e.ok()) << e.status();
      if (e.ok()) *r.mutable_eval() = *e;
    }
    return r;
  }

  std::string job_, learner_, evaluator_;
  UnitRunner runner_;
};

// A RegisterRequest of exactly `bytes` bytes on the wire (2^21 to 2^28): the
// role (2 bytes), the name's tag (1) and length (4), and the name.
v1::RegisterRequest RegisterOfSize(size_t bytes) {
  v1::RegisterRequest req;
  req.set_role(v1::ROLE_EVALUATOR);
  req.set_name(std::string(bytes - 7, 'n'));
  return req;
}

TEST_F(RpcInputTest, MessagesAtAndAboveTheSizeLimit) {
  const v1::ListResponse before = Statuses();
  // A channel that sends anything, so that the server's limit is the one
  // that speaks.
  grpc::ChannelArguments args;
  args.SetMaxSendMessageSize(-1);
  args.SetMaxReceiveMessageSize(rpc::kMaxMessageBytes);
  auto big = v1::WorkerService::NewStub(grpc::CreateCustomChannel(
      address_, grpc::InsecureChannelCredentials(), args));
  v1::RegisterResponse resp;

  // At the limit: the server takes the message and the Hub refuses its
  // content.
  const v1::RegisterRequest at = RegisterOfSize(rpc::kMaxMessageBytes);
  ASSERT_EQ(at.ByteSizeLong(), static_cast<size_t>(rpc::kMaxMessageBytes));
  ExpectRefused(Call(&v1::WorkerService::Stub::Register, big.get(), at, &resp),
                grpc::StatusCode::INVALID_ARGUMENT, "(at most 256)", before,
                "a message of exactly the limit");
  // One byte above: refused by the transport.
  const v1::RegisterRequest above = RegisterOfSize(rpc::kMaxMessageBytes + 1);
  ASSERT_EQ(above.ByteSizeLong(),
            static_cast<size_t>(rpc::kMaxMessageBytes) + 1);
  ExpectRefused(
      Call(&v1::WorkerService::Stub::Register, big.get(), above, &resp),
      grpc::StatusCode::RESOURCE_EXHAUSTED,
      absl::StrCat(rpc::kMaxMessageBytes + 1, " vs. ", rpc::kMaxMessageBytes),
      before, "a message one byte above the limit");
  // Our own channel does not even send it.
  ExpectRefused(
      Call(&v1::WorkerService::Stub::Register, workers_.get(), above, &resp),
      grpc::StatusCode::RESOURCE_EXHAUSTED, "larger than max", before,
      "the client's own limit");

  // A job spec just under the limit: a huge name, refused by validation and
  // not stored.
  v1::SubmitRequest sub;
  *sub.mutable_spec() = testing::TinyJobSpec();
  sub.mutable_spec()->set_name(std::string(rpc::kMaxMessageBytes - 1024, 'x'));
  v1::SubmitResponse job;
  auto jobs = v1::JobService::NewStub(grpc::CreateCustomChannel(
      address_, grpc::InsecureChannelCredentials(), args));
  ExpectRefused(Call(&v1::JobService::Stub::Submit, jobs.get(), sub, &job),
                grpc::StatusCode::INVALID_ARGUMENT, "name: ", before,
                "a spec with a 64 MiB name");
  // A completion above the limit.
  v1::CompleteUnitRequest done;
  done.set_worker_id(std::string(rpc::kMaxMessageBytes, 'w'));
  done.mutable_result()->set_job_id(job_);
  done.mutable_result()->mutable_eval();
  v1::CompleteUnitResponse cresp;
  ExpectRefused(
      Call(&v1::WorkerService::Stub::CompleteUnit, big.get(), done, &cresp),
      grpc::StatusCode::RESOURCE_EXHAUSTED, "larger than max", before,
      "a completion above the limit");
}

// Sends `bytes` as the one request message of `method` (any kind: a
// generic streaming call serves unary and server-streaming rpcs alike) and
// returns the call's status.
grpc::Status SendRaw(const std::shared_ptr<grpc::Channel>& channel,
                     const std::string& method, const std::string& bytes) {
  grpc::GenericStub stub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
  grpc::CompletionQueue cq;
  void* tag = nullptr;
  bool ok = false;
  auto call = stub.PrepareCall(&ctx, method, &cq);
  grpc::Slice slice(bytes);
  grpc::ByteBuffer request(&slice, 1);
  grpc::Status status;
  call->StartCall(reinterpret_cast<void*>(1));
  cq.Next(&tag, &ok);
  if (ok) {
    call->Write(request, reinterpret_cast<void*>(2));
    cq.Next(&tag, &ok);
    call->WritesDone(reinterpret_cast<void*>(3));
    cq.Next(&tag, &ok);
  }
  call->Finish(&status, reinterpret_cast<void*>(4));
  cq.Next(&tag, &ok);
  return status;
}

// Bytes that do not parse as the request, sent to every rpc of both
// services (their descriptors).
TEST_F(RpcInputTest, BytesThatAreNotTheRequestType) {
  const v1::ListResponse before = Statuses();
  const std::string garbage[] = {
      std::string("\xff\xff\xff\xff\xff\xff\xff\xff\xff\xff\x01", 11),
      std::string("\x0a\x7f\x01", 3),  // a length past the end
      std::string("\x0b", 1),          // a group that never ends
  };
  int methods = 0;
  for (const char* service : {v1::WorkerService::service_full_name(),
                              v1::JobService::service_full_name()}) {
    const google::protobuf::ServiceDescriptor* sd =
        google::protobuf::DescriptorPool::generated_pool()->FindServiceByName(
            service);
    ASSERT_NE(sd, nullptr);
    for (int m = 0; m < sd->method_count(); ++m, ++methods) {
      const std::string method =
          absl::StrCat("/", sd->full_name(), "/", sd->method(m)->name());
      for (const std::string& bytes : garbage) {
        ExpectRefused(
            SendRaw(channel_, method, bytes),
            grpc::StatusCode::INVALID_ARGUMENT,
            absl::StrCat("the request to ", method, " is not a valid ",
                         sd->method(m)->input_type()->full_name()),
            before,
            absl::StrCat(method, " with ", bytes.size(), " bytes of garbage"));
      }
    }
  }
  EXPECT_GE(methods, 14);
  EXPECT_EQ(SendRaw(channel_, "/scoe.v1.JobService/Nope", "").error_code(),
            grpc::StatusCode::UNIMPLEMENTED);
}

TEST_F(RpcInputTest, UnknownJobIdsForEveryRpcThatTakesOne) {
  const v1::ListResponse before = Statuses();
  for (const std::string& id : {std::string("j404"), std::string("")}) {
    const auto code = id.empty() ? grpc::StatusCode::INVALID_ARGUMENT
                                 : grpc::StatusCode::NOT_FOUND;
    const std::string names = id.empty() ? "job_id is empty" : "'j404'";
    v1::GetJobRequest get;
    get.set_job_id(id);
    v1::CancelRequest cancel;
    cancel.set_job_id(id);
    v1::FetchResultsRequest fetch;
    fetch.set_job_id(id);
    v1::GetModelRequest model;
    model.set_job_id(id);
    v1::CompleteUnitRequest done;
    done.set_worker_id(evaluator_);
    done.mutable_result()->set_job_id(id);
    done.mutable_result()->set_unit_id(1);
    done.mutable_result()->mutable_eval();
    v1::JobStatus st;
    v1::FetchResultsResponse files;
    v1::GetModelResponse m;
    v1::CompleteUnitResponse d;
    using J = v1::JobService::Stub;
    using W = v1::WorkerService::Stub;
    const std::pair<std::string, grpc::Status> calls[] = {
        {"Get", Call(&J::Get, jobs_.get(), get, &st)},
        {"Cancel", Call(&J::Cancel, jobs_.get(), cancel, &st)},
        {"FetchResults", Call(&J::FetchResults, jobs_.get(), fetch, &files)},
        {"GetModel", Call(&W::GetModel, workers_.get(), model, &m)},
        {"CompleteUnit", Call(&W::CompleteUnit, workers_.get(), done, &d)},
    };
    for (const auto& [rpc, status] : calls) {
      ExpectRefused(status, code, names, before, rpc + " " + id);
    }
    v1::WatchRequest watch;
    watch.set_job_id(id);
    auto ctx = rpc::MakeContext("", absl::Seconds(30));
    auto reader = jobs_->Watch(ctx.get(), watch);
    EXPECT_FALSE(reader->Read(&st));
    ExpectRefused(reader->Finish(), code, names, before, "Watch " + id);
  }
  v1::GetSweepRequest sweep;
  sweep.set_sweep_id("s0123456789abcdef");
  v1::SweepStatus ss;
  ExpectRefused(Call(&v1::JobService::Stub::GetSweep, jobs_.get(), sweep, &ss),
                grpc::StatusCode::NOT_FOUND, "s0123456789abcdef", before,
                "GetSweep of an unknown sweep");
  // Unknown workers and leases.
  v1::LeaseUnitRequest lease;
  lease.set_worker_id("w404");
  v1::LeaseUnitResponse l;
  ExpectRefused(
      Call(&v1::WorkerService::Stub::LeaseUnit, workers_.get(), lease, &l),
      grpc::StatusCode::NOT_FOUND, "'w404'", before, "LeaseUnit by w404");
  lease.set_worker_id(evaluator_);
  lease.set_wait_ms(-1);
  ExpectRefused(
      Call(&v1::WorkerService::Stub::LeaseUnit, workers_.get(), lease, &l),
      grpc::StatusCode::INVALID_ARGUMENT, "wait_ms is -1", before,
      "LeaseUnit with a negative wait");
  v1::ExtendLeaseRequest extend;
  extend.set_worker_id(evaluator_);
  extend.set_lease_id(424242);
  v1::ExtendLeaseResponse e;
  ExpectRefused(
      Call(&v1::WorkerService::Stub::ExtendLease, workers_.get(), extend, &e),
      grpc::StatusCode::NOT_FOUND, "424242", before, "ExtendLease of 424242");
}

TEST_F(RpcInputTest, CompletionsThatDoNotMatchTheirUnit) {
  // The job's first unit (whichever kind its first phase issues).
  v1::LeaseUnitResponse held = Lease(evaluator_);
  std::string holder = evaluator_, other = learner_;
  if (!held.has_unit()) {
    held = Lease(learner_);
    std::swap(holder, other);
  }
  ASSERT_TRUE(held.has_unit());
  const WorkUnit& u = held.unit();
  const UnitResult honest = Run(u);
  ASSERT_TRUE(honest.has_train() || honest.has_eval());
  const v1::ListResponse before = Statuses();

  auto complete = [&](const UnitResult& r, const std::string& worker,
                      v1::CompleteUnitResponse* resp) {
    v1::CompleteUnitRequest req;
    req.set_worker_id(worker);
    req.set_lease_id(held.lease_id());
    *req.mutable_result() = r;
    return Call(&v1::WorkerService::Stub::CompleteUnit, workers_.get(), req,
                resp);
  };
  v1::CompleteUnitResponse resp;
  {
    UnitResult r = honest;
    r.set_unit_id(u.unit_id() + 100000);
    ExpectRefused(complete(r, holder, &resp), grpc::StatusCode::NOT_FOUND,
                  "was never issued", before, "a unit never issued");
  }
  {
    UnitResult r = honest;
    r.clear_train();
    r.clear_eval();
    ExpectRefused(complete(r, holder, &resp),
                  grpc::StatusCode::INVALID_ARGUMENT, "neither train nor eval",
                  before, "a result with neither kind");
  }
  {
    UnitResult r = honest;
    if (u.has_eval()) {
      r.mutable_train();
    } else {
      r.mutable_eval();
    }
    ExpectRefused(complete(r, holder, &resp),
                  grpc::StatusCode::INVALID_ARGUMENT,
                  absl::StrCat("unit ", u.unit_id()), before,
                  "a result of the other kind");
  }
  if (u.has_eval()) {
    UnitResult r = honest;
    r.mutable_eval()->mutable_outcomes()->RemoveLast();
    ExpectRefused(complete(r, other, &resp), grpc::StatusCode::INVALID_ARGUMENT,
                  "outcomes for", before,
                  "one outcome too few, from another worker");
    r = honest;
    r.mutable_eval()->mutable_outcomes(0)->set_steps(-3);
    ExpectRefused(complete(r, holder, &resp),
                  grpc::StatusCode::INVALID_ARGUMENT, "is impossible", before,
                  "an impossible outcome");
    v1::GetModelRequest m;
    m.set_job_id(job_);
    m.set_version(u.eval().model_version() + 7);
    v1::GetModelResponse model;
    ExpectRefused(
        Call(&v1::WorkerService::Stub::GetModel, workers_.get(), m, &model),
        grpc::StatusCode::FAILED_PRECONDITION, "is not the current one", before,
        "a model version that is not the job's");
  } else {
    UnitResult r = honest;
    r.mutable_train()->mutable_episodes()->RemoveLast();
    ExpectRefused(complete(r, other, &resp), grpc::StatusCode::INVALID_ARGUMENT,
                  absl::StrCat("unit ", u.unit_id()), before,
                  "a training result one episode short, from another worker");
  }

  // After every refusal the honest result is still accepted, once; a second
  // time it is an ignored duplicate that changes only the duplicate count.
  ASSERT_TRUE(complete(honest, holder, &resp).ok());
  EXPECT_TRUE(resp.accepted());
  const v1::ListResponse done = Statuses();
  ASSERT_EQ(done.jobs_size(), 1);
  EXPECT_EQ(done.jobs(0).units_completed(),
            before.jobs(0).units_completed() + 1);
  ASSERT_TRUE(complete(honest, other, &resp).ok());
  EXPECT_FALSE(resp.accepted());
  const v1::ListResponse again = Statuses();
  EXPECT_EQ(testing::StatusDiff(testing::WithoutDuplicates(done),
                                testing::WithoutDuplicates(again)),
            "");
  EXPECT_EQ(again.jobs(0).duplicate_completions(),
            done.jobs(0).duplicate_completions() + 1);
}

}  // namespace
}  // namespace scoe
