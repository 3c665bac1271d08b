// Exponential backoff with jitter between retries of a call to the server:
// 100 ms doubling to 5 s, each wait drawn from [half, all] of the step.
//
// Threading: one owner thread.
#ifndef SCOE_WORKER_BACKOFF_H_
#define SCOE_WORKER_BACKOFF_H_

#include <functional>
#include <random>

#include "absl/time/time.h"

namespace scoe::worker {

class Backoff {
 public:
  // `cut_short`, polled every 20 ms while sleeping, ends a sleep early when
  // it returns true (the worker abandons its units).
  explicit Backoff(std::function<bool()> cut_short);

  // The next sleep is the first step again (after a call went through).
  void Reset() { next_ = absl::Milliseconds(100); }
  void Sleep();

 private:
  const std::function<bool()> cut_short_;
  absl::Duration next_ = absl::Milliseconds(100);
  std::mt19937 rng_;
};

}  // namespace scoe::worker

#endif  // SCOE_WORKER_BACKOFF_H_
