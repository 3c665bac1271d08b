// scoe-server: runs SCoE jobs for a pool of pull-based workers. Serves
// scoe.v1.WorkerService and scoe.v1.JobService on --listen, persists every
// job under --data-dir and resumes unfinished ones on start. SIGINT/SIGTERM
// shut it down (in-flight work is simply issued again after a restart).
#include <malloc.h>

#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "flags/cli_flags.h"
#include "grpcpp/grpcpp.h"
#include "prometheus/exposer.h"
#include "rpc/tokens.h"
#include "rpc/transport.h"
#include "server/hub.h"
#include "server/lab/lab_server.h"
#include "server/rpc_server.h"

namespace {

int Fail(const std::string& msg) {
  std::fprintf(stderr, "scoe-server: %s\n", msg.c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  // Freed memory is kept for reuse, not handed back to the kernel: by
  // default glibc maps a block over its (moving) threshold fresh and unmaps
  // it on free, and trims a heap whose free top passes 128 KiB, so every
  // training unit's megabytes (its learner state received and sent, a
  // checkpoint's learner file) would touch fresh pages, about 10 us per
  // 4 KiB on these machines. Blocks up to 32 MiB (glibc's ceiling) come from
  // the heaps, and the heaps are not trimmed below 1 GiB of free memory; the
  // peak resident memory is what it was.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // Debian's Abseil is built with its mutex deadlock detection on, which
  // keeps a graph of lock orders on every Lock (a few percent of the
  // server's CPU); the lock order is the code's (hub.h), checked by the
  // tests, which keep the detection.
  absl::SetMutexDeadlockDetectionMode(absl::OnDeadlockCycle::kIgnore);
  CLI::App app{"scoe-server: the SCoE job server"};
  std::string listen = "127.0.0.1:50051";
  std::string data_dir;
  std::optional<double> lease_flag;          // default 30
  std::optional<double> checkpoint_seconds;  // default 10
  std::optional<int64_t> checkpoint_units;   // default 2000
  std::string tls_cert, tls_key, tls_client_ca, token_file, tokens_file,
      metrics_listen, port_file, http_listen, http_port_file;
  app.add_option("--listen", listen,
                 "gRPC listen address HOST:PORT (port 0: any free port)");
  app.add_option("--data-dir", data_dir, "Where jobs are persisted")
      ->required();
  scoe::flags::AddNumber(
      &app, "--lease-seconds", &lease_flag, 0.1, 86400.0,
      "Lease duration without ExtendLease, 0.1..86400 seconds (default 30)");
  scoe::flags::AddNumber(
      &app, "--checkpoint-seconds", &checkpoint_seconds, 0.0, 86400.0,
      "A running job's full checkpoint at the first phase boundary this "
      "long after its last one (or --checkpoint-units), and at its end; the "
      "results between are in its write-ahead log. 0..86400 seconds "
      "(default 10; 0: at every phase boundary)");
  scoe::flags::AddNumber<int64_t>(
      &app, "--checkpoint-units", &checkpoint_units, 0, 100000000,
      "... or once this many results were logged since it, 0..100000000 "
      "(default 2000; 0: at every phase boundary)");
  app.add_option("--tls-cert", tls_cert,
                 "PEM server certificate (enables TLS)");
  app.add_option("--tls-key", tls_key, "PEM private key of --tls-cert");
  app.add_option("--tls-client-ca", tls_client_ca,
                 "PEM CA: require and verify client certificates (mutual TLS)");
  app.add_option("--token-file", token_file,
                 "File holding one bearer token with every right (mode 0600 "
                 "or 0400, owned by this process's user)");
  app.add_option("--tokens-file", tokens_file,
                 "File of `ROLE TOKEN` lines, ROLE admin, worker or viewer "
                 "(mode 0600 or 0400, owned by this process's user)");
  app.add_option("--metrics-listen", metrics_listen,
                 "HOST:PORT of the Prometheus endpoint /metrics (port 0: any "
                 "free port; off by default)");
  app.add_option("--port-file", port_file,
                 "Write the bound gRPC port here (for scripts)");
  app.add_option("--http-listen", http_listen,
                 "HOST:PORT of the Lab, the read-only web view and JSON API "
                 "(port 0: any free port; off by default)");
  app.add_option("--http-port-file", http_port_file,
                 "Write the Lab's bound port here (for scripts)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  const double lease_seconds = lease_flag.value_or(30);
  if (!token_file.empty() && !tokens_file.empty()) {
    return Fail(
        "--token-file (one token with every right) and --tokens-file (tokens "
        "with roles) exclude each other: give the admin token a line `admin "
        "TOKEN` in the tokens file");
  }
  scoe::rpc::TokenTable tokens;
  if (!token_file.empty()) {
    auto text = scoe::rpc::ReadSecretFile(token_file);
    if (!text.ok()) return Fail(text.status().ToString());
    auto t = scoe::rpc::CleanToken(*text, "--token-file " + token_file);
    if (!t.ok()) return Fail(t.status().ToString());
    tokens = scoe::rpc::TokenTable::SingleAdmin(*std::move(t));
  } else if (!tokens_file.empty()) {
    auto t = scoe::rpc::TokenTable::Load(tokens_file);
    if (!t.ok()) return Fail(t.status().ToString());
    tokens = *std::move(t);
  }

  // Signals go to a dedicated thread (blocked everywhere else).
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  std::signal(SIGPIPE, SIG_IGN);

  scoe::HubOptions opts;
  opts.data_dir = data_dir;
  opts.lease = absl::Seconds(lease_seconds);
  if (checkpoint_seconds)
    opts.checkpoint_every = absl::Seconds(*checkpoint_seconds);
  if (checkpoint_units) opts.checkpoint_every_units = *checkpoint_units;
  if (auto s = scoe::ValidateHubOptions(opts); !s.ok())
    return Fail(s.ToString());
  scoe::Hub hub(opts);
  if (auto s = hub.Start(); !s.ok()) return Fail(s.ToString());

  std::shared_ptr<grpc::ServerCredentials> creds;
  if (tls_cert.empty() != tls_key.empty())
    return Fail("--tls-cert and --tls-key go together");
  if (!tls_cert.empty()) {
    auto cert = scoe::rpc::ReadPem(tls_cert);
    auto key = scoe::rpc::ReadPem(tls_key);
    if (!cert.ok()) return Fail(cert.status().ToString());
    if (!key.ok()) return Fail(key.status().ToString());
    grpc::SslServerCredentialsOptions ssl(
        tls_client_ca.empty()
            ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
            : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
    ssl.pem_key_cert_pairs.push_back({*key, *cert});
    if (!tls_client_ca.empty()) {
      auto ca = scoe::rpc::ReadPem(tls_client_ca);
      if (!ca.ok()) return Fail(ca.status().ToString());
      ssl.pem_root_certs = *ca;
    }
    creds = grpc::SslServerCredentials(ssl);
  } else {
    creds = grpc::InsecureServerCredentials();
  }

  auto rpc_server = scoe::RpcServer::Start(&hub, tokens, listen, creds);
  if (!rpc_server.ok()) return Fail(rpc_server.status().ToString());
  scoe::RpcServer& server = **rpc_server;
  const int port = server.port();

  // The exposer serves hub.metrics_registry() (prometheus-cpp) on /metrics.
  std::unique_ptr<prometheus::Exposer> metrics;
  if (!metrics_listen.empty()) {
    try {
      metrics = std::make_unique<prometheus::Exposer>(metrics_listen, 1);
    } catch (const std::exception& e) {
      return Fail(absl::StrCat("cannot serve metrics on ", metrics_listen, ": ",
                               e.what()));
    }
    metrics->RegisterCollectable(hub.metrics_registry());
    const std::vector<int> ports = metrics->GetListeningPorts();
    std::fprintf(stderr, "scoe-server: metrics on port %d\n",
                 ports.empty() ? 0 : ports[0]);
  }
  // The Lab (server/lab/lab_server.h): the same tokens as the gRPC
  // services; admin and viewer tokens log in.
  std::unique_ptr<scoe::lab::LabServer> lab;
  if (!http_listen.empty()) {
    auto started = scoe::lab::LabServer::Start(&hub, http_listen, tokens);
    if (!started.ok()) return Fail(started.status().ToString());
    lab = std::move(*started);
    const std::string lab_host = http_listen.substr(0, http_listen.rfind(':'));
    std::fprintf(stderr, "scoe-server: the Lab on http://%s:%d/%s\n",
                 lab_host.c_str(), lab->port(),
                 tokens.open() ? "" : " (token required)");
    if (!http_port_file.empty()) {
      std::ofstream(http_port_file + ".tmp") << lab->port() << "\n";
      std::rename((http_port_file + ".tmp").c_str(), http_port_file.c_str());
    }
  }
  const std::string host = listen.substr(0, listen.rfind(':'));
  std::fprintf(
      stderr,
      "scoe-server: listening on %s:%d (%s%s), data in %s, leases %.1fs\n",
      host.c_str(), port, tls_cert.empty() ? "plaintext" : "TLS",
      tokens.open() ? ""
                    : absl::StrCat(", ", tokens.size(), " token",
                                   tokens.size() == 1 ? "" : "s", " with roles")
                          .c_str(),
      data_dir.c_str(), lease_seconds);
  if (!port_file.empty()) {
    std::ofstream(port_file + ".tmp") << port << "\n";
    std::rename((port_file + ".tmp").c_str(), port_file.c_str());
  }

  std::thread waiter([&]() {
    int sig = 0;
    sigwait(&sigs, &sig);
    std::fprintf(stderr, "scoe-server: signal %d, shutting down\n", sig);
    server.SetServing(false);
    hub.Shutdown();
    server.Shutdown(absl::Seconds(2));
  });
  server.Wait();
  waiter.join();
  lab.reset();
  metrics.reset();
  std::fprintf(stderr, "scoe-server: stopped\n");
  return 0;
}
