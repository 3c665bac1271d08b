#include "client/remote.h"

#include "absl/strings/str_cat.h"
#include "client/cli_common.h"
#include "client/job_options.h"
#include "common/base/text_proto.h"
#include "rpc/tokens.h"

namespace scoe::cli {

void Remote::Add(CLI::App* cmd, bool server_env) {
  // The environment variables let a container or a shell session set the
  // server once (docker-compose's cli service does).
  CLI::Option* server =
      cmd->add_option("--server", client.server,
                      "scoe-server address (default 127.0.0.1:50051)");
  if (server_env) server->envname("SCOE_SERVER");
  cmd->add_option("--tls-ca", client.tls_ca,
                  "PEM CA of the server's certificate (enables TLS)")
      ->envname("SCOE_TLS_CA");
  cmd->add_option("--tls-cert", client.tls_cert,
                  "PEM client certificate, for a server with --tls-client-ca");
  cmd->add_option("--tls-key", client.tls_key, "PEM key of --tls-cert");
  // No --token: a token on a command line is visible to every local user
  // (ps). The file must be the user's own, mode 0600 or 0400; without it the
  // token comes from $SCOE_TOKEN, if set.
  cmd->add_option("--token-file", client.token_file,
                  "Read the token (admin, or viewer for reads) from this file "
                  "(mode 0600 or 0400, yours; else $SCOE_TOKEN)")
      ->envname("SCOE_TOKEN_FILE");
}

absl::StatusOr<Connection> Connection::Open(const Remote& remote) {
  auto t = rpc::LoadClientToken(remote.client.token, remote.client.token_file);
  if (!t.ok()) return t.status();
  auto ch = rpc::MakeChannel(remote.client);
  if (!ch.ok()) return ch.status();
  return Connection(&remote, *std::move(t), v1::JobService::NewStub(*ch));
}

absl::Status RpcError(const Remote& r, const grpc::Status& s) {
  const auto code = static_cast<absl::StatusCode>(s.error_code());
  return absl::Status(
      code, absl::StrCat(r.client.server, ": ", absl::StatusCodeToString(code),
                         ": ", s.error_message()));
}

int RpcFail(const Remote& r, const grpc::Status& s) {
  return Fail(RpcError(r, s));
}

absl::Status WriteFetchedResults(const v1::FetchResultsResponse& resp,
                                 const std::string& dir) {
  for (const v1::ResultFile& f : resp.files()) {
    if (f.name().empty() || f.name().find('/') != std::string::npos ||
        f.name()[0] == '.') {
      return absl::InvalidArgumentError(
          absl::StrCat("server sent a file named '", f.name(), "'"));
    }
  }
  if (auto m = MakeDirs(dir); !m.ok()) return m;
  const v1::ResultFile* summary = nullptr;
  for (const v1::ResultFile& f : resp.files()) {
    if (f.name() == "summary.txt") {
      summary = &f;
      continue;
    }
    if (auto w = WriteFileAtomic(dir + "/" + f.name(), f.content()); !w.ok())
      return w;
  }
  if (summary != nullptr)
    return WriteFileAtomic(dir + "/summary.txt", summary->content());
  return absl::OkStatus();
}

}  // namespace scoe::cli
