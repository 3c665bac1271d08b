// scoe-worker: pulls units from scoe-server and runs them. --role learner runs
// training units (the learner state travels with the unit, so the worker keeps
// nothing between units); --role evaluator runs greedy evaluation units with
// the lockstep engine, fetching each model version once (a small cache).
//
// The loop: lease -> run (extending the lease from a second thread while the
// unit runs) -> complete. While the server is unreachable it retries with
// exponential backoff, and registers again when the server no longer knows
// it. The first SIGTERM/SIGINT lets the current unit finish and be handed in;
// a second one abandons it (its lease simply expires on the server).
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <utility>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "common/cli_flags.h"
#include "common/local_runner.h"
#include "proto/rpc_common.h"
#include "proto/scoe_service.grpc.pb.h"

namespace scoe {
namespace {

std::atomic<int> g_signals{0};
void OnSignal(int) { g_signals.fetch_add(1); }
bool Stopping() { return g_signals.load() > 0; }

template <typename... Args>
void Log(const std::string& who, const absl::FormatSpec<Args...>& format,
         const Args&... args) {
  std::fprintf(
      stderr, "%s scoe-worker %s: %s\n",
      absl::FormatTime("%H:%M:%E3S", absl::Now(), absl::UTCTimeZone()).c_str(),
      who.c_str(), absl::StrFormat(format, args...).c_str());
}

bool Retryable(const absl::Status& s) {
  return absl::IsUnavailable(s) || absl::IsDeadlineExceeded(s) ||
         absl::IsResourceExhausted(s) || absl::IsAborted(s) ||
         absl::IsInternal(s) || absl::IsUnknown(s);
}

// Exponential backoff with jitter: 100 ms doubling to 5 s.
class Backoff {
 public:
  void Reset() { next_ = absl::Milliseconds(100); }
  void Sleep() {
    std::uniform_real_distribution<double> jitter(0.5, 1.0);
    const absl::Duration d = next_ * jitter(rng_);
    const absl::Time end = absl::Now() + d;
    while (absl::Now() < end && g_signals.load() < 2)
      absl::SleepFor(absl::Milliseconds(20));
    next_ = std::min(next_ * 2, absl::Seconds(5));
  }

 private:
  absl::Duration next_ = absl::Milliseconds(100);
  std::mt19937 rng_{static_cast<unsigned>(getpid())};
};

struct WorkerOptions {
  rpc::ClientOptions client;
  std::string role;
  std::string name;
  std::optional<int64_t> max_units;  // not given: unlimited
  // Learner role: 2 runs the target network's forward pass on a second core
  // (bit-identical to 1). Not given: 2.
  std::optional<int> train_threads;
};

class Worker {
 public:
  Worker(WorkerOptions o, std::shared_ptr<grpc::Channel> channel,
         std::string token)
      : o_(std::move(o)),
        stub_(v1::WorkerService::NewStub(channel)),
        token_(std::move(token)),
        role_(o_.role == "learner" ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR) {}

  int Run() {
    int64_t units = 0;
    while (!Stopping()) {
      if (worker_id_.empty() && !Register()) break;
      v1::LeaseUnitRequest req;
      req.set_worker_id(worker_id_);
      req.set_wait_ms(1000);
      v1::LeaseUnitResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(15));
      absl::Status s = rpc::FromGrpc(stub_->LeaseUnit(ctx.get(), req, &resp));
      if (absl::IsNotFound(s)) {
        Log(o_.name, "server does not know %s (restarted?): registering again",
            worker_id_);
        worker_id_.clear();
        continue;
      }
      if (!s.ok()) {
        if (!Retryable(s)) {
          Log(o_.name, "lease failed: %s", s.ToString());
          return 2;
        }
        Log(o_.name, "server unreachable (%s); retrying", s.ToString());
        backoff_.Sleep();
        continue;
      }
      backoff_.Reset();
      if (!resp.has_unit()) continue;
      RunUnit(resp);
      ++units;
      if (o_.max_units && units >= *o_.max_units) break;
    }
    Log(o_.name, "stopping after %d units", units);
    return 0;
  }

