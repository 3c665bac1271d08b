// The gRPC server of scoe-server as scoe-server runs it: WorkerService and
// JobService over a Hub, behind the token table's roles, with the message
// size limits of rpc/transport.h, the standard health service (no token
// needed, so that probes can ask) and server reflection. scoe-server's main
// and the in-process tests build it the same way, through Start. A request
// whose bytes do not parse is answered INVALID_ARGUMENT naming the rpc and
// its request type (gRPC alone says INTERNAL with no message).
//
// Threading: gRPC's threads call the services; SetServing and Shutdown may be
// called from any thread.
#ifndef SCOE_SERVER_RPC_SERVER_H_
#define SCOE_SERVER_RPC_SERVER_H_

#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "rpc/tokens.h"
#include "server/hub.h"
#include "server/services.h"

namespace scoe {

class RpcServer final {
 public:
  // Serves `hub` on `listen` ("HOST:PORT"; port 0: any free port). `hub`
  // must outlive the server.
  static absl::StatusOr<std::unique_ptr<RpcServer>> Start(
      Hub* hub, rpc::TokenTable tokens, const std::string& listen,
      std::shared_ptr<grpc::ServerCredentials> creds);
  ~RpcServer();
  RpcServer(const RpcServer&) = delete;
  RpcServer& operator=(const RpcServer&) = delete;

  int port() const { return port_; }
  // The health service's answer for "" and each scoe service.
  void SetServing(bool serving);
  // Finishes calls in flight for up to `grace`, then cancels them.
  void Shutdown(absl::Duration grace);
  // Returns once Shutdown has finished.
  void Wait();

 private:
  RpcServer(Hub* hub, rpc::TokenTable tokens);

  const rpc::TokenTable tokens_;
  WorkerServiceImpl workers_;
  JobServiceImpl jobs_;
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
};

}  // namespace scoe

#endif  // SCOE_SERVER_RPC_SERVER_H_
