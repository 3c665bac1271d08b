// How long a part waits before trying a failed operation again (a write to a
// full disk): a delay that starts at `first` and grows by `multiplier` after
// each further failure, up to `max`. The times are measured on the part's
// Clock (clock.h), so a test drives the retries by advancing a fake one.
#ifndef SCOE_COMMON_BASE_RETRY_POLICY_H_
#define SCOE_COMMON_BASE_RETRY_POLICY_H_

#include <algorithm>

#include "absl/time/time.h"

namespace scoe {

struct RetryPolicy {
  // The delay after the first failure. Default 1 s.
  absl::Duration first = absl::Seconds(1);
  // Each further failure multiplies the delay by this (>= 1). Default 1:
  // a constant delay.
  double multiplier = 1.0;
  // The longest delay. Default 1 s.
  absl::Duration max = absl::Seconds(1);

  // A constant delay of `every`.
  static RetryPolicy Every(absl::Duration every) {
    return RetryPolicy{every, 1.0, every};
  }

  // The delay after `failures` (>= 1) failures in a row.
  absl::Duration DelayAfter(int failures) const {
    absl::Duration d = first;
    for (int i = 1; i < failures && multiplier > 1.0 && d < max; ++i) {
      d *= multiplier;
    }
    return std::min(d, std::max(first, max));
  }
};

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_RETRY_POLICY_H_
