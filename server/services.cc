// WorkerService and JobService over Hub; see services.h.
#include "server/services.h"

#include "absl/time/clock.h"
#include "rpc/job_state.h"
#include "rpc/transport.h"

namespace scoe {
namespace {

template <typename T>
grpc::Status Reply(absl::StatusOr<T> result, T* out) {
  if (!result.ok()) return rpc::ToGrpc(result.status());
  *out = std::move(*result);
  return grpc::Status::OK;
}

// Compares without an early exit, so timing does not reveal a prefix.
bool SameSecret(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= a[i] ^ b[i];
  return diff == 0;
}

}  // namespace

grpc::Status CheckToken(const grpc::ServerContext& ctx,
                        const std::string& token) {
  if (token.empty()) return grpc::Status::OK;
  const auto& md = ctx.client_metadata();
  auto it = md.find("authorization");
  if (it == md.end()) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        "missing 'authorization: Bearer <token>' metadata");
  }
  if (!SameSecret(std::string(it->second.data(), it->second.size()),
                  "Bearer " + token)) {
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED, "wrong token");
  }
  return grpc::Status::OK;
}

#define SCOE_CHECK_TOKEN(ctx)                                 \
  if (grpc::Status s = CheckToken(*(ctx), token_); !s.ok()) { \
    return s;                                                 \
  }

grpc::Status WorkerServiceImpl::Register(grpc::ServerContext* ctx,
                                         const v1::RegisterRequest* req,
                                         v1::RegisterResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->Register(*req, ctx->peer()), resp);
}

grpc::Status WorkerServiceImpl::LeaseUnit(grpc::ServerContext* ctx,
                                          const v1::LeaseUnitRequest* req,
                                          v1::LeaseUnitResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->LeaseUnit(*req), resp);
}

grpc::Status WorkerServiceImpl::ExtendLease(grpc::ServerContext* ctx,
                                            const v1::ExtendLeaseRequest* req,
                                            v1::ExtendLeaseResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->ExtendLease(*req), resp);
}

grpc::Status WorkerServiceImpl::CompleteUnit(grpc::ServerContext* ctx,
                                             const v1::CompleteUnitRequest* req,
                                             v1::CompleteUnitResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->CompleteUnit(*req), resp);
}

grpc::Status WorkerServiceImpl::GetModel(grpc::ServerContext* ctx,
                                         const v1::GetModelRequest* req,
                                         v1::GetModelResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->GetModel(*req), resp);
}

grpc::Status JobServiceImpl::Submit(grpc::ServerContext* ctx,
                                    const v1::SubmitRequest* req,
                                    v1::SubmitResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->Submit(*req), resp);
}

grpc::Status JobServiceImpl::Get(grpc::ServerContext* ctx,
                                 const v1::GetJobRequest* req,
                                 v1::JobStatus* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->Get(req->job_id()), resp);
}

grpc::Status JobServiceImpl::Watch(grpc::ServerContext* ctx,
                                   const v1::WatchRequest* req,
                                   grpc::ServerWriter<v1::JobStatus>* writer) {
  SCOE_CHECK_TOKEN(ctx);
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
  SCOE_CHECK_TOKEN(ctx);
  *resp = hub_->List();
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::Cancel(grpc::ServerContext* ctx,
                                    const v1::CancelRequest* req,
                                    v1::JobStatus* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->Cancel(req->job_id()), resp);
}

grpc::Status JobServiceImpl::SubmitSweep(grpc::ServerContext* ctx,
                                         const v1::SubmitSweepRequest* req,
                                         v1::SubmitSweepResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->SubmitSweep(*req), resp);
}

grpc::Status JobServiceImpl::GetSweep(grpc::ServerContext* ctx,
                                      const v1::GetSweepRequest* req,
                                      v1::SweepStatus* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->GetSweep(req->sweep_id()), resp);
}

grpc::Status JobServiceImpl::ListSweeps(grpc::ServerContext* ctx,
                                        const v1::ListSweepsRequest* req,
                                        v1::ListSweepsResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  *resp = hub_->ListSweeps();
  return grpc::Status::OK;
}

grpc::Status JobServiceImpl::FetchResults(grpc::ServerContext* ctx,
                                          const v1::FetchResultsRequest* req,
                                          v1::FetchResultsResponse* resp) {
  SCOE_CHECK_TOKEN(ctx);
  return Reply(hub_->FetchResults(req->job_id()), resp);
}

}  // namespace scoe
