// Time as an input: what a part that waits, retries or expires asks for the
// time and waits on, so that tests can drive it (tests/testing/fake_clock.h)
// instead of sleeping. Production code uses Clock::Real(), the system clock.
//
// Threading: a Clock may be used from any thread. The real clock has no
// state; an implementation that has some (a fake clock) guards it itself.
#ifndef SCOE_COMMON_BASE_CLOCK_H_
#define SCOE_COMMON_BASE_CLOCK_H_

#include "absl/synchronization/mutex.h"
#include "absl/time/time.h"

namespace scoe {

class Clock {
 public:
  virtual ~Clock() = default;

  // The current time.
  virtual absl::Time Now() = 0;
  // With `*mu` held: waits until `*cv` is signalled or Now() reaches
  // `deadline` (absl::InfiniteFuture(): no deadline), and returns with `*mu`
  // held again. It may return early without either (callers wait in a loop
  // on their own condition). True if the deadline has passed.
  virtual bool WaitWithDeadline(absl::Mutex* mu, absl::CondVar* cv,
                                absl::Time deadline)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu) = 0;

  // The system clock (absl::Now, absl::CondVar::WaitWithDeadline); never
  // destroyed.
  static Clock* Real();
};

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_CLOCK_H_
