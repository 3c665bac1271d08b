// scoe-worker: pulls units from scoe-server and runs them (worker/worker.h:
// the roles, the pipelined loop, retries and registration). This file is
// its command line and its signals: the first SIGTERM/SIGINT stops leasing
// and lets the units in hand finish and be handed in; a second one abandons
// them (their leases simply expire on the server).
// Test hooks (hidden from --help, for tests/deploy/chaos_test.py):
// --numerics-fingerprint-override and --test-resend-completions (each
// SIGUSR1 asks for the next accepted completion to be sent once more at
// once, each SIGUSR2 for one to be sent again two lease periods later).
#include <csignal>
#include <cstdio>
#include <memory>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/strings/str_cat.h"
#include "common/nn/numerics.h"
#include "flags/cli_flags.h"
#include "worker/worker.h"

namespace {

// The worker the signal handlers reach; set before they are installed.
scoe::worker::Worker* g_worker = nullptr;
void OnSignal(int) { g_worker->Stop(); }
void OnResendNow(int) { g_worker->ResendNow(); }
void OnResendLate(int) { g_worker->ResendLate(); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"scoe-worker: runs SCoE work units for scoe-server"};
  scoe::worker::WorkerOptions o;
  std::string role;
  app.add_option("--server", o.client.server,
                 "Server address HOST:PORT (default 127.0.0.1:50051)");
  app.add_option("--role", role, "learner or evaluator")
      ->required()
      ->check(CLI::IsMember({"learner", "evaluator"}));
  app.add_option("--tls-ca", o.client.tls_ca,
                 "PEM CA of the server's certificate (enables TLS)");
  app.add_option("--tls-cert", o.client.tls_cert,
                 "PEM client certificate, for a server with --tls-client-ca");
  app.add_option("--tls-key", o.client.tls_key, "PEM key of --tls-cert");
  app.add_option("--token-file", o.client.token_file,
                 "Read the worker (or admin) token from this file (mode 0600 "
                 "or 0400, this process's own; else $SCOE_TOKEN)")
      ->envname("SCOE_TOKEN_FILE");
  app.add_option("--name", o.name,
                 "Name in the server's logs (default host:pid)");
  scoe::flags::AddNumber<int64_t>(
      &app, "--max-units", &o.max_units, 1, 1000000000,
      "Exit after this many units, 1..1000000000 (default: never)");
  scoe::flags::AddNumber<int>(
      &app, "--train-threads", &o.train_threads, 1, 2,
      "Learner role: 1, or 2 (default) to run the target network's forward "
      "pass on a second core; results are identical");
  scoe::flags::AddNumber<int>(&app, "--depth", &o.depth, 0, 16,
                              "Units leased ahead of the running one, 0..16 "
                              "(default: 1 for evaluators, 0 for learners)");
  scoe::flags::AddNumber<int>(
      &app, "--lease-units", &o.lease_units, 1, 64,
      "Evaluators: most units per lease response, 1..64 (default 16)");
  scoe::flags::AddNumber<int>(
      &app, "--lease-scenarios", &o.lease_scenarios, 1, 1000000,
      "Evaluators: scenarios per lease response, about, 1..1000000 (default "
      "1000; the first unit is always whole)");
  // A test hook, not for production: hidden from --help (empty group).
  app.add_option("--numerics-fingerprint-override", o.numerics_override,
                 "Test hook: register with this numerics fingerprint instead "
                 "of this binary's own")
      ->group("");
  app.add_flag("--test-resend-completions", o.test_resend,
               "Test hook: on SIGUSR1 send the next accepted completion again "
               "at once, on SIGUSR2 again two lease periods later")
      ->group("");
  app.set_version_flag(
      "--version",
      [] {
        return absl::StrCat("scoe-worker ", scoe::nn::NumericsDescription());
      },
      "Print this binary's numerics fingerprint and kernel path, and exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  o.role =
      role == "learner" ? scoe::v1::ROLE_LEARNER : scoe::v1::ROLE_EVALUATOR;
  auto worker = scoe::worker::Worker::Create(o);
  if (!worker.ok()) {
    std::fprintf(stderr, "scoe-worker: %s\n",
                 worker.status().ToString().c_str());
    return 2;
  }
  g_worker = worker->get();
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  if (o.test_resend) {
    struct sigaction now {
    }, late{};
    now.sa_handler = OnResendNow;
    late.sa_handler = OnResendLate;
    sigaction(SIGUSR1, &now, nullptr);
    sigaction(SIGUSR2, &late, nullptr);
  }
  // Why a run ends early is in the worker's log already.
  return (*worker)->Run().ok() ? 0 : 2;
}
