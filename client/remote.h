// What every remote `scoe` command shares: the flags that reach scoe-server
// (--server, TLS, token), the error convention for failed calls, and writing
// a fetched results directory.
#ifndef SCOE_CLIENT_REMOTE_H_
#define SCOE_CLIENT_REMOTE_H_

#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"

namespace scoe::cli {

struct Remote {
  rpc::ClientOptions client;
  void Add(CLI::App* cmd);
  // Connects lazily; errors name the server. Stores the token to send.
  absl::StatusOr<std::unique_ptr<v1::JobService::Stub>> Stub(
      std::string* token) const;
};

// Prints "scoe: <server>: <CODE>: <message>" and returns kExitUsage.
int RpcFail(const Remote& r, const grpc::Status& s);

// Writes the files of FetchResults into `dir` (created if needed), each
// atomically and summary.txt last, so a directory with summary.txt is
// complete. Refuses file names that are not plain base names.
absl::Status WriteFetchedResults(const v1::FetchResultsResponse& resp,
                                 const std::string& dir);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_REMOTE_H_
