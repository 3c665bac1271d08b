#include "worker/server_link.h"

#include <utility>

#include "rpc/transport.h"

namespace scoe::worker {

bool Retryable(const absl::Status& s) {
  return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s) ||
         absl::IsResourceExhausted(s) || absl::IsAborted(s) ||
         absl::IsInternal(s) || absl::IsUnknown(s);
}

std::vector<LeasedUnit> TakeUnits(v1::LeaseUnitResponse& resp) {
  std::vector<LeasedUnit> got;
  if (!resp.has_unit()) return got;
  got.push_back(LeasedUnit{std::move(*resp.mutable_unit()), resp.lease_id()});
  for (v1::LeasedUnit& m : *resp.mutable_more()) {
    got.push_back(LeasedUnit{std::move(*m.mutable_unit()), m.lease_id()});
  }
  return got;
}

v1::CompleteUnitRequest Completion(const WorkUnit& unit, int64_t lease_id,
                                   UnitResult result) {
  v1::CompleteUnitRequest req;
  req.set_lease_id(lease_id);
  result.set_job_id(unit.job_id());
  result.set_unit_id(unit.unit_id());
  *req.mutable_result() = std::move(result);
  return req;
}

ServerLink::ServerLink(std::shared_ptr<grpc::Channel> channel,
                       std::string token)
    : stub_(v1::WorkerService::NewStub(channel)), token_(std::move(token)) {}

template <typename Resp, typename Req, typename Rpc>
absl::StatusOr<Resp> ServerLink::Call(Rpc rpc, const Req& req,
                                      absl::Duration deadline) {
  Resp resp;
  auto ctx = rpc::MakeContext(token_, deadline);
  absl::Status s = rpc::FromGrpc((stub_.get()->*rpc)(ctx.get(), req, &resp));
  if (!s.ok()) return s;
  return resp;
}

absl::StatusOr<v1::RegisterResponse> ServerLink::Register(
    v1::Role role, const std::string& name, const std::string& numerics) {
  v1::RegisterRequest req;
  req.set_role(role);
  req.set_name(name);
  req.set_numerics_fingerprint(numerics);
  return Call<v1::RegisterResponse>(&v1::WorkerService::Stub::Register, req,
                                    absl::Seconds(10));
}

absl::StatusOr<v1::LeaseUnitResponse> ServerLink::Lease(
    const v1::LeaseUnitRequest& req) {
  v1::LeaseUnitResponse resp;
  auto ctx = rpc::MakeContext(token_, absl::Seconds(15));
  {
    absl::MutexLock lock(&lease_mu_);
    lease_ctx_ = ctx.get();
  }
  const grpc::Status g = stub_->LeaseUnit(ctx.get(), req, &resp);
  {
    absl::MutexLock lock(&lease_mu_);
    lease_ctx_ = nullptr;
  }
  if (absl::Status s = rpc::FromGrpc(g); !s.ok()) return s;
  return resp;
}

void ServerLink::CancelLease() {
  absl::MutexLock lock(&lease_mu_);
  if (lease_ctx_ != nullptr) lease_ctx_->TryCancel();
}

absl::Status ServerLink::Extend(const std::string& worker_id,
                                int64_t lease_id) {
  v1::ExtendLeaseRequest req;
  req.set_worker_id(worker_id);
  req.set_lease_id(lease_id);
  return Call<v1::ExtendLeaseResponse>(&v1::WorkerService::Stub::ExtendLease,
                                       req, absl::Seconds(5))
      .status();
}

absl::StatusOr<Model> ServerLink::GetModel(const std::string& job,
                                           int64_t version) {
  v1::GetModelRequest req;
  req.set_job_id(job);
  req.set_version(version);
  auto resp = Call<v1::GetModelResponse>(&v1::WorkerService::Stub::GetModel,
                                         req, absl::Seconds(30));
  if (!resp.ok()) return resp.status();
  return std::move(*resp->mutable_model());
}

absl::StatusOr<bool> ServerLink::Complete(const v1::CompleteUnitRequest& req,
                                          absl::Duration deadline) {
  auto resp = Call<v1::CompleteUnitResponse>(
      &v1::WorkerService::Stub::CompleteUnit, req, deadline);
  if (!resp.ok()) return resp.status();
  return resp->accepted();
}

}  // namespace scoe::worker
