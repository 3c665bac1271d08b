#include "worker/backoff.h"

#include <unistd.h>

#include <algorithm>
#include <utility>

#include "absl/time/clock.h"

namespace scoe::worker {

// Seeded by the process id: workers that lost the server together do not
// come back in step.
Backoff::Backoff(std::function<bool()> cut_short)
    : cut_short_(std::move(cut_short)), rng_(static_cast<unsigned>(getpid())) {}

void Backoff::Sleep() {
  std::uniform_real_distribution<double> jitter(0.5, 1.0);
  const absl::Duration d = next_ * jitter(rng_);
  const absl::Time end = absl::Now() + d;
  while (absl::Now() < end && !cut_short_())
    absl::SleepFor(absl::Milliseconds(20));
  next_ = std::min(next_ * 2, absl::Seconds(5));
}

}  // namespace scoe::worker
