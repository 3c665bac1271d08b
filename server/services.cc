// WorkerService and JobService over Hub; see services.h.
#include "server/services.h"

#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "common/domain/layout.h"
#include "common/evolution/job_spec.h"
#include "common/interop/onnx_import.h"
#include "rpc/job_state.h"
#include "rpc/transport.h"

namespace scoe {
namespace {

// A certify job's ONNX upload imported into its certify_model (on the
// spec's layout when it names one, else the file's or the default), before
// the Hub sees the job: a refused upload creates nothing.
absl::StatusOr<v1::SubmitRequest> ImportCertifyUpload(
    const v1::SubmitRequest& req) {
  const std::string& bytes = req.spec().certify_onnx();
  if (bytes.size() > kMaxCertifyUploadBytes) {
    return absl::InvalidArgumentError(
        absl::StrFormat("invalid job spec: certify_onnx: %d bytes (at most %d, "
                        "kMaxCertifyUploadBytes)",
                        bytes.size(), kMaxCertifyUploadBytes));
  }
  if (req.spec().has_certify_model()) {
    return absl::InvalidArgumentError(
        "invalid job spec: certify_onnx and certify_model both set (upload "
        "one model)");
  }
  std::optional<FactoryLayout> layout;
  if (req.spec().has_layout()) {
    auto l = LayoutFromProto(req.spec().layout());
    if (!l.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("invalid job spec: layout: ", l.status().message()));
    }
    layout = *std::move(l);
  }
  auto model = ModelFromOnnx(bytes, layout ? &*layout : nullptr);
  if (!model.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "invalid job spec: certify_onnx: ", model.status().message()));
  }
  v1::SubmitRequest out = req;
  out.mutable_spec()->clear_certify_onnx();
  *out.mutable_spec()->mutable_certify_model() = *std::move(model);
  return out;
}

template <typename T>
grpc::Status Reply(absl::StatusOr<T> result, T* out) {
  if (!result.ok()) return rpc::ToGrpc(result.status());
  *out = std::move(*result);
  return grpc::Status::OK;
}

// A callback method's answer with `status`, nothing left to do.
grpc::ServerUnaryReactor* Answer(grpc::CallbackServerContext* ctx,
                                 const grpc::Status& status) {
  grpc::ServerUnaryReactor* r = ctx->DefaultReactor();
  r->Finish(status);
  return r;
}

// The message pair of one call of a callback method, allocated here
// (grpc::MessageAllocator) rather than by gRPC: the handler owns the
// request, so it may move a learner state out of it, and the pair is
// destroyed only by Release, after the response was sent, so that a
// response may borrow shared immutable bytes until then. One per call, used
// by one thread at a time.
template <typename Request, typename Response>
class CallMessages : public grpc::MessageHolder<Request, Response> {
 public:
  using RequestType = Request;
  using ResponseType = Response;
  CallMessages() {
    this->set_request(&request_);
    this->set_response(&response_);
  }
  void Release() override { delete this; }

 protected:
  Request request_;
  Response response_;
};

// The messages of the call `ctx`, whose method allocates `Messages`.
template <typename Messages>
Messages& MessagesOf(grpc::CallbackServerContext* ctx) {
  return *static_cast<Messages*>(ctx->GetRpcAllocatorState());
}

template <typename Messages>
class AllocatorOf final
    : public grpc::MessageAllocator<typename Messages::RequestType,
                                    typename Messages::ResponseType> {
 public:
  grpc::MessageHolder<typename Messages::RequestType,
                      typename Messages::ResponseType>*
  AllocateMessages() override {
    return new Messages();
  }
};

// LeaseUnit: the response is a LeaseAnswer's (its training unit borrows the
// job's learner state).
class LeaseMessages final
    : public grpc::MessageHolder<v1::LeaseUnitRequest, v1::LeaseUnitResponse> {
 public:
  using RequestType = v1::LeaseUnitRequest;
  using ResponseType = v1::LeaseUnitResponse;
  LeaseMessages() {
    set_request(&request_);
    set_response(&answer_.response());
  }
  void Release() override { delete this; }
  LeaseAnswer& answer() { return answer_; }

 private:
  v1::LeaseUnitRequest request_;
  LeaseAnswer answer_;
};

