// The worker's setup, its runner (the caller of Run) and its leaser. The
// threads that hand results in and keep leases alive are in
// worker_threads.cc.
#include "worker/worker.h"

#include <unistd.h>

#include <algorithm>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/nn/numerics.h"
#include "rpc/tokens.h"

namespace scoe::worker {
namespace {

// Stop and the resend hooks are called from signal handlers.
static_assert(std::atomic<int>::is_always_lock_free);

// The range check of one optional field.
absl::Status CheckRange(const char* field, const std::optional<int64_t>& v,
                        int64_t lo, int64_t hi) {
  if (!v || (*v >= lo && *v <= hi)) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat(
      "WorkerOptions.", field, " is ", *v, "; allowed ", lo, "..", hi));
}

std::optional<int64_t> Wide(const std::optional<int>& v) {
  if (!v) return std::nullopt;
  return *v;
}

}  // namespace

absl::StatusOr<std::unique_ptr<Worker>> Worker::Create(WorkerOptions o) {
  if (o.role != v1::ROLE_LEARNER && o.role != v1::ROLE_EVALUATOR) {
    return absl::InvalidArgumentError(
        "WorkerOptions.role must be ROLE_LEARNER or ROLE_EVALUATOR");
  }
  for (absl::Status s :
       {CheckRange("max_units", o.max_units, 1, 1000000000),
        CheckRange("train_threads", Wide(o.train_threads), 1, 2),
        CheckRange("depth", Wide(o.depth), 0, 16),
        CheckRange("lease_units", Wide(o.lease_units), 1, 64),
        CheckRange("lease_scenarios", Wide(o.lease_scenarios), 1, 1000000)}) {
    if (!s.ok()) return s;
  }
  if (o.name.empty()) {
    char host[256] = {0};
    gethostname(host, sizeof(host) - 1);
    o.name = absl::StrCat(host, ":", getpid());
  }
  auto token = rpc::LoadClientToken(o.client.token, o.client.token_file);
  if (!token.ok()) return token.status();
  auto channel = rpc::MakeChannel(o.client);
  if (!channel.ok()) return channel.status();
  return std::unique_ptr<Worker>(
      new Worker(std::move(o), *std::move(channel), *std::move(token)));
}

Worker::Worker(WorkerOptions o, std::shared_ptr<grpc::Channel> channel,
               std::string token)
    : o_(std::move(o)),
      depth_(o_.depth.value_or(o_.role == v1::ROLE_EVALUATOR ? 1 : 0)),
      numerics_(o_.numerics_override.empty() ? nn::NumericsFingerprint()
                                             : o_.numerics_override),
      server_(std::move(channel), std::move(token)),
      models_(&server_),
      executor_(&models_, o_.role == v1::ROLE_LEARNER &&
                              o_.train_threads.value_or(2) == 2),
      lease_backoff_([this]() { return Abandoning(); }) {}

Worker::~Worker() = default;

const char* Worker::RoleName() const {
  return o_.role == v1::ROLE_LEARNER ? "learner" : "evaluator";
}

