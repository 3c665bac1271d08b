#include "common/base/log.h"

#include <cstdio>

#include "absl/time/clock.h"
#include "absl/time/time.h"

namespace scoe {

void LogLine(absl::string_view who, absl::string_view message) {
  const std::string stamp = absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ",
                                             absl::Now(), absl::UTCTimeZone());
  std::fprintf(stderr, "%s %.*s: %.*s\n", stamp.c_str(),
               static_cast<int>(who.size()), who.data(),
               static_cast<int>(message.size()), message.data());
}

}  // namespace scoe
