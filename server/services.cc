// WorkerService and JobService over Hub; see services.h.
#include "server/services.h"

#include <optional>
#include <string>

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

grpc::Status Authorize(const grpc::ServerContext& ctx,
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

grpc::Status WorkerServiceImpl::Register(grpc::ServerContext* ctx,
                                         const v1::RegisterRequest* req,
                                         v1::RegisterResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "Register");
  return Reply(hub_->Register(*req, ctx->peer()), resp);
}

grpc::Status WorkerServiceImpl::LeaseUnit(grpc::ServerContext* ctx,
                                          const v1::LeaseUnitRequest* req,
                                          v1::LeaseUnitResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "LeaseUnit");
  return Reply(hub_->LeaseUnit(*req), resp);
}

grpc::Status WorkerServiceImpl::ExtendLease(grpc::ServerContext* ctx,
                                            const v1::ExtendLeaseRequest* req,
                                            v1::ExtendLeaseResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "ExtendLease");
  return Reply(hub_->ExtendLease(*req), resp);
}

grpc::Status WorkerServiceImpl::CompleteUnit(grpc::ServerContext* ctx,
                                             const v1::CompleteUnitRequest* req,
                                             v1::CompleteUnitResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "CompleteUnit");
  return Reply(hub_->CompleteUnit(*req), resp);
}

grpc::Status WorkerServiceImpl::GetModel(grpc::ServerContext* ctx,
                                         const v1::GetModelRequest* req,
                                         v1::GetModelResponse* resp) {
  SCOE_AUTHORIZE(ctx, WorkerService, "GetModel");
  return Reply(hub_->GetModel(*req), resp);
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
