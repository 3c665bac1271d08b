// The gRPC face of scoe-server: WorkerService and JobService as thin wrappers
// around Hub. Each rpc checks that the bearer token's role may call it (when
// the server has tokens; MethodRoles() says who may call what) and converts
// the Hub's absl::Status with rpc::ToGrpc — nothing else.
#ifndef SCOE_SERVER_SERVICES_H_
#define SCOE_SERVER_SERVICES_H_

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "grpcpp/support/message_allocator.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/tokens.h"
#include "server/call_pool.h"
#include "server/hub.h"

namespace scoe {

// Every rpc of WorkerService and JobService by its full name
// ("/scoe.v1.WorkerService/Register"), with the roles that may call it
// (admin may call everything). An rpc missing here is refused to every role.
const std::map<std::string, std::vector<rpc::TokenRole>>& MethodRoles();

// Whether the call in `ctx` may run `method` (a key of MethodRoles()): always
// OK for an open table; UNAUTHENTICATED without `authorization: Bearer
// <token>` metadata or with a token the table does not know;
// PERMISSION_DENIED, naming the token's role and the roles allowed, for a
// known token whose role may not call it.
grpc::Status Authorize(const grpc::ServerContextBase& ctx,
                       const rpc::TokenTable& tokens,
                       const std::string& method);

// LeaseUnit, GetModel and CompleteUnit are callback (asynchronous) methods:
// a LeaseUnit long poll that waits holds no thread (Hub::StartLease), a
// lease's learner state and a model are sent from the job's shared bytes
// without a copy, and a completion's learner state is moved into the job,
// not copied; completions run on a pool of their own (CallPool), so that
// gRPC's callback threads never wait for a checkpoint or a job's end, and an
// accepted one is answered by the store's writer once its record of the
// job's result log is durable (Hub::StartComplete), holding no thread
// meanwhile. The other rpcs are synchronous.
class WorkerServiceImpl final
    : public v1::WorkerService::WithCallbackMethod_LeaseUnit<
          v1::WorkerService::WithCallbackMethod_CompleteUnit<
              v1::WorkerService::WithCallbackMethod_GetModel<
                  v1::WorkerService::Service>>> {
 public:
  WorkerServiceImpl(Hub* hub, const rpc::TokenTable* tokens);
  grpc::Status Register(grpc::ServerContext* ctx,
                        const v1::RegisterRequest* req,
                        v1::RegisterResponse* resp) override;
  grpc::ServerUnaryReactor* LeaseUnit(grpc::CallbackServerContext* ctx,
                                      const v1::LeaseUnitRequest* req,
                                      v1::LeaseUnitResponse* resp) override;
  grpc::Status ExtendLease(grpc::ServerContext* ctx,
                           const v1::ExtendLeaseRequest* req,
                           v1::ExtendLeaseResponse* resp) override;
  grpc::ServerUnaryReactor* CompleteUnit(
      grpc::CallbackServerContext* ctx, const v1::CompleteUnitRequest* req,
      v1::CompleteUnitResponse* resp) override;
  grpc::ServerUnaryReactor* GetModel(grpc::CallbackServerContext* ctx,
                                     const v1::GetModelRequest* req,
                                     v1::GetModelResponse* resp) override;

 private:
  Hub* const hub_;
  const rpc::TokenTable* const tokens_;  // outlives the service
  // Where gRPC gets each call's messages from (services.cc); they outlive
  // the server (RpcServer shuts it down before destroying this).
  std::unique_ptr<
      grpc::MessageAllocator<v1::LeaseUnitRequest, v1::LeaseUnitResponse>>
      lease_messages_;
  std::unique_ptr<
      grpc::MessageAllocator<v1::CompleteUnitRequest, v1::CompleteUnitResponse>>
      complete_messages_;
  std::unique_ptr<
      grpc::MessageAllocator<v1::GetModelRequest, v1::GetModelResponse>>
      model_messages_;
  // Runs the completions (which may block for milliseconds) off gRPC's
  // callback threads; destroyed first, once the server has shut down.
  CallPool completions_{4};
};

class JobServiceImpl final : public v1::JobService::Service {
 public:
  JobServiceImpl(Hub* hub, const rpc::TokenTable* tokens)
      : hub_(hub), tokens_(tokens) {}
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
  const rpc::TokenTable* const tokens_;  // outlives the service
};

}  // namespace scoe

#endif  // SCOE_SERVER_SERVICES_H_
