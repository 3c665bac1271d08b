// Shared by the multi-process tests: the tiny job every integration test runs,
// file and process helpers, and ProcessTest, a fixture that owns a scratch
// directory and the scoe-server, scoe-worker and scoe processes it starts
// ($SCOE_BIN_DIR), killing them when the test ends. The directory is removed
// after a passing test unless SCOE_IT_KEEP=1.
#ifndef SCOE_TESTS_INTEGRATION_HARNESS_H_
#define SCOE_TESTS_INTEGRATION_HARNESS_H_

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/testing/spawn.h"
#include "tests/testing/temp_dir.h"

namespace scoe::it {

using std::chrono::milliseconds;
using std::chrono::steady_clock;

// A job of a few seconds: the `quick` preset cut down to 40 episodes, a
// population of 10 for 3 generations and 50 test scenarios.
inline constexpr char kTinySpec[] = R"(preset: "quick"
episodes: 40
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
)";

inline std::string Bin(const std::string& rel) {
  const char* dir = std::getenv("SCOE_BIN_DIR");
  return absl::StrCat(dir ? dir : ".", "/", rel);
}

inline std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline int FreePort() {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

// curve.csv without the wall-clock column (train_seconds).
inline std::string CurveScores(const std::string& dir) {
  std::string out;
  for (absl::string_view line :
       absl::StrSplit(Slurp(dir + "/curve.csv"), '\n')) {
    std::vector<std::string> f = absl::StrSplit(line, ',');
    if (f.size() < 2) continue;
    f.erase(f.begin() + 1);
    absl::StrAppend(&out, absl::StrJoin(f, ","), "\n");
  }
  return out;
}

// Two results directories of the same spec hold the same result: curve
// scores, hardest scenarios and model bytes.
inline void ExpectSameResults(const std::string& res, const std::string& ref) {
  EXPECT_EQ(CurveScores(res), CurveScores(ref)) << res << " vs " << ref;
  EXPECT_FALSE(CurveScores(res).empty()) << res;
  EXPECT_EQ(Slurp(res + "/hardest.csv"), Slurp(ref + "/hardest.csv")) << res;
  EXPECT_EQ(Slurp(res + "/model.pb"), Slurp(ref + "/model.pb")) << res;
  EXPECT_GT(Slurp(res + "/model.pb").size(), 1000u) << res;
}

class ProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    dir_ = tmp_.path();
  }
  void TearDown() override {
    for (pid_t p : procs_) kill(p, SIGKILL);
    for (pid_t p : procs_) waitpid(p, nullptr, 0);
    // SCOE_IT_KEEP=1 keeps the directory (logs, data dir) of a passing test.
    const char* keep = std::getenv("SCOE_IT_KEEP");
    if (HasFailure() || (keep != nullptr && std::string(keep) == "1")) {
      tmp_.Keep();
      std::fprintf(stderr, "logs kept in %s\n", dir_.c_str());
    }
  }

  // Starts args (args[0] a path) with its output in `log` under the test's
  // directory; TearDown kills whatever is still running.
  pid_t Spawn(const std::vector<std::string>& args, const std::string& log) {
    const pid_t pid = scoe::testing::Spawn(args, dir_ + "/" + log);
    procs_.push_back(pid);
    return pid;
  }
  // Waits for `pid` up to `timeout`; SIGKILLs it after. Returns the exit code
  // (-1 if killed).
  int WaitFor(pid_t pid, milliseconds timeout) {
    const auto end = steady_clock::now() + timeout;
    int status = 0;
    while (waitpid(pid, &status, WNOHANG) == 0) {
      if (steady_clock::now() > end) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        ADD_FAILURE() << "process " << pid << " timed out";
        break;
      }
      std::this_thread::sleep_for(milliseconds(20));
    }
    procs_.erase(std::remove(procs_.begin(), procs_.end(), pid), procs_.end());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  void Kill(pid_t pid, int sig = SIGKILL) {
    kill(pid, sig);
    WaitFor(pid, milliseconds(10000));
  }
  // Writes `text` to `name` under the test's directory with `mode` (0600 by
  // default: what a token file must have) and returns its path.
  std::string SecretFile(const std::string& name, const std::string& text,
                         mode_t mode = 0600) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
    chmod(path.c_str(), mode);
    return path;
  }
  // Runs the scoe CLI; its stdout and stderr go to `out` (if given).
  int Cli(std::vector<std::string> args, std::string* out = nullptr,
          milliseconds timeout = milliseconds(90000)) {
    args.insert(args.begin(), Bin("client/scoe"));
    const std::string log = absl::StrCat("cli-", ++cli_calls_, ".log");
    const int rc = WaitFor(Spawn(args, log), timeout);
    if (out) *out = Slurp(dir_ + "/" + log);
    return rc;
  }
  // The last line `scoe args...` printed, after checking that it exited 0.
  std::string CliLastLine(const std::vector<std::string>& args) {
    std::string out;
    EXPECT_EQ(Cli(args, &out), 0) << out;
    std::vector<std::string> lines =
        absl::StrSplit(out, '\n', absl::SkipEmpty());
    return lines.empty() ? "" : lines.back();
  }

  // Starts a server on `port` (0: any) and waits until it listens.
  pid_t StartServer(int port, std::vector<std::string> extra = {}) {
    const std::string port_file = dir_ + "/port";
    unlink(port_file.c_str());
    std::vector<std::string> args = {Bin("server/scoe-server"),
                                     "--listen",
                                     absl::StrCat("127.0.0.1:", port),
                                     "--data-dir",
                                     dir_ + "/data",
                                     "--lease-seconds",
                                     "2",
                                     "--port-file",
                                     port_file};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_t pid = Spawn(args, "server.log");
    const auto end = steady_clock::now() + milliseconds(20000);
    while (Slurp(port_file).empty() && steady_clock::now() < end) {
      std::this_thread::sleep_for(milliseconds(20));
    }
    port_ = std::atoi(Slurp(port_file).c_str());
    EXPECT_GT(port_, 0) << "server did not start";
    addr_ = absl::StrCat("127.0.0.1:", port_);
    rpc::ClientOptions o;
    o.server = addr_;
    o.tls_ca = tls_ca_;
    channel_ = *rpc::MakeChannel(o);
    jobs_ = v1::JobService::NewStub(channel_);
    workers_ = v1::WorkerService::NewStub(channel_);
    return pid;
  }
  pid_t StartWorker(const std::string& role, const std::string& addr = "") {
    std::vector<std::string> args = {Bin("worker/scoe-worker"), "--server",
                                     addr.empty() ? addr_ : addr, "--role",
                                     role};
    if (!tls_ca_.empty()) args.insert(args.end(), {"--tls-ca", tls_ca_});
    return Spawn(args, absl::StrCat(role, "-", ++workers_started_, ".log"));
  }
  // `args` of a remote CLI command, then --server (and --tls-ca if set).
  std::vector<std::string> Remote(std::vector<std::string> args) const {
    args.insert(args.end(), {"--server", addr_});
    if (!tls_ca_.empty()) args.insert(args.end(), {"--tls-ca", tls_ca_});
    return args;
  }
  v1::JobStatus Status(const std::string& job, const std::string& token = "") {
    v1::GetJobRequest req;
    req.set_job_id(job);
    v1::JobStatus st;
    // A generous deadline: the server shares 2 cores and the disk with the
    // workers and, in the full suite, with other tests.
    auto ctx = rpc::MakeContext(token, absl::Seconds(30));
    const grpc::Status status = jobs_->Get(ctx.get(), req, &st);
    if (!status.ok()) {
      // No state (JOB_STATE_UNSPECIFIED); the error names the failed call,
      // for assertions that print it.
      st.Clear();
      st.set_error(absl::StrCat("GetJob RPC failed: ", status.error_code(), " ",
                                status.error_message()));
    }
    return st;
  }
  // Polls until `pred` holds (or fails the test after `timeout`).
  bool WaitUntil(const std::string& job,
                 const std::function<bool(const v1::JobStatus&)>& pred,
                 milliseconds timeout = milliseconds(60000)) {
    const auto end = steady_clock::now() + timeout;
    while (steady_clock::now() < end) {
      if (pred(Status(job))) return true;
      std::this_thread::sleep_for(milliseconds(5));
    }
    ADD_FAILURE() << "condition not reached for job " << job;
    return false;
  }

  TempDir tmp_{"scoe-it-"};
  std::string dir_, addr_;
  std::string tls_ca_;  // non-empty: workers, CLI and channel_ use TLS
  int port_ = 0;
  std::vector<pid_t> procs_;
  int cli_calls_ = 0, workers_started_ = 0;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::JobService::Stub> jobs_;
  std::unique_ptr<v1::WorkerService::Stub> workers_;
};

}  // namespace scoe::it

#endif  // SCOE_TESTS_INTEGRATION_HARNESS_H_
