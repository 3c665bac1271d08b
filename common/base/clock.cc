// See clock.h.
#include "common/base/clock.h"

#include "absl/time/clock.h"

namespace scoe {
namespace {

class RealClock final : public Clock {
 public:
  absl::Time Now() override { return absl::Now(); }
  bool WaitWithDeadline(absl::Mutex* mu, absl::CondVar* cv,
                        absl::Time deadline) override {
    if (deadline == absl::InfiniteFuture()) {
      cv->Wait(mu);
      return false;
    }
    return cv->WaitWithDeadline(mu, deadline);
  }
};

}  // namespace

Clock* Clock::Real() {
  static Clock* const clock = new RealClock();
  return clock;
}

}  // namespace scoe
