// The one log format of the service's processes: a line on stderr,
//   2026-12-17T04:18:51.123Z scoe-server: job j1: resumed ...
//   2026-12-17T04:18:51.123Z scoe-worker evaluator-1: registered ...
// with a UTC timestamp to the millisecond and the process (and, for a
// worker, its name). Each line is one fprintf, so lines from several threads
// do not interleave.
#ifndef SCOE_COMMON_BASE_LOG_H_
#define SCOE_COMMON_BASE_LOG_H_

#include <string>

#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"

namespace scoe {

// Writes "<timestamp> <who>: <message>\n" to stderr.
void LogLine(absl::string_view who, absl::string_view message);

template <typename... Args>
void Log(absl::string_view who, const absl::FormatSpec<Args...>& format,
         const Args&... args) {
  LogLine(who, absl::StrFormat(format, args...));
}

}  // namespace scoe

#endif  // SCOE_COMMON_BASE_LOG_H_
