// The set-up the end-to-end benches share (server_bench, certify_bench,
// capacity_bench): where the built binaries are, starting a real scoe-server
// on a free loopback port and a scoe-worker against it, stopping them,
// medians, percentiles and the machine's load. gtest-free; the processes
// started are the caller's to stop (StopAll).
#ifndef SCOE_BENCH_FLEET_H_
#define SCOE_BENCH_FLEET_H_

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "tests/testing/spawn.h"

namespace scoe::bench {

// The path of a built binary, `rel` under $SCOE_BIN_DIR (default: the build
// directory the bench was compiled for, SCOE_BENCH_BIN_DIR).
inline std::string Bin(const std::string& rel) {
  const char* dir = std::getenv("SCOE_BIN_DIR");
#ifdef SCOE_BENCH_BIN_DIR
  const char* fallback = SCOE_BENCH_BIN_DIR;
#else
  const char* fallback = ".";
#endif
  return absl::StrCat(dir != nullptr ? dir : fallback, "/", rel);
}

[[noreturn]] inline void Die(const std::string& bench,
                             const std::string& what) {
  std::fprintf(stderr, "%s: %s\n", bench.c_str(), what.c_str());
  std::exit(2);
}

// A scoe-server started by StartServer.
struct ServerProcess {
  pid_t pid = -1;
  std::string addr;  // 127.0.0.1:PORT
};

// Starts scoe-server on 127.0.0.1:0 with its data in `dir`/data, its log in
// `dir`/server.log and `extra` flags; waits (up to 20 s) until it has written
// its port. `cpus` > 0 pins the server process (and every thread it starts)
// to CPUs 0..cpus-1, so that a bench can give it a known number of cores.
// addr is empty if the server did not come up.
inline ServerProcess StartServer(const std::string& dir,
                                 const std::vector<std::string>& extra = {},
                                 int cpus = 0) {
  const std::string port_file = dir + "/port";
  unlink(port_file.c_str());
  std::vector<std::string> args;
  if (cpus > 0) {
    // taskset execs the server in the same process, before any thread
    // exists: every thread the server starts inherits the mask.
    args = {"/usr/bin/taskset", "-c", absl::StrCat("0-", cpus - 1)};
  }
  const std::vector<std::string> server = {Bin("server/scoe-server"),
                                           "--listen",
                                           "127.0.0.1:0",
                                           "--port-file",
                                           port_file,
                                           "--data-dir",
                                           dir + "/data"};
  args.insert(args.end(), server.begin(), server.end());
  args.insert(args.end(), extra.begin(), extra.end());
  ServerProcess s;
  s.pid =
      testing::Spawn(args, dir + "/server.log", testing::LogMode::kTruncate);
  std::string port;
  for (int i = 0; i < 1000 && port.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::ifstream in(port_file);
    std::getline(in, port);
  }
  if (!port.empty()) s.addr = "127.0.0.1:" + port;
  return s;
}

// Starts `scoe-worker --server addr --role role` with `extra` flags, its log
// at `log`.
inline pid_t StartWorker(const std::string& addr, const std::string& role,
                         const std::string& log,
                         const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {Bin("worker/scoe-worker"), "--server", addr,
                                   "--role", role};
  args.insert(args.end(), extra.begin(), extra.end());
  return testing::Spawn(args, log, testing::LogMode::kTruncate);
}

// SIGTERM to every process, then waits for each.
inline void StopAll(const std::vector<pid_t>& pids) {
  for (pid_t p : pids)
    if (p > 0) kill(p, SIGTERM);
  for (pid_t p : pids)
    if (p > 0) waitpid(p, nullptr, 0);
}

// The middle element of `v` by `less` (the upper one of an even count).
template <typename T, typename Less = std::less<T>>
T Median(std::vector<T> v, Less less = Less()) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end(), less);
  return v[v.size() / 2];
}

// The `p`-quantile (0..1) of `v` by rank; 0 for an empty `v`.
inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * v.size()));
  return v[i];
}

// /proc/loadavg's 1, 5 and 15 minute figures.
inline std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return absl::StrCat(a, " ", b, " ", c);
}

}  // namespace scoe::bench

#endif  // SCOE_BENCH_FLEET_H_
