// What every remote `scoe` command shares: the flags that reach scoe-server
// (--server, TLS, token), the error convention for failed calls, and writing
// a fetched results directory.
#ifndef SCOE_CLIENT_REMOTE_H_
#define SCOE_CLIENT_REMOTE_H_

#include <memory>
#include <string>
#include <utility>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"

namespace scoe::cli {

struct Remote {
  rpc::ClientOptions client;
  // `server_env`: --server defaults to $SCOE_SERVER (false for a command
  // that --server switches to its remote form, `scoe certify`).
  void Add(CLI::App* cmd, bool server_env = true);
};

// "<server>: <CODE>: <message>" of a failed call, with the call's code.
absl::Status RpcError(const Remote& r, const grpc::Status& s);
// Prints RpcError's message as "scoe: ..." and returns kExitUsage.
int RpcFail(const Remote& r, const grpc::Status& s);

// The one way a remote command talks to the JobService: the token and the
// channel, resolved once per command, and each unary call with a fresh
// context, its deadline and the token, its failure as RpcError. One command
// uses it from one thread.
class Connection {
 public:
  // Errors name the token file or the server.
  static absl::StatusOr<Connection> Open(const Remote& remote);

  template <typename Request, typename Response>
  absl::Status Call(grpc::Status (v1::JobService::Stub::*method)(
                        grpc::ClientContext*, const Request&, Response*),
                    const Request& request, Response* response,
                    absl::Duration timeout) const {
    auto ctx = Context(timeout);
    grpc::Status s = (stub_.get()->*method)(ctx.get(), request, response);
    if (!s.ok()) return RpcError(*remote_, s);
    return absl::OkStatus();
  }
  // For streaming calls (Watch): a fresh context with the token.
  std::unique_ptr<grpc::ClientContext> Context(absl::Duration timeout) const {
    return rpc::MakeContext(token_, timeout);
  }
  v1::JobService::Stub& stub() const { return *stub_; }

 private:
  Connection(const Remote* remote, std::string token,
             std::unique_ptr<v1::JobService::Stub> stub)
      : remote_(remote), token_(std::move(token)), stub_(std::move(stub)) {}

  const Remote* remote_;  // outlives the connection
  std::string token_;
  std::unique_ptr<v1::JobService::Stub> stub_;
};

// Writes the files of FetchResults into `dir` (created if needed), each
// atomically and summary.txt last, so a directory with summary.txt is
// complete. Refuses file names that are not plain base names.
absl::Status WriteFetchedResults(const v1::FetchResultsResponse& resp,
                                 const std::string& dir);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_REMOTE_H_
