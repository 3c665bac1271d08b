// The clock parts wait on (common/base/clock.h), the fake one tests drive
// (tests/testing/fake_clock.h), and the retry policy's delays.
#include "common/base/clock.h"

#include <atomic>
#include <thread>

#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "common/base/retry_policy.h"
#include "gtest/gtest.h"
#include "tests/testing/fake_clock.h"

namespace scoe {
namespace {

TEST(RealClock, AWaitForAPastDeadlineReturnsAtOnce) {
  absl::Mutex mu;
  absl::CondVar cv;
  absl::MutexLock lock(&mu);
  EXPECT_TRUE(Clock::Real()->WaitWithDeadline(&mu, &cv, absl::Now()));
  const absl::Time before = absl::Now();
  EXPECT_GE(Clock::Real()->Now(), before);
}

// A thread waiting on the fake clock until `deadline` (or a signal).
class Waiter {
 public:
  Waiter(FakeClock* clock, absl::Time deadline)
      : thread_([this, clock, deadline]() {
          absl::MutexLock lock(&mu_);
          while (!signalled_ && !timed_out_) {
            timed_out_ = clock->WaitWithDeadline(&mu_, &cv_, deadline);
          }
          done_ = true;
        }) {}
  ~Waiter() { thread_.join(); }
  void Signal() {
    absl::MutexLock lock(&mu_);
    signalled_ = true;
    cv_.Signal();
  }
  bool done() {
    absl::MutexLock lock(&mu_);
    return done_;
  }
  bool timed_out() {
    absl::MutexLock lock(&mu_);
    return timed_out_;
  }
  void AwaitDone() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(&done_));
  }

 private:
  absl::Mutex mu_;
  absl::CondVar cv_;
  bool signalled_ = false, timed_out_ = false, done_ = false;
  std::thread thread_;
};

TEST(FakeClock, TimeMovesOnlyWhenAdvanced) {
  FakeClock clock;
  const absl::Time t0 = clock.Now();
  EXPECT_EQ(t0, absl::FromUnixSeconds(1767225600));
  EXPECT_EQ(clock.Now(), t0);
  clock.Advance(absl::Seconds(3));
  EXPECT_EQ(clock.Now(), t0 + absl::Seconds(3));
  clock.Advance(-absl::Seconds(1));  // never backwards
  EXPECT_EQ(clock.Now(), t0 + absl::Seconds(3));
}

TEST(FakeClock, AWaiterWakesWhenTheClockReachesItsDeadline) {
  FakeClock clock;
  Waiter w(&clock, clock.Now() + absl::Seconds(1));
  ASSERT_TRUE(clock.AwaitWaiters(1));
  // Nothing due: Advance returns at once and the waiter waits on.
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(999)));
  EXPECT_FALSE(w.done());
  EXPECT_TRUE(clock.AwaitWaiters(1, absl::ZeroDuration()));
  // Due: woken; it does not wait on the clock again (it ends), so the
  // settling times out.
  EXPECT_FALSE(clock.Advance(absl::Milliseconds(1), absl::Milliseconds(1)));
  w.AwaitDone();
  EXPECT_TRUE(w.timed_out());
  EXPECT_FALSE(clock.AwaitWaiters(1, absl::ZeroDuration()));
}

TEST(FakeClock, ASignalWakesAWaiterBeforeItsDeadline) {
  FakeClock clock;
  Waiter w(&clock, clock.Now() + absl::Hours(1));
  ASSERT_TRUE(clock.AwaitWaiters(1));
  w.Signal();
  w.AwaitDone();
  EXPECT_FALSE(w.timed_out());
}

TEST(FakeClock, AWaitWithAPastDeadlineReturnsAtOnce) {
  FakeClock clock;
  absl::Mutex mu;
  absl::CondVar cv;
  absl::MutexLock lock(&mu);
  EXPECT_TRUE(clock.WaitWithDeadline(&mu, &cv, clock.Now()));
}

// Advance returns once the thread it woke waits on the clock again: what it
// did on waking is done.
TEST(FakeClock, AdvanceReturnsOnceTheWokenThreadWaitsAgain) {
  FakeClock clock;
  absl::Mutex mu;
  absl::CondVar cv;
  std::atomic<int> ticks{0};
  bool stop = false;
  std::thread ticker([&]() {
    absl::MutexLock lock(&mu);
    while (!stop) {
      const absl::Time next = clock.Now() + absl::Milliseconds(100);
      while (!stop && !clock.WaitWithDeadline(&mu, &cv, next)) {
      }
      if (!stop) ++ticks;
    }
  });
  ASSERT_TRUE(clock.AwaitWaiters(1));
  for (int i = 1; i <= 5; ++i) {
    ASSERT_TRUE(clock.Advance(absl::Milliseconds(100)));
    EXPECT_EQ(ticks, i);
  }
  {
    absl::MutexLock lock(&mu);
    stop = true;
    cv.Signal();
  }
  ticker.join();
}

// The retry policy's delays: constant, or growing by its multiplier up to
// its maximum.
TEST(RetryPolicy, DelaysGrowByTheMultiplierUpToTheMaximum) {
  const RetryPolicy every = RetryPolicy::Every(absl::Milliseconds(20));
  EXPECT_EQ(every.DelayAfter(1), absl::Milliseconds(20));
  EXPECT_EQ(every.DelayAfter(1000), absl::Milliseconds(20));
  const RetryPolicy backoff{absl::Seconds(1), 2.0, absl::Seconds(5)};
  EXPECT_EQ(backoff.DelayAfter(1), absl::Seconds(1));
  EXPECT_EQ(backoff.DelayAfter(2), absl::Seconds(2));
  EXPECT_EQ(backoff.DelayAfter(3), absl::Seconds(4));
  EXPECT_EQ(backoff.DelayAfter(4), absl::Seconds(5));
  EXPECT_EQ(backoff.DelayAfter(100), absl::Seconds(5));
  EXPECT_EQ(RetryPolicy().DelayAfter(1), absl::Seconds(1));
}

}  // namespace
}  // namespace scoe
