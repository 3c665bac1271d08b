// scoe-worker: pulls units from scoe-server and runs them. --role learner runs
// training units (the learner state travels with the unit, so the worker keeps
// nothing between units); --role evaluator runs greedy evaluation units with
// the lockstep engine, fetching each model version once (a small cache).
//
// The loop: lease -> run -> complete, pipelined: evaluators hold the next
// lease (--depth, default 1) while a unit runs, take several small units per
// lease response (--lease-units, --lease-scenarios) and hand results in from
// a second thread; a third keeps every held lease extended. Learners default
// to depth 0 (a training unit exists only once the previous one is in).
// While the server is unreachable it retries with exponential backoff, and
// registers again when the server no longer knows it. It registers with its
// numerics fingerprint, and logs once why a job refuses it (a job serves one
// fingerprint only; docs/distributed.md, "Mixed fleets"). The first
// SIGTERM/SIGINT stops leasing and lets the units in hand finish and be handed
// in; a second one abandons them (their leases simply expire on the server).
// Test hooks (hidden from --help, for tests/deploy/chaos_test.py):
// --numerics-fingerprint-override and --test-resend-completions.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "common/base/log.h"
#include "common/nn/numerics.h"
#include "common/runner/unit_runner.h"
#include "flags/cli_flags.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/tokens.h"
#include "rpc/transport.h"

namespace scoe {
namespace {

std::atomic<int> g_signals{0};
void OnSignal(int) { g_signals.fetch_add(1); }
bool Stopping() { return g_signals.load() > 0; }

// Test hook (--test-resend-completions): each SIGUSR1 asks for the next
// accepted completion to be sent once more at once (a duplicate), each
// SIGUSR2 for one to be sent once more two lease periods later (late: its
// lease is long gone). The server must ignore both.
std::atomic<int> g_resend_now{0};
std::atomic<int> g_resend_late{0};
void OnResendNow(int) { g_resend_now.fetch_add(1); }
void OnResendLate(int) { g_resend_late.fetch_add(1); }
// Takes one request from `pending`, if there is one.
bool TakeOne(std::atomic<int>& pending) {
  int n = pending.load();
  while (n > 0 && !pending.compare_exchange_weak(n, n - 1)) {
  }
  return n > 0;
}

// The service's log format (common/base/log.h), as "scoe-worker <name>".
template <typename... Args>
void Log(const std::string& who, const absl::FormatSpec<Args...>& format,
         const Args&... args) {
  LogLine(absl::StrCat("scoe-worker ", who), absl::StrFormat(format, args...));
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
  // Units leased beyond the one running (pipelining). Not given: the role's
  // default (1 for evaluators, 0 for learners: a training unit only exists
  // once the previous one is handed in).
  std::optional<int> depth;
  // Evaluators: at most this many units (default 16), and about this many
  // scenarios (default 1000), per LeaseUnit response (several small units per
  // round trip).
  std::optional<int> lease_units;
  std::optional<int> lease_scenarios;
  // Test hook: the fingerprint sent in Register instead of this binary's own
  // (nn::NumericsFingerprint()), to play a worker with other numerics. The
  // arithmetic itself is unchanged. Empty: the real one.
  std::string numerics_override;
  // Test hook: resend completions on SIGUSR1 / SIGUSR2 (see OnResendNow).
  bool test_resend = false;
};

// One leased unit, from the lease to its completion.
struct Held {
  WorkUnit unit;
  int64_t lease_id = 0;
};

// Three threads around the unit runner (the main thread): the leaser keeps
// up to `depth` units leased beyond the running one (and fetches their
// models), the completer hands results in while the next unit runs, and the
// extender keeps every held lease alive. With depth 0 the leaser waits until
// the previous unit is handed in: lease, run, complete, in strict order.
class Worker {
 public:
  Worker(WorkerOptions o, std::shared_ptr<grpc::Channel> channel,
         std::string token)
      : o_(std::move(o)),
        stub_(v1::WorkerService::NewStub(channel)),
        token_(std::move(token)),
        role_(o_.role == "learner" ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR),
        depth_(o_.depth.value_or(role_ == v1::ROLE_EVALUATOR ? 1 : 0)),
        numerics_(o_.numerics_override.empty() ? nn::NumericsFingerprint()
                                               : o_.numerics_override) {}

