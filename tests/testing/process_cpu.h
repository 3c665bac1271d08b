// CPU time of a live process, from /proc/PID/stat. No GoogleTest here, so
// the benchmarks use it too.
//
//   const double before = ProcessCpuSeconds(server_pid);
//   ...
//   const double spent = ProcessCpuSeconds(server_pid) - before;
#ifndef SCOE_TESTS_TESTING_PROCESS_CPU_H_
#define SCOE_TESTS_TESTING_PROCESS_CPU_H_

#include <sys/types.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace scoe {

// User + system CPU seconds of process `pid` so far (utime + stime, the
// 14th and 15th fields of /proc/PID/stat); 0 when the process is gone or
// the file cannot be read.
inline double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/stat"));
  const std::string stat((std::istreambuf_iterator<char>(in)),
                         std::istreambuf_iterator<char>());
  // The command name (field 2) is in parentheses and may hold spaces and
  // parentheses: the fields from 3 on start after the last ')'.
  const size_t close = stat.rfind(')');
  if (close == std::string::npos || close + 2 > stat.size()) return 0;
  const std::vector<std::string> f =
      absl::StrSplit(stat.substr(close + 2), ' ', absl::SkipEmpty());
  if (f.size() < 13) return 0;  // f[0] is field 3, so utime is f[11].
  const double ticks = static_cast<double>(sysconf(_SC_CLK_TCK));
  return (std::atof(f[11].c_str()) + std::atof(f[12].c_str())) / ticks;
}

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_PROCESS_CPU_H_