 private:
  bool Register() {
    while (!Stopping()) {
      v1::RegisterRequest req;
      req.set_role(role_);
      req.set_name(o_.name);
      v1::RegisterResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(10));
      absl::Status s = rpc::FromGrpc(stub_->Register(ctx.get(), req, &resp));
      if (s.ok()) {
        worker_id_ = resp.worker_id();
        Log(o_.name, "registered with %s as %s (%s)", o_.client.server,
            worker_id_, o_.role);
        backoff_.Reset();
        return true;
      }
      if (!Retryable(s)) {
        Log(o_.name, "register refused: %s", s.ToString());
        return false;
      }
      Log(o_.name, "waiting for server %s (%s)", o_.client.server, s.message());
      backoff_.Sleep();
    }
    return false;
  }

  absl::StatusOr<std::shared_ptr<const Model>> ModelFor(const std::string& job,
                                                        int64_t version) {
    auto key = std::make_pair(job, version);
    if (auto it = models_.find(key); it != models_.end()) return it->second;
    v1::GetModelRequest req;
    req.set_job_id(job);
    req.set_version(version);
    v1::GetModelResponse resp;
    auto ctx = rpc::MakeContext(token_, absl::Seconds(30));
    absl::Status s = rpc::FromGrpc(stub_->GetModel(ctx.get(), req, &resp));
    if (!s.ok()) return s;
    auto model =
        std::make_shared<const Model>(std::move(*resp.mutable_model()));
    models_[key] = model;
    order_.push_back(key);
    while (order_.size() > 4) {
      models_.erase(order_.front());
      order_.pop_front();
    }
    return model;
  }

  // Extends the lease every third of its duration until stopped.
  class Extender {
   public:
    Extender(Worker* w, int64_t lease_id, int64_t lease_ms) : w_(w) {
      thread_ = std::thread([this, lease_id, lease_ms]() {
        const absl::Duration every =
            absl::Milliseconds(std::max<int64_t>(lease_ms / 3, 50));
        absl::MutexLock lock(&mu_);
        while (!done_) {
          if (cv_.WaitWithTimeout(&mu_, every) && done_) break;
          if (done_) break;
          mu_.Unlock();
          v1::ExtendLeaseRequest req;
          req.set_worker_id(w_->worker_id_);
          req.set_lease_id(lease_id);
          v1::ExtendLeaseResponse resp;
          auto ctx = rpc::MakeContext(w_->token_, absl::Seconds(5));
          grpc::Status s = w_->stub_->ExtendLease(ctx.get(), req, &resp);
          if (!s.ok())
            Log(w_->o_.name, "extend lease %d: %s", lease_id,
                s.error_message());
          mu_.Lock();
        }
      });
    }
    ~Extender() {
      {
        absl::MutexLock lock(&mu_);
        done_ = true;
        cv_.Signal();
      }
      thread_.join();
    }

   private:
    Worker* w_;
    absl::Mutex mu_;
    absl::CondVar cv_;
    bool done_ ABSL_GUARDED_BY(mu_) = false;
    std::thread thread_;
  };