  int Run() {
    std::thread leaser([this]() { LeaseLoop(); });
    std::thread completer([this]() { CompleteLoop(); });
    std::thread extender([this]() { ExtendLoop(); });
    std::thread resender;
    if (o_.test_resend) resender = std::thread([this]() { ResendLoop(); });
    int64_t units = 0;
    while (g_signals.load() < 2) {
      Held h;
      {
        absl::MutexLock lock(&mu_);
        auto ready = [this]() {
          mu_.AssertHeld();
          return !ready_.empty() || leasing_done_ || g_signals.load() >= 2;
        };
        // Re-checks the signal count at least every 100 ms.
        while (!ready()) {
          mu_.AwaitWithTimeout(absl::Condition(&ready),
                               absl::Milliseconds(100));
        }
        if (ready_.empty() || g_signals.load() >= 2) break;
        h = std::move(ready_.front());
        ready_.pop_front();
        running_ = true;
      }
      absl::StatusOr<CompleteUnitRequest> done = RunUnit(h);
      ++units;
      absl::MutexLock lock(&mu_);
      running_ = false;
      if (done.ok() && g_signals.load() < 2) {
        to_complete_.push_back(std::move(*done));
      } else {
        held_.erase(h.lease_id);  // not run: its lease expires on the server
      }
    }
    {
      absl::MutexLock lock(&mu_);
      runner_done_ = true;
    }
    leaser.join();
    completer.join();
    {
      absl::MutexLock lock(&mu_);
      extender_stop_ = true;
    }
    extender.join();
    if (resender.joinable()) resender.join();
    Log(o_.name, "stopping after %d units", units);
    return exit_code_;
  }

 private:
  using CompleteUnitRequest = v1::CompleteUnitRequest;

  bool Register() {
    while (!Stopping()) {
      v1::RegisterRequest req;
      req.set_role(role_);
      req.set_name(o_.name);
      req.set_numerics_fingerprint(numerics_);
      v1::RegisterResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(10));
      absl::Status s = rpc::FromGrpc(stub_->Register(ctx.get(), req, &resp));
      if (s.ok()) {
        absl::MutexLock lock(&mu_);
        worker_id_ = resp.worker_id();
        if (resp.lease_ms() > 0) lease_ms_ = resp.lease_ms();
        Log(o_.name, "registered with %s as %s (%s, depth %d, numerics %s%s)",
            o_.client.server, worker_id_, o_.role, depth_, numerics_,
            o_.numerics_override.empty()
                ? ""
                : absl::StrCat(", overridden for a test; this binary has ",
                               nn::NumericsFingerprint()));
        lease_backoff_.Reset();
        return true;
      }
      if (!Retryable(s)) {
        Log(o_.name, "register refused: %s", s.ToString());
        return false;
      }
      Log(o_.name, "waiting for server %s (%s)", o_.client.server, s.message());
      lease_backoff_.Sleep();
    }
    return false;
  }

  std::string WorkerId() {
    absl::MutexLock lock(&mu_);
    return worker_id_;
  }