using CompleteMessages =
    CallMessages<v1::CompleteUnitRequest, v1::CompleteUnitResponse>;

// GetModel: the response borrows the job's model.
class ModelMessages final
    : public CallMessages<v1::GetModelRequest, v1::GetModelResponse> {
 public:
  ~ModelMessages() override {
    if (lent_ != nullptr) response_.unsafe_arena_release_model();
  }
  void Lend(std::shared_ptr<const Model> model) {
    // Only read while lent (serialised): const_cast for protobuf's
    // ownership-transfer API, which takes a mutable pointer.
    response_.unsafe_arena_set_allocated_model(const_cast<Model*>(model.get()));
    lent_ = std::move(model);
  }

 private:
  std::shared_ptr<const Model> lent_;
};

// A LeaseUnit call: answered at once, or, when it must wait, by the Hub's
// poller once work comes or its wait runs out (Hub::StartLease); no thread
// waits for it meanwhile.
class LeasePoll final : public grpc::ServerUnaryReactor {
 public:
  explicit LeasePoll(Hub* hub) : hub_(hub) {}
  // Called from the method handler: gRPC calls neither OnCancel nor OnDone
  // before the handler has returned this reactor, so ticket_ is set before
  // either reads it (a Finish from the poller before that is fine).
  void Start(const v1::LeaseUnitRequest& req, LeaseAnswer* answer) {
    ticket_ = hub_->StartLease(
        req, answer, [this](absl::Status s) { Finish(rpc::ToGrpc(s)); });
  }
  void OnCancel() override {
    if (ticket_ != 0) hub_->CancelLease(ticket_);
  }
  void OnDone() override { delete this; }

 private:
  Hub* const hub_;
  int64_t ticket_ = 0;
};

}  // namespace

const std::map<std::string, std::vector<rpc::TokenRole>>& MethodRoles() {
  using R = rpc::TokenRole;
  static const auto* table = [] {
    auto* t = new std::map<std::string, std::vector<R>>;
    const std::string w =
        absl::StrCat("/", v1::WorkerService::service_full_name(), "/");
    const std::string j =
        absl::StrCat("/", v1::JobService::service_full_name(), "/");
    for (const char* m :
         {"Register", "LeaseUnit", "ExtendLease", "CompleteUnit", "GetModel"}) {
      (*t)[w + m] = {R::kAdmin, R::kWorker};
    }
    for (const char* m :
         {"Get", "Watch", "List", "FetchResults", "GetSweep", "ListSweeps"}) {
      (*t)[j + m] = {R::kAdmin, R::kViewer};
    }
    for (const char* m : {"Submit", "Cancel", "SubmitSweep"}) {
      (*t)[j + m] = {R::kAdmin};
    }
    return t;
  }();
  return *table;
}

grpc::Status Authorize(const grpc::ServerContextBase& ctx,
                       const rpc::TokenTable& tokens,
                       const std::string& method) {
  if (tokens.open()) return grpc::Status::OK;
  const auto& md = ctx.client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "missing 'authorization: Bearer <token>' metadata "
                        "(this server needs a token)");
  }
  const absl::string_view value(it->second.data(), it->second.size());
  constexpr absl::string_view kBearer = "Bearer ";
  if (!absl::StartsWith(value, kBearer)) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "the authorization metadata is not 'Bearer <token>'");
  }
  const std::optional<rpc::TokenRole> role =
      tokens.Find(value.substr(kBearer.size()));
  if (!role) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "wrong token (not one this server knows)");
  }
  const auto& table = MethodRoles();
  auto m = table.find(method);
  std::vector<std::string> allowed;
  if (m != table.end()) {
    for (rpc::TokenRole r : m->second) {
      if (r == *role) return grpc::Status::OK;
      allowed.push_back(rpc::TokenRoleName(r));
    }
  }
  return grpc::Status(
      grpc::StatusCode::PERMISSION_DENIED,
      absl::StrCat("a token of role ", rpc::TokenRoleName(*role),
                   " may not call ", method, " (allowed: ",
                   allowed.empty() ? "no role" : absl::StrJoin(allowed, ", "),
                   ")"));
}