absl::Status Worker::Run() {
  std::thread leaser([this]() { LeaseLoop(); });
  std::thread completer([this]() { CompleteLoop(); });
  std::thread extender([this]() { ExtendLoop(); });
  std::thread resender;
  if (o_.test_resend) resender = std::thread([this]() { ResendLoop(); });
  int64_t units = 0;
  while (!Abandoning()) {
    LeasedUnit h;
    {
      absl::MutexLock lock(&mu_);
      auto ready = [this]() {
        mu_.AssertHeld();
        return !ready_.empty() || leasing_done_ || Abandoning();
      };
      // Re-checks the stop count at least every 100 ms.
      while (!ready()) {
        mu_.AwaitWithTimeout(absl::Condition(&ready), absl::Milliseconds(100));
      }
      if (ready_.empty() || Abandoning()) break;
      h = std::move(ready_.front());
      ready_.pop_front();
      running_ = true;
    }
    absl::StatusOr<v1::CompleteUnitRequest> done = RunUnit(h);
    ++units;
    absl::MutexLock lock(&mu_);
    running_ = false;
    if (done.ok() && !Abandoning()) {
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
  Log("stopping after %d units", units);
  absl::MutexLock lock(&mu_);
  return error_;
}

bool Worker::Register() {
  while (!Stopping()) {
    absl::StatusOr<v1::RegisterResponse> resp =
        server_.Register(o_.role, o_.name, numerics_);
    if (resp.ok()) {
      absl::MutexLock lock(&mu_);
      worker_id_ = resp->worker_id();
      if (resp->lease_ms() > 0) lease_ms_ = resp->lease_ms();
      Log("registered with %s as %s (%s, depth %d, numerics %s%s)",
          o_.client.server, worker_id_, RoleName(), depth_, numerics_,
          o_.numerics_override.empty()
              ? ""
              : absl::StrCat(", overridden for a test; this binary has ",
                             nn::NumericsFingerprint()));
      lease_backoff_.Reset();
      return true;
    }
    const absl::Status& s = resp.status();
    if (!Retryable(s)) {
      Log("register refused: %s", s.ToString());
      Fail(s);
      return false;
    }
    Log("waiting for server %s (%s)", o_.client.server, s.message());
    lease_backoff_.Sleep();
  }
  return false;
}

std::string Worker::WorkerId() {
  absl::MutexLock lock(&mu_);
  return worker_id_;
}

void Worker::Fail(absl::Status s) {
  absl::MutexLock lock(&mu_);
  error_ = std::move(s);
}

// Leases while fewer than depth_ + 1 units are in hand (running or ready;
// with depth 0 also waiting to be handed in).
void Worker::LeaseLoop() {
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
    if (WorkerId().empty() && !Register()) break;
    v1::LeaseUnitRequest req;
    req.set_worker_id(WorkerId());
    req.set_wait_ms(kLongPollMs);
    if (depth_ > 0) {
      int64_t want = o_.lease_units.value_or(16);
      if (o_.max_units) want = std::min(want, *o_.max_units - leased);
      req.set_max_units(static_cast<int>(want));
      req.set_max_scenarios(o_.lease_scenarios.value_or(1000));
    }
    absl::StatusOr<v1::LeaseUnitResponse> resp = server_.Lease(req);
    // A stop cancels the long poll (ExtendLoop): not an error.
    if (!resp.ok() && Stopping()) break;
    if (absl::IsNotFound(resp.status())) {
      Log("server does not know %s (restarted?): registering again",
          req.worker_id());
      absl::MutexLock lock(&mu_);
      worker_id_.clear();
      continue;
    }
    if (!resp.ok()) {
      if (!Retryable(resp.status())) {
        Log("lease failed: %s", resp.status().ToString());
        Fail(resp.status());
        break;
      }
      Log("server unreachable (%s); retrying", resp.status().ToString());
      lease_backoff_.Sleep();
      continue;
    }
    lease_backoff_.Reset();
    if (!resp->has_unit()) {
      // The server repeats its reasons with every empty answer.
      for (const std::string& why : resp->refusals()) {
        if (refusals_logged_.insert(why).second) Log("not served: %s", why);
      }
      continue;
    }
    std::vector<LeasedUnit> got = TakeUnits(*resp);
    leased += got.size();
    {
      absl::MutexLock lock(&mu_);
      for (const LeasedUnit& h : got) held_[h.lease_id] = absl::Now();
    }
    // The model is fetched here, while the runner is busy, not when the
    // unit starts. A failure is left to the runner, which retries.
    for (const LeasedUnit& h : got) {
      if (h.unit.has_eval())
        models_.Get(h.unit.job_id(), h.unit.eval().model_version())
            .IgnoreError();
    }
    absl::MutexLock lock(&mu_);
    for (LeasedUnit& h : got) ready_.push_back(std::move(h));
  }
  absl::MutexLock lock(&mu_);
  leasing_done_ = true;
}

absl::StatusOr<v1::CompleteUnitRequest> Worker::RunUnit(const LeasedUnit& h) {
  const WorkUnit& u = h.unit;
  const absl::Time start = absl::Now();
  absl::StatusOr<UnitResult> result = executor_.Run(u);
  if (!result.ok()) {
    // Stale model (the job moved on) or a unit this worker cannot run: the
    // lease expires and the server decides.
    Log("job %s unit %d not run: %s", u.job_id(), u.unit_id(),
        result.status().ToString());
    return result.status();
  }
  v1::CompleteUnitRequest req = Completion(u, h.lease_id, *std::move(result));
  req.set_run_seconds(absl::ToDoubleSeconds(absl::Now() - start));
  return req;
}

}  // namespace scoe::worker