  // Leases while fewer than depth_ + 1 units are in hand (running or ready;
  // with depth 0 also waiting to be handed in).
  void LeaseLoop() {
    int64_t leased = 0;
    while (!Stopping() && (!o_.max_units || leased < *o_.max_units)) {
      {
        absl::MutexLock lock(&mu_);
        auto room = [this]() {
          mu_.AssertHeld();
          int64_t in_hand = static_cast<int64_t>(ready_.size()) + running_;
          if (depth_ == 0) in_hand += to_complete_.size() + completing_;
          return in_hand <= depth_ || runner_done_;
        };
        while (!room() && !Stopping()) {
          mu_.AwaitWithTimeout(absl::Condition(&room), absl::Milliseconds(100));
        }
        if (runner_done_) break;
      }
      if (Stopping()) break;
      if (WorkerId().empty() && !Register()) {
        if (!Stopping()) SetExitCode(2);
        break;
      }
      v1::LeaseUnitRequest req;
      req.set_worker_id(WorkerId());
      req.set_wait_ms(1000);
      if (depth_ > 0) {
        int64_t want = o_.lease_units.value_or(16);
        if (o_.max_units) want = std::min(want, *o_.max_units - leased);
        req.set_max_units(static_cast<int>(want));
        req.set_max_scenarios(o_.lease_scenarios.value_or(1000));
      }
      v1::LeaseUnitResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(15));
      absl::Status s = rpc::FromGrpc(stub_->LeaseUnit(ctx.get(), req, &resp));
      if (absl::IsNotFound(s)) {
        Log(o_.name, "server does not know %s (restarted?): registering again",
            req.worker_id());
        absl::MutexLock lock(&mu_);
        worker_id_.clear();
        continue;
      }
      if (!s.ok()) {
        if (!Retryable(s)) {
          Log(o_.name, "lease failed: %s", s.ToString());
          SetExitCode(2);
          break;
        }
        Log(o_.name, "server unreachable (%s); retrying", s.ToString());
        lease_backoff_.Sleep();
        continue;
      }
      lease_backoff_.Reset();
      if (!resp.has_unit()) {
        // The server repeats its reasons with every empty answer.
        for (const std::string& why : resp.refusals()) {
          if (refusals_logged_.insert(why).second)
            Log(o_.name, "not served: %s", why);
        }
        continue;
      }
      std::vector<Held> got;
      got.push_back(Held{std::move(*resp.mutable_unit()), resp.lease_id()});
      for (v1::LeasedUnit& m : *resp.mutable_more()) {
        got.push_back(Held{std::move(*m.mutable_unit()), m.lease_id()});
      }
      leased += got.size();
      {
        absl::MutexLock lock(&mu_);
        for (const Held& h : got) held_[h.lease_id] = absl::Now();
      }
      // The model is fetched here, while the runner is busy, not when the
      // unit starts. A failure is left to the runner, which retries.
      for (const Held& h : got) {
        if (h.unit.has_eval())
          ModelFor(h.unit.job_id(), h.unit.eval().model_version())
              .IgnoreError();
      }
      absl::MutexLock lock(&mu_);
      for (Held& h : got) ready_.push_back(std::move(h));
    }
    absl::MutexLock lock(&mu_);
    leasing_done_ = true;
  }

  void SetExitCode(int code) {
    absl::MutexLock lock(&mu_);
    exit_code_ = code;
  }

  absl::StatusOr<std::shared_ptr<const Model>> ModelFor(const std::string& job,
                                                        int64_t version) {
    auto key = std::make_pair(job, version);
    {
      absl::MutexLock lock(&models_mu_);
      if (auto it = models_.find(key); it != models_.end()) return it->second;
    }
    v1::GetModelRequest req;
    req.set_job_id(job);
    req.set_version(version);
    v1::GetModelResponse resp;
    auto ctx = rpc::MakeContext(token_, absl::Seconds(30));
    absl::Status s = rpc::FromGrpc(stub_->GetModel(ctx.get(), req, &resp));
    if (!s.ok()) return s;
    auto model =
        std::make_shared<const Model>(std::move(*resp.mutable_model()));
    absl::MutexLock lock(&models_mu_);
    if (models_.emplace(key, model).second) order_.push_back(key);
    while (order_.size() > 4) {
      models_.erase(order_.front());
      order_.pop_front();
    }
    return model;
  }