  void RunUnit(const v1::LeaseUnitResponse& lease) {
    const WorkUnit& u = lease.unit();
    const absl::Time start = absl::Now();
    UnitResult result;
    result.set_job_id(u.job_id());
    result.set_unit_id(u.unit_id());
    absl::Status s;
    {
      Extender extender(this, lease.lease_id(), lease.lease_ms());
      if (u.has_train()) {
        auto t = RunnerFor(u.job_id()).RunTrain(u.train());
        if (t.ok()) *result.mutable_train() = std::move(*t);
        s = t.status();
      } else {
        auto model = ModelFor(u.job_id(), u.eval().model_version());
        if (model.ok()) {
          auto e = RunnerFor(u.job_id()).RunEval(u.eval(), **model);
          if (e.ok()) *result.mutable_eval() = std::move(*e);
          s = e.status();
        } else {
          s = model.status();
        }
      }
    }
    if (!s.ok()) {
      // Stale model (the job moved on) or a unit this worker cannot run: the
      // lease expires and the server decides.
      Log(o_.name, "job %s unit %d not run: %s", u.job_id(), u.unit_id(),
          s.ToString());
      return;
    }
    if (g_signals.load() >= 2) return;  // abandon
    v1::CompleteUnitRequest req;
    req.set_worker_id(worker_id_);
    req.set_lease_id(lease.lease_id());
    req.set_run_seconds(absl::ToDoubleSeconds(absl::Now() - start));
    *req.mutable_result() = std::move(result);
    // The result is worth keeping across a short server outage.
    const absl::Time give_up = absl::Now() + absl::Seconds(60);
    while (true) {
      v1::CompleteUnitResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(60));
      absl::Status c =
          rpc::FromGrpc(stub_->CompleteUnit(ctx.get(), req, &resp));
      if (c.ok()) {
        if (!resp.accepted()) {
          Log(o_.name, "job %s unit %d: result ignored (already completed)",
              u.job_id(), u.unit_id());
        }
        backoff_.Reset();
        return;
      }
      if (!Retryable(c) || absl::Now() > give_up || g_signals.load() >= 2) {
        Log(o_.name, "job %s unit %d: completion dropped: %s", u.job_id(),
            u.unit_id(), c.ToString());
        return;
      }
      backoff_.Sleep();
    }
  }

  const WorkerOptions o_;
  std::unique_ptr<v1::WorkerService::Stub> stub_;
  const std::string token_;
  const v1::Role role_;
  std::string worker_id_;
  Backoff backoff_;
  // UnitRunner caches its network by model version only, and versions of
  // different jobs collide: one runner per job (the last few jobs).
  UnitRunner& RunnerFor(const std::string& job) {
    auto it = runners_.find(job);
    if (it != runners_.end()) return *it->second;
    if (runners_.size() >= 4) {
      runners_.erase(runner_order_.front());
      runner_order_.pop_front();
    }
    runner_order_.push_back(job);
    auto& r = runners_[job] = std::make_unique<UnitRunner>();
    r->set_parallel_training(role_ == v1::ROLE_LEARNER &&
                             o_.train_threads.value_or(2) == 2);
    return *r;
  }
  std::map<std::string, std::unique_ptr<UnitRunner>> runners_;
  std::deque<std::string> runner_order_;
  std::map<std::pair<std::string, int64_t>, std::shared_ptr<const Model>>
      models_;
  std::deque<std::pair<std::string, int64_t>> order_;
};

}  // namespace
}  // namespace scoe

int main(int argc, char** argv) {
  CLI::App app{"scoe-worker: runs SCoE work units for scoe-server"};
  scoe::WorkerOptions o;
  app.add_option("--server", o.client.server,
                 "Server address HOST:PORT (default 127.0.0.1:50051)");
  app.add_option("--role", o.role, "learner or evaluator")
      ->required()
      ->check(CLI::IsMember({"learner", "evaluator"}));
  app.add_option("--tls-ca", o.client.tls_ca,
                 "PEM CA of the server's certificate (enables TLS)");
  app.add_option("--tls-cert", o.client.tls_cert,
                 "PEM client certificate, for a server with --tls-client-ca");
  app.add_option("--tls-key", o.client.tls_key, "PEM key of --tls-cert");
  app.add_option("--token", o.client.token, "Bearer token the server requires");
  app.add_option("--token-file", o.client.token_file,
                 "Read the token from this file");
  app.add_option("--name", o.name,
                 "Name in the server's logs (default host:pid)");
  scoe::flags::AddNumber<int64_t>(
      &app, "--max-units", &o.max_units, 1, 1000000000,
      "Exit after this many units, 1..1000000000 (default: never)");
  scoe::flags::AddNumber<int>(
      &app, "--train-threads", &o.train_threads, 1, 2,
      "Learner role: 1, or 2 (default) to run the target network's forward "
      "pass on a second core; results are identical");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  if (o.name.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.name = absl::StrCat(host, ":", getpid());
  }
  auto token = scoe::rpc::LoadToken(o.client.token, o.client.token_file);
  if (!token.ok()) {
    std::fprintf(stderr, "scoe-worker: %s\n",
                 token.status().ToString().c_str());
    return 2;
  }
  auto channel = scoe::rpc::MakeChannel(o.client);
  if (!channel.ok()) {
    std::fprintf(stderr, "scoe-worker: %s\n",
                 channel.status().ToString().c_str());
    return 2;
  }
  struct sigaction sa {};
  sa.sa_handler = scoe::OnSignal;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::signal(SIGPIPE, SIG_IGN);
  scoe::Worker worker(o, *channel, *token);
  return worker.Run();
}