#define SCOE_AUTHORIZE(ctx, service, method)                                \
  if (grpc::Status s = Authorize(                                           \
          *(ctx), *tokens_,                                                 \
          absl::StrCat("/", v1::service::service_full_name(), "/" method)); \
      !s.ok()) {                                                            \
    return s;                                                               \
  }

// The same for a callback method: the refusal is the call's answer.
#define SCOE_AUTHORIZE_CALLBACK(ctx, service, method)                       \
  if (grpc::Status s = Authorize(                                           \
          *(ctx), *tokens_,                                                 \
          absl::StrCat("/", v1::service::service_full_name(), "/" method)); \
      !s.ok()) {                                                            \
    return Answer(ctx, s);                                                  \
  }

WorkerServiceImpl::WorkerServiceImpl(Hub* hub, const rpc::TokenTable* tokens)
    : hub_(hub),
      tokens_(tokens),
      lease_messages_(std::make_unique<AllocatorOf<LeaseMessages>>()),
      complete_messages_(std::make_unique<AllocatorOf<CompleteMessages>>()),
      model_messages_(std::make_unique<AllocatorOf<ModelMessages>>()) {
  SetMessageAllocatorFor_LeaseUnit(lease_messages_.get());
  SetMessageAllocatorFor_CompleteUnit(complete_messages_.get());
  SetMessageAllocatorFor_GetModel(model_messages_.get());
}

grpc::Status WorkerServiceImpl::Register(grpc::ServerContext* ctx,
                                         const v1::RegisterRequest* req,
                                         v1::RegisterResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "Register");
  return Reply(hub_->Register(*req, ctx->peer()), resp);
}

grpc::ServerUnaryReactor* WorkerServiceImpl::LeaseUnit(
    grpc::CallbackServerContext* ctx, const v1::LeaseUnitRequest* req,
    v1::LeaseUnitResponse* /*resp: the answer's*/) {
  SCOE_AUTHORIZE_CALLBACK(ctx, WorkerService, "LeaseUnit");
  auto* poll = new LeasePoll(hub_);
  poll->Start(*req, &MessagesOf<LeaseMessages>(ctx).answer());
  return poll;
}

grpc::Status WorkerServiceImpl::ExtendLease(grpc::ServerContext* ctx,
                                            const v1::ExtendLeaseRequest* req,
                                            v1::ExtendLeaseResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "ExtendLease");
  return Reply(hub_->ExtendLease(*req), resp);
}

grpc::ServerUnaryReactor* WorkerServiceImpl::CompleteUnit(
    grpc::CallbackServerContext* ctx, const v1::CompleteUnitRequest* /*req*/,
    v1::CompleteUnitResponse* resp) {
  SCOE_AUTHORIZE_CALLBACK(ctx, WorkerService, "CompleteUnit");
  // Ours (CompleteMessages): its learner state is moved into the job. The
  // request and response live until the call is done, after Finish.
  v1::CompleteUnitRequest* req = MessagesOf<CompleteMessages>(ctx).request();
  grpc::ServerUnaryReactor* reactor = ctx->DefaultReactor();
  completions_.Run([this, req, resp, reactor]() {
    // Answered once the result's log record is durable, from the store's
    // writer (group commit): this pool's thread does not wait for it.
    hub_->StartComplete(
        std::move(*req),
        [resp, reactor](absl::StatusOr<v1::CompleteUnitResponse> r) {
          reactor->Finish(Reply(std::move(r), resp));
        });
  });
  return reactor;
}

