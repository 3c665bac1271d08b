// A worker's calls to scoe-server's WorkerService: one method per rpc, each
// with a fresh context, the worker's token and the deadline the worker has
// always used, the answer converted to absl::Status (rpc/transport.h). Used
// by the Worker (worker.h) and by the tests' simulated evaluators, so that
// both speak the protocol the same way.
//
// Threading: the stub is thread-safe; so is every method.
#ifndef SCOE_WORKER_SERVER_LINK_H_
#define SCOE_WORKER_SERVER_LINK_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "proto/scoe_service.grpc.pb.h"

namespace scoe::worker {

// Errors worth trying again later (the server is down, busy or restarting),
// as opposed to a refusal.
bool Retryable(const absl::Status& s);

// One leased unit, from the lease to its completion.
struct LeasedUnit {
  WorkUnit unit;
  int64_t lease_id = 0;
};

// Every unit of a LeaseUnitResponse (the first, then `more`), moved out.
std::vector<LeasedUnit> TakeUnits(v1::LeaseUnitResponse& resp);

// The request that hands in `result` for the unit leased as `lease_id`.
v1::CompleteUnitRequest Completion(const WorkUnit& unit, int64_t lease_id,
                                   UnitResult result);

class ServerLink {
 public:
  // `token`: sent with every call (empty: none).
  ServerLink(std::shared_ptr<grpc::Channel> channel, std::string token);

  // Deadline 10 s.
  absl::StatusOr<v1::RegisterResponse> Register(v1::Role role,
                                                const std::string& name,
                                                const std::string& numerics);
  // Deadline 15 s (a long poll waits at most req.wait_ms on the server).
  absl::StatusOr<v1::LeaseUnitResponse> Lease(const v1::LeaseUnitRequest& req);
  // Cancels the Lease call in flight, if there is one: it returns CANCELLED
  // at once. Callable from any thread (not from a signal handler); a Lease
  // that starts after it is not affected.
  void CancelLease();
  // Deadline 5 s.
  absl::Status Extend(const std::string& worker_id, int64_t lease_id);
  // The model version `version` of job `job`. Deadline 30 s.
  absl::StatusOr<Model> GetModel(const std::string& job, int64_t version);
  // Whether the server accepted the result (false: a duplicate, ignored).
  absl::StatusOr<bool> Complete(const v1::CompleteUnitRequest& req,
                                absl::Duration deadline = absl::Seconds(60));

 private:
  // One unary rpc of the stub (a member function pointer) with a fresh
  // context.
  template <typename Resp, typename Req, typename Rpc>
  absl::StatusOr<Resp> Call(Rpc rpc, const Req& req, absl::Duration deadline);

  const std::unique_ptr<v1::WorkerService::Stub> stub_;
  const std::string token_;
  absl::Mutex lease_mu_;
  // The context of the Lease call in flight (null: none).
  grpc::ClientContext* lease_ctx_ ABSL_GUARDED_BY(lease_mu_) = nullptr;
};

}  // namespace scoe::worker

#endif  // SCOE_WORKER_SERVER_LINK_H_
