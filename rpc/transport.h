// Transport settings of the SCoE protocol shared by scoe-server, scoe-worker
// and the scoe CLI: message size limits, deadlines, TLS credentials, the
// bearer token on each call (rpc/tokens.h finds it), and the one place where
// absl::Status becomes grpc::Status (and back). Stateless functions, safe
// from any thread.
#ifndef SCOE_RPC_TRANSPORT_H_
#define SCOE_RPC_TRANSPORT_H_

#include <memory>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/time/time.h"
#include "grpcpp/grpcpp.h"
#include "proto/scoe_service.pb.h"

namespace scoe::rpc {

// Both ends: a TrainUnit/TrainResult carries a ~3.3 MB LearnerState and
// FetchResults ships model + learner; 64 MiB leaves 10x headroom and still
// refuses absurd messages (RESOURCE_EXHAUSTED).
inline constexpr int kMaxMessageBytes = 64 << 20;

absl::Status FromGrpc(const grpc::Status& s);
grpc::Status ToGrpc(const absl::Status& s);

// How a client reaches the server.
struct ClientOptions {
  std::string server = "127.0.0.1:50051";
  std::string tls_ca;  // PEM file of the CA that signed the server's cert;
                       // empty: plaintext
  // PEM certificate and key this client presents (mutual TLS, for a server
  // started with --tls-client-ca); both or neither; only with tls_ca.
  std::string tls_cert;
  std::string tls_key;
  // The bearer token, resolved by rpc::LoadClientToken (rpc/tokens.h): the
  // file `token_file` (mode 0600 or 0400, the process's own), else `token`
  // (set by code, never from a command line), else $SCOE_TOKEN; none: no
  // token is sent.
  std::string token;
  std::string token_file;
};

// A channel with the message limits and credentials of `o`.
absl::StatusOr<std::shared_ptr<grpc::Channel>> MakeChannel(
    const ClientOptions& o);
// A fresh context with a deadline `timeout` from now and the token (if any).
std::unique_ptr<grpc::ClientContext> MakeContext(const std::string& token,
                                                 absl::Duration timeout);

absl::StatusOr<std::string> ReadPem(const std::string& path);

}  // namespace scoe::rpc

#endif  // SCOE_RPC_TRANSPORT_H_
