// The worker's threads besides the runner and the leaser (worker.cc): the
// completer hands results in, in the order they were run; the extender keeps
// every held lease alive; the test hook's resender sends completions again.
#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/time/clock.h"
#include "worker/worker.h"

namespace scoe::worker {
namespace {

// Takes one request from `pending`, if there is one.
bool TakeOne(std::atomic<int>& pending) {
  int n = pending.load();
  while (n > 0 && !pending.compare_exchange_weak(n, n - 1)) {
  }
  return n > 0;
}

}  // namespace

bool Worker::StopsWithin(absl::Duration d) {
  auto stop = [this]() {
    mu_.AssertHeld();
    return extender_stop_;
  };
  return mu_.AwaitWithTimeout(absl::Condition(&stop), d);
}

// Extends each held lease a third of the lease duration after it was
// leased or last extended (checked every 50 ms); once the worker stops,
// cancels the leaser's long poll.
void Worker::ExtendLoop() {
  absl::MutexLock lock(&mu_);
  while (!StopsWithin(absl::Milliseconds(50))) {
    // A stop ends the leaser's long poll now rather than after its wait
    // (the leaser is told apart from a failure by Stopping()).
    if (Stopping()) server_.CancelLease();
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
    std::vector<std::pair<int64_t, absl::Status>> failed;
    for (int64_t id : ids) {
      absl::Status s = server_.Extend(me, id);
      if (!s.ok()) failed.emplace_back(id, std::move(s));
    }
    mu_.Lock();
    // A lease handed in meanwhile (its completion raced the extension) is
    // not news; one still held is.
    for (const auto& [id, s] : failed) {
      if (held_.count(id) > 0) Log("extend lease %d: %s", id, s.message());
    }
  }
}

// Hands results in, in the order they were run, until the runner is done
// and nothing is left.
void Worker::CompleteLoop() {
  while (true) {
    v1::CompleteUnitRequest req;
    {
      absl::MutexLock lock(&mu_);
      auto work = [this]() {
        mu_.AssertHeld();
        return !to_complete_.empty() || runner_done_ || Abandoning();
      };
      while (!work()) {
        mu_.AwaitWithTimeout(absl::Condition(&work), absl::Milliseconds(100));
      }
      if (Abandoning() || to_complete_.empty()) return;
      req = std::move(to_complete_.front());
      to_complete_.pop_front();
      ++completing_;
      req.set_worker_id(worker_id_);
    }
    const bool accepted = Complete(req);
    absl::MutexLock lock(&mu_);
    --completing_;
    held_.erase(req.lease_id());
    if (accepted && o_.test_resend) MaybeQueueResend(req);
  }
}

void Worker::MaybeQueueResend(const v1::CompleteUnitRequest& req) {
  std::optional<Resend> r;
  if (TakeOne(resend_now_)) {
    r = Resend{absl::Now(), "a duplicate", req};
  } else if (TakeOne(resend_late_)) {
    r = Resend{absl::Now() + 2 * absl::Milliseconds(lease_ms_), "late", req};
  }
  if (!r) return;
  auto at = std::find_if(resends_.begin(), resends_.end(),
                         [&r](const Resend& q) { return q.due > r->due; });
  resends_.insert(at, std::move(*r));
}

// Sends each queued resend once, when it is due, and logs what the server
// answered. Resends not yet due when the worker stops are dropped.
void Worker::ResendLoop() {
  absl::MutexLock lock(&mu_);
  while (!StopsWithin(absl::Milliseconds(50))) {
    if (resends_.empty() || resends_.front().due > absl::Now()) continue;
    Resend r = std::move(resends_.front());
    resends_.pop_front();
    mu_.Unlock();
    absl::StatusOr<bool> accepted = server_.Complete(r.req, absl::Seconds(10));
    Log("test hook: resent job %s unit %d (%s): %s", r.req.result().job_id(),
        r.req.result().unit_id(), r.kind,
        !accepted.ok() ? absl::StrCat("refused: ", accepted.status().ToString())
        : *accepted    ? std::string("ACCEPTED")
                       : std::string("ignored as a duplicate"));
    mu_.Lock();
  }
}

bool Worker::Complete(const v1::CompleteUnitRequest& req) {
  const UnitResult& r = req.result();
  // The result is worth keeping across a short server outage.
  const absl::Time give_up = absl::Now() + absl::Seconds(60);
  Backoff backoff([this]() { return Abandoning(); });
  while (true) {
    absl::StatusOr<bool> accepted = server_.Complete(req);
    if (accepted.ok()) {
      if (!*accepted) {
        Log("job %s unit %d: result ignored (already completed)", r.job_id(),
            r.unit_id());
      }
      return *accepted;
    }
    const absl::Status& c = accepted.status();
    if (!Retryable(c) || absl::Now() > give_up || Abandoning()) {
      Log("job %s unit %d: completion dropped: %s", r.job_id(), r.unit_id(),
          c.ToString());
      return false;
    }
    backoff.Sleep();
  }
}

}  // namespace scoe::worker