  // Extends each held lease a third of the lease duration after it was
  // leased or last extended (checked every 50 ms).
  void ExtendLoop() {
    absl::MutexLock lock(&mu_);
    auto stop = [this]() {
      mu_.AssertHeld();
      return extender_stop_;
    };
    while (
        !mu_.AwaitWithTimeout(absl::Condition(&stop), absl::Milliseconds(50))) {
      const absl::Time now = absl::Now();
      const absl::Duration every = absl::Milliseconds(lease_ms_) / 3;
      std::vector<int64_t> ids;
      for (auto& [id, last] : held_) {
        if (now - last < every) continue;
        ids.push_back(id);
        last = now;
      }
      if (ids.empty()) continue;
      const std::string me = worker_id_;
      mu_.Unlock();
      for (int64_t id : ids) {
        v1::ExtendLeaseRequest req;
        req.set_worker_id(me);
        req.set_lease_id(id);
        v1::ExtendLeaseResponse resp;
        auto ctx = rpc::MakeContext(token_, absl::Seconds(5));
        grpc::Status s = stub_->ExtendLease(ctx.get(), req, &resp);
        if (!s.ok()) Log(o_.name, "extend lease %d: %s", id, s.error_message());
      }
      mu_.Lock();
    }
  }

  // Runs a unit; the request that hands its result in, or why it was not
  // run.
  absl::StatusOr<CompleteUnitRequest> RunUnit(const Held& h) {
    const WorkUnit& u = h.unit;
    const absl::Time start = absl::Now();
    UnitResult result;
    result.set_job_id(u.job_id());
    result.set_unit_id(u.unit_id());
    absl::Status s;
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
    if (!s.ok()) {
      // Stale model (the job moved on) or a unit this worker cannot run: the
      // lease expires and the server decides.
      Log(o_.name, "job %s unit %d not run: %s", u.job_id(), u.unit_id(),
          s.ToString());
      return s;
    }
    CompleteUnitRequest req;
    req.set_lease_id(h.lease_id);
    req.set_run_seconds(absl::ToDoubleSeconds(absl::Now() - start));
    *req.mutable_result() = std::move(result);
    return req;
  }

  // Hands results in, in the order they were run, until the runner is done
  // and nothing is left.
  void CompleteLoop() {
    while (true) {
      CompleteUnitRequest req;
      {
        absl::MutexLock lock(&mu_);
        auto work = [this]() {
          mu_.AssertHeld();
          return !to_complete_.empty() || runner_done_ || g_signals.load() >= 2;
        };
        while (!work()) {
          mu_.AwaitWithTimeout(absl::Condition(&work), absl::Milliseconds(100));
        }
        if (g_signals.load() >= 2 || to_complete_.empty()) return;
        req = std::move(to_complete_.front());
        to_complete_.pop_front();
        ++completing_;
        req.set_worker_id(worker_id_);
      }
      const bool accepted = Complete(req);
      absl::MutexLock lock(&mu_);
      --completing_;
      held_.erase(req.lease_id());
      if (accepted && o_.test_resend) {
        std::optional<Resend> r;
        if (TakeOne(g_resend_now)) {
          r = Resend{absl::Now(), "a duplicate", req};
        } else if (TakeOne(g_resend_late)) {
          r = Resend{absl::Now() + 2 * absl::Milliseconds(lease_ms_), "late",
                     req};
        }
        if (r) {
          auto at =
              std::find_if(resends_.begin(), resends_.end(),
                           [&r](const Resend& q) { return q.due > r->due; });
          resends_.insert(at, std::move(*r));
        }
      }
    }
  }

