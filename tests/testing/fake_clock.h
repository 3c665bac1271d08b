// A Clock (common/base/clock.h) whose time moves only when the test says so:
// a part that waits, retries or expires on it does so exactly when the test
// advances it past the deadline, on a quiet machine and on a loaded one.
// No GoogleTest here, so the fuzz targets and benchmarks may use it too.
//
//   FakeClock clock;
//   JobStore store(dir, RetryPolicy::Every(absl::Seconds(1)), &clock);
//   ...
//   clock.Advance(absl::Seconds(1));  // the writer's retry runs, and is done
//
// Threading: every method may be called from any thread. Advance wakes a
// waiter by taking the mutex it waits with, after releasing the clock's own:
// the owner of that mutex must outlive the Advance (destroy the parts that
// wait on the clock only once no thread advances it).
#ifndef SCOE_TESTS_TESTING_FAKE_CLOCK_H_
#define SCOE_TESTS_TESTING_FAKE_CLOCK_H_

#include <algorithm>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "common/base/clock.h"

namespace scoe {

class FakeClock final : public Clock {
 public:
  // Starts at `start` (by default 2026-01-01 00:00 UTC: any Unix time taken
  // from it is positive).
  explicit FakeClock(absl::Time start = absl::FromUnixSeconds(1767225600))
      : now_(start) {}
  FakeClock(const FakeClock&) = delete;
  FakeClock& operator=(const FakeClock&) = delete;

  absl::Time Now() override {
    absl::MutexLock lock(&mu_);
    return now_;
  }

  bool WaitWithDeadline(absl::Mutex* mu, absl::CondVar* cv,
                        absl::Time deadline) override {
    Waiter w{mu, cv, deadline, std::this_thread::get_id()};
    {
      absl::MutexLock lock(&mu_);
      if (now_ >= deadline) return true;
      w.wait = ++waits_;
      waiters_.push_back(&w);
    }
    // An Advance past `deadline` from here on takes `*mu` to signal, which
    // it gets only once this thread waits: no wakeup is lost.
    cv->Wait(mu);
    absl::MutexLock lock(&mu_);
    Forget(&w);
    return now_ >= deadline;
  }

  // Moves the time on by `d` (>= 0) and wakes every thread waiting for a
  // deadline that is now past; returns once each of them is waiting on this
  // clock again (it has done what the deadline called for), or has not come
  // back within `settle` of real time (a thread that ended). False then.
  bool Advance(absl::Duration d, absl::Duration settle = absl::Seconds(60)) {
    std::vector<std::pair<absl::Mutex*, absl::CondVar*>> due;
    std::vector<std::pair<std::thread::id, int64_t>> woken;
    {
      absl::MutexLock lock(&mu_);
      now_ += std::max(d, absl::ZeroDuration());
      for (auto it = waiters_.begin(); it != waiters_.end();) {
        if ((*it)->deadline > now_) {
          ++it;
          continue;
        }
        due.emplace_back((*it)->mu, (*it)->cv);
        woken.emplace_back((*it)->thread, waits_);
        it = waiters_.erase(it);
      }
    }
    for (auto [mu, cv] : due) {
      absl::MutexLock lock(mu);
      cv->SignalAll();
    }
    absl::MutexLock lock(&mu_);
    auto back = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      for (const auto& [thread, since] : woken) {
        if (!std::any_of(waiters_.begin(), waiters_.end(), [&](Waiter* w) {
              return w->thread == thread && w->wait > since;
            })) {
          return false;
        }
      }
      return true;
    };
    return mu_.AwaitWithTimeout(absl::Condition(&back), settle);
  }

  // Blocks until at least `n` threads wait on this clock, or `timeout` of
  // real time has passed; true if they do.
  bool AwaitWaiters(size_t n, absl::Duration timeout = absl::Seconds(60)) {
    absl::MutexLock lock(&mu_);
    auto enough = [&]() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
      return waiters_.size() >= n;
    };
    return mu_.AwaitWithTimeout(absl::Condition(&enough), timeout);
  }

 private:
  struct Waiter {
    absl::Mutex* mu;
    absl::CondVar* cv;
    absl::Time deadline;
    std::thread::id thread;
    int64_t wait = 0;  // which wait on the clock this is (1, 2, ...)
  };
  void Forget(Waiter* w) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    waiters_.erase(std::remove(waiters_.begin(), waiters_.end(), w),
                   waiters_.end());
  }

  absl::Mutex mu_;
  absl::Time now_ ABSL_GUARDED_BY(mu_);
  // The waits in progress (each Waiter lives on its waiting thread's stack
  // and is removed before that wait returns).
  std::vector<Waiter*> waiters_ ABSL_GUARDED_BY(mu_);
  int64_t waits_ ABSL_GUARDED_BY(mu_) = 0;
};

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_FAKE_CLOCK_H_
