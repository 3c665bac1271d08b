// The gRPC face of scoe-server: WorkerService and JobService as thin wrappers
// around Hub. Each rpc checks the bearer token (when one is configured) and
// converts the Hub's absl::Status with rpc::ToGrpc — nothing else.
#ifndef SCOE_SERVER_SERVICES_H_
#define SCOE_SERVER_SERVICES_H_

#include <string>

#include "proto/scoe_service.grpc.pb.h"
#include "server/hub.h"

namespace scoe {

// UNAUTHENTICATED unless `ctx` carries `authorization: Bearer <token>`
// (always OK when `token` is empty).
grpc::Status CheckToken(const grpc::ServerContext& ctx,
                        const std::string& token);

class WorkerServiceImpl final : public v1::WorkerService::Service {
 public:
  WorkerServiceImpl(Hub* hub, std::string token)
      : hub_(hub), token_(std::move(token)) {}
  grpc::Status Register(grpc::ServerContext* ctx,
                        const v1::RegisterRequest* req,
                        v1::RegisterResponse* resp) override;
  grpc::Status LeaseUnit(grpc::ServerContext* ctx,
                         const v1::LeaseUnitRequest* req,
                         v1::LeaseUnitResponse* resp) override;
  grpc::Status ExtendLease(grpc::ServerContext* ctx,
                           const v1::ExtendLeaseRequest* req,
                           v1::ExtendLeaseResponse* resp) override;
  grpc::Status CompleteUnit(grpc::ServerContext* ctx,
                            const v1::CompleteUnitRequest* req,
                            v1::CompleteUnitResponse* resp) override;
  grpc::Status GetModel(grpc::ServerContext* ctx,
                        const v1::GetModelRequest* req,
                        v1::GetModelResponse* resp) override;

 private:
  Hub* const hub_;
  const std::string token_;
};

class JobServiceImpl final : public v1::JobService::Service {
 public:
  JobServiceImpl(Hub* hub, std::string token)
      : hub_(hub), token_(std::move(token)) {}
  grpc::Status Submit(grpc::ServerContext* ctx, const v1::SubmitRequest* req,
                      v1::SubmitResponse* resp) override;
  grpc::Status Get(grpc::ServerContext* ctx, const v1::GetJobRequest* req,
                   v1::JobStatus* resp) override;
  grpc::Status Watch(grpc::ServerContext* ctx, const v1::WatchRequest* req,
                     grpc::ServerWriter<v1::JobStatus>* writer) override;
  grpc::Status List(grpc::ServerContext* ctx, const v1::ListRequest* req,
                    v1::ListResponse* resp) override;
  grpc::Status Cancel(grpc::ServerContext* ctx, const v1::CancelRequest* req,
                      v1::JobStatus* resp) override;
  grpc::Status FetchResults(grpc::ServerContext* ctx,
                            const v1::FetchResultsRequest* req,
                            v1::FetchResultsResponse* resp) override;
  grpc::Status SubmitSweep(grpc::ServerContext* ctx,
                           const v1::SubmitSweepRequest* req,
                           v1::SubmitSweepResponse* resp) override;
  grpc::Status GetSweep(grpc::ServerContext* ctx,
                        const v1::GetSweepRequest* req,
                        v1::SweepStatus* resp) override;
  grpc::Status ListSweeps(grpc::ServerContext* ctx,
                          const v1::ListSweepsRequest* req,
                          v1::ListSweepsResponse* resp) override;

 private:
  Hub* const hub_;
  const std::string token_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_SERVICES_H_