  // The test hook's thread: sends each queued resend once, when it is due,
  // and logs what the server answered. Resends not yet due when the worker
  // stops are dropped.
  void ResendLoop() {
    absl::MutexLock lock(&mu_);
    auto stop = [this]() {
      mu_.AssertHeld();
      return extender_stop_;
    };
    while (
        !mu_.AwaitWithTimeout(absl::Condition(&stop), absl::Milliseconds(50))) {
      if (resends_.empty() || resends_.front().due > absl::Now()) continue;
      Resend r = std::move(resends_.front());
      resends_.pop_front();
      mu_.Unlock();
      v1::CompleteUnitResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(10));
      absl::Status s =
          rpc::FromGrpc(stub_->CompleteUnit(ctx.get(), r.req, &resp));
      Log(o_.name, "test hook: resent job %s unit %d (%s): %s",
          r.req.result().job_id(), r.req.result().unit_id(), r.kind,
          !s.ok()           ? absl::StrCat("refused: ", s.ToString())
          : resp.accepted() ? std::string("ACCEPTED")
                            : std::string("ignored as a duplicate"));
      mu_.Lock();
    }
  }

  // True if the server accepted the result (false: ignored or dropped).
  bool Complete(const CompleteUnitRequest& req) {
    const UnitResult& r = req.result();
    // The result is worth keeping across a short server outage.
    const absl::Time give_up = absl::Now() + absl::Seconds(60);
    Backoff backoff;
    while (true) {
      v1::CompleteUnitResponse resp;
      auto ctx = rpc::MakeContext(token_, absl::Seconds(60));
      absl::Status c =
          rpc::FromGrpc(stub_->CompleteUnit(ctx.get(), req, &resp));
      if (c.ok()) {
        if (!resp.accepted()) {
          Log(o_.name, "job %s unit %d: result ignored (already completed)",
              r.job_id(), r.unit_id());
        }
        return resp.accepted();
      }
      if (!Retryable(c) || absl::Now() > give_up || g_signals.load() >= 2) {
        Log(o_.name, "job %s unit %d: completion dropped: %s", r.job_id(),
            r.unit_id(), c.ToString());
        return false;
      }
      backoff.Sleep();
    }
  }

  const WorkerOptions o_;
  std::unique_ptr<v1::WorkerService::Stub> stub_;
  const std::string token_;
  const v1::Role role_;
  const int depth_;
  const std::string numerics_;  // sent in Register
  Backoff lease_backoff_;       // the leaser's
  // LeaseUnitResponse.refusals already logged (the leaser's).
  std::set<std::string> refusals_logged_;

  absl::Mutex mu_;
  std::string worker_id_ ABSL_GUARDED_BY(mu_);
  std::deque<Held> ready_ ABSL_GUARDED_BY(mu_);  // leased, not started
  bool running_ ABSL_GUARDED_BY(mu_) = false;
  std::deque<CompleteUnitRequest> to_complete_ ABSL_GUARDED_BY(mu_);
  int completing_ ABSL_GUARDED_BY(mu_) = 0;
  // The lease of every unit leased and not yet handed in, and when it was
  // leased or last extended (for the extender).
  std::map<int64_t, absl::Time> held_ ABSL_GUARDED_BY(mu_);
  // The server's lease duration (RegisterResponse.lease_ms).
  int64_t lease_ms_ ABSL_GUARDED_BY(mu_) = 30000;
  bool leasing_done_ ABSL_GUARDED_BY(mu_) = false;
  bool runner_done_ ABSL_GUARDED_BY(mu_) = false;
  bool extender_stop_ ABSL_GUARDED_BY(mu_) = false;
  int exit_code_ ABSL_GUARDED_BY(mu_) = 0;
  // The test hook's resends, in the order they are due.
  struct Resend {
    absl::Time due;
    const char* kind;
    CompleteUnitRequest req;
  };
  std::deque<Resend> resends_ ABSL_GUARDED_BY(mu_);

  // UnitRunner caches its network by model version only, and versions of
  // different jobs collide: one runner per job (the last few jobs). Used by
  // the runner thread only.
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
  absl::Mutex models_mu_;
  std::map<std::pair<std::string, int64_t>, std::shared_ptr<const Model>>
      models_ ABSL_GUARDED_BY(models_mu_);
  std::deque<std::pair<std::string, int64_t>> order_
      ABSL_GUARDED_BY(models_mu_);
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
  if (o.name.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.name = absl::StrCat(host, ":", getpid());
  }
  auto token = scoe::rpc::LoadClientToken(o.client.token, o.client.token_file);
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
  if (o.test_resend) {
    struct sigaction now {
    }, late{};
    now.sa_handler = scoe::OnResendNow;
    late.sa_handler = scoe::OnResendLate;
    sigaction(SIGUSR1, &now, nullptr);
    sigaction(SIGUSR2, &late, nullptr);
  }
  scoe::Worker worker(o, *channel, *token);
  return worker.Run();
}