grpc::ServerUnaryReactor* WorkerServiceImpl::GetModel(
    grpc::CallbackServerContext* ctx, const v1::GetModelRequest* req,
    v1::GetModelResponse* /*resp: the messages'*/) {
  SCOE_AUTHORIZE_CALLBACK(ctx, WorkerService, "GetModel");
  absl::StatusOr<std::shared_ptr<const Model>> model = hub_->ModelAt(*req);
  if (!model.ok()) return Answer(ctx, rpc::ToGrpc(model.status()));
  MessagesOf<ModelMessages>(ctx).Lend(*std::move(model));
  return Answer(ctx, grpc::Status::OK);
}

grpc::Status JobServiceImpl::Submit(grpc::ServerContext* ctx,
                                    const v1::SubmitRequest* req,
                                    v1::SubmitResponse* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "Submit");
  if (req->spec().certify_onnx().empty()) {
    return Reply(hub_->Submit(*req), resp);
  }
  auto imported = ImportCertifyUpload(*req);
  if (!imported.ok()) return rpc::ToGrpc(imported.status());
  return Reply(hub_->Submit(*imported), resp);
}

grpc::Status JobServiceImpl::Get(grpc::ServerContext* ctx,
                                 const v1::GetJobRequest* req,
                                 v1::JobStatus* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "Get");
  return Reply(hub_->Get(req->job_id()), resp);
}

grpc::Status JobServiceImpl::Watch(grpc::ServerContext* ctx,
                                   const v1::WatchRequest* req,
                                   grpc::ServerWriter<v1::JobStatus>* writer) {
  SCOE_AUTHORIZE(ctx, JobService, "Watch");
  int64_t seq = -1;
  absl::Time last_sent = absl::InfinitePast();
  while (!ctx->IsCancelled()) {
    // At most ~5 events per second: wait out the rest of 200 ms first.
    const absl::Duration since = absl::Now() - last_sent;
    if (since < absl::Milliseconds(200))
      absl::SleepFor(absl::Milliseconds(200) - since);
    auto st = hub_->WaitForChange(req->job_id(), &seq, absl::Seconds(2));
    if (!st.ok()) return rpc::ToGrpc(st.status());
    if (!writer->Write(*st)) return grpc::Status::OK;  // the client went away
    last_sent = absl::Now();
    if (rpc::JobEnded(st->state())) return grpc::Status::OK;
  }
  return grpc::Status(grpc::StatusCode::CANCELLED, "watch cancelled");
}

grpc::Status JobServiceImpl::List(grpc::ServerContext* ctx,
                                  const v1::ListRequest* req,
                                  v1::ListResponse* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "List");
  *resp = hub_->List();
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::Cancel(grpc::ServerContext* ctx,
                                    const v1::CancelRequest* req,
                                    v1::JobStatus* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "Cancel");
  return Reply(hub_->Cancel(req->job_id()), resp);
}

grpc::Status JobServiceImpl::SubmitSweep(grpc::ServerContext* ctx,
                                         const v1::SubmitSweepRequest* req,
                                         v1::SubmitSweepResponse* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "SubmitSweep");
  return Reply(hub_->SubmitSweep(*req), resp);
}

grpc::Status JobServiceImpl::GetSweep(grpc::ServerContext* ctx,
                                      const v1::GetSweepRequest* req,
                                      v1::SweepStatus* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "GetSweep");
  return Reply(hub_->GetSweep(req->sweep_id()), resp);
}

grpc::Status JobServiceImpl::ListSweeps(grpc::ServerContext* ctx,
                                        const v1::ListSweepsRequest* req,
                                        v1::ListSweepsResponse* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "ListSweeps");
  *resp = hub_->ListSweeps();
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::FetchResults(grpc::ServerContext* ctx,
                                          const v1::FetchResultsRequest* req,
                                          v1::FetchResultsResponse* resp) {
  SCOE_AUTHORIZE(ctx, JobService, "FetchResults");
  return Reply(hub_->FetchResults(req->job_id()), resp);
}

}  // namespace scoe
