// The data directory when things go wrong (docs/distributed.md,
// "Durability"), with a real scoe-server, learner and evaluator:
//  - DiskFull (label `disk`; root, to mount a small tmpfs): the disk fills
//    mid-job; the log and `scoe status`/`scoe list` name the job, the file and
//    the error, no units are leased, and once the space is freed the job goes
//    on by itself to the result of `scoe run`, byte for byte.
//  - DamagedCheckpoints: the server is killed mid-job and the data directory
//    damaged: a truncated checkpoint resumes from the previous one (same
//    bytes), a job whose checkpoints are both corrupted fails naming the
//    file, a job with a corrupted meta is listed as failed naming it; the
//    undamaged job is unaffected.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "tests/integration/harness.h"
#include "tests/testing/small_fs.h"

namespace scoe {
namespace {

using it::Bin;
using it::kTinySpec;
using it::Slurp;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

class Durability : public it::ProcessTest {
 protected:
  void SetUp() override {
    it::ProcessTest::SetUp();
    if (HasFatalFailure()) return;
    spec_ = dir_ + "/tiny.textproto";
    std::ofstream(spec_) << kTinySpec;
  }
  void Reference() {
    ASSERT_EQ(Cli({"run", "--config", spec_, "--seed", "7", "--threads", "1",
                   "--out", dir_ + "/reference"}),
              0);
  }
  std::string Submit() {
    return CliLastLine(Remote({"submit", "--config", spec_, "--seed", "7"}));
  }
  void ExpectSameAsReference(const std::string& job) {
    std::string out;
    ASSERT_EQ(Cli(Remote({"watch", job}), &out, milliseconds(240000)), 0)
        << out;
    const std::string res = absl::StrCat(dir_, "/results-", job);
    ASSERT_EQ(Cli(Remote({"results", job, "--out", res}), &out), 0) << out;
    it::ExpectSameResults(res, dir_ + "/reference");
  }
  std::string spec_;
};

// Writes `path` until the filesystem has no room left (ENOSPC).
void FillUp(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  const std::string chunk(64 << 10, 'f');
  for (size_t size = chunk.size(); size >= 512; size /= 2) {
    while (::write(fd, chunk.data(), size) == static_cast<ssize_t>(size)) {
    }
  }
  ::fsync(fd);
  ::close(fd);
  struct statvfs vfs;
  ASSERT_EQ(::statvfs(path.c_str(), &vfs), 0);
  EXPECT_LT(vfs.f_bavail * vfs.f_bsize, 64u << 10) << "not full";
}

TEST_F(Durability, DiskFullStallsTheJobUntilSpaceIsFreed) {
  SmallFs fs(64 << 20);
  if (!fs.ok()) {
    std::fprintf(stderr, "skipped: %s\n", fs.why().c_str());
    GTEST_SKIP() << fs.why();
  }
  Reference();
  // The server's data directory is on the small filesystem.
  ASSERT_EQ(::mkdir((fs.path() + "/data").c_str(), 0755), 0);
  ASSERT_EQ(::symlink((fs.path() + "/data").c_str(), (dir_ + "/data").c_str()),
            0);
  StartServer(0);
  StartWorker("learner");
  StartWorker("evaluator");
  const std::string job = Submit();
  ASSERT_FALSE(job.empty());
  const std::string filler = fs.path() + "/filler";
  FillUp(filler);

  // The next checkpoint cannot be written: the job stalls.
  ASSERT_TRUE(WaitUntil(
      job, [](const v1::JobStatus& s) { return s.has_persist_stall(); },
      milliseconds(120000)));
  v1::JobStatus st = Status(job);
  EXPECT_EQ(st.state(), v1::JOB_STATE_RUNNING);
  EXPECT_TRUE(absl::StrContains(st.persist_stall().file(),
                                absl::StrCat("/jobs/", job, "/")))
      << st.persist_stall().file();
  EXPECT_TRUE(
      absl::StrContains(st.persist_stall().error(), "No space left on device"))
      << st.persist_stall().error();
  // The units already leased come back; no new one goes out.
  ASSERT_TRUE(WaitUntil(
      job, [](const v1::JobStatus& s) { return s.units_leased() == 0; },
      milliseconds(60000)));
  const int64_t completed = Status(job).units_completed();
  std::this_thread::sleep_for(milliseconds(3000));
  st = Status(job);
  EXPECT_EQ(st.units_leased(), 0);
  EXPECT_EQ(st.units_completed(), completed);
  EXPECT_TRUE(st.has_persist_stall());
  EXPECT_GE(st.persist_stall().attempts(), 2);  // retried every second

  const std::string log = Slurp(dir_ + "/server.log");
  EXPECT_TRUE(absl::StrContains(log, absl::StrCat("write failed: ", job, ": ")))
      << log;
  EXPECT_TRUE(absl::StrContains(log, st.persist_stall().file())) << log;
  EXPECT_TRUE(absl::StrContains(log, "No space left on device")) << log;
  std::string out;
  ASSERT_EQ(Cli(Remote({"status", job}), &out), 0) << out;
  EXPECT_TRUE(
      absl::StrContains(out, absl::StrCat("stalled: cannot persist '",
                                          st.persist_stall().file(), "'")))
      << out;
  EXPECT_TRUE(absl::StrContains(out, "No space left on device")) << out;
  ASSERT_EQ(Cli(Remote({"list"}), &out), 0) << out;
  EXPECT_TRUE(absl::StrContains(out, "stalled: cannot persist")) << out;

  // Room again: the job goes on by itself.
  ASSERT_EQ(::unlink(filler.c_str()), 0);
  ExpectSameAsReference(job);
  EXPECT_FALSE(Status(job).has_persist_stall());
  EXPECT_TRUE(
      absl::StrContains(Slurp(dir_ + "/server.log"), "failed attempts"));
  // Unmounted before the TempDir under it goes.
  for (pid_t p : procs_) kill(p, SIGKILL);
  for (pid_t p : procs_) waitpid(p, nullptr, 0);
  procs_.clear();
  fs.Unmount();
}

// Replaces `path` with its first `keep` bytes (negative: drops that many).
void Truncate(const std::string& path, int keep) {
  std::string content = Slurp(path);
  ASSERT_FALSE(content.empty()) << path;
  const size_t n = keep >= 0 ? keep : content.size() + keep;
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      << content.substr(0, n);
}
void Corrupt(const std::string& path) {
  std::string content = Slurp(path);
  ASSERT_GT(content.size(), 30u) << path;
  content.back() ^= 0x5a;  // the payload is the envelope's last field
  std::ofstream(path, std::ios::binary | std::ios::trunc) << content;
}

TEST_F(Durability, DamagedCheckpointsResumeFromThePreviousOrFailNamingTheFile) {
  Reference();
  // A checkpoint at every phase boundary, so that each job has a previous
  // one mid-job (with the default cadence a short job's first checkpoint is
  // its only one for 10 s). Job a's fallback is older than its result log
  // (removed when checkpoint.pb landed): the log is not replayed and the
  // phases after checkpoint.prev.pb run again.
  const std::vector<std::string> every = {"--checkpoint-seconds", "0"};
  const pid_t server = StartServer(0, every);
  StartWorker("learner");
  StartWorker("evaluator");
  const std::string a = Submit(), b = Submit(), c = Submit(), d = Submit();
  // Mid-job, with a previous checkpoint each.
  for (const std::string& j : {a, b, c, d}) {
    WaitUntil(
        j,
        [](const v1::JobStatus& s) {
          return s.episodes() >= 10 || s.state() != 1;
        },
        milliseconds(180000));
  }
  for (const std::string& j : {a, b}) {
    ASSERT_EQ(Status(j).state(), v1::JOB_STATE_RUNNING) << j;
  }
  Kill(server);
  const std::string jobs = dir_ + "/data/jobs/";
  for (const std::string& j : {a, b}) {
    ASSERT_EQ(::access((jobs + j + "/checkpoint.prev.pb").c_str(), F_OK), 0)
        << j << " has no previous checkpoint";
  }
  Truncate(jobs + a + "/checkpoint.pb", -5);  // resumes from prev
  Corrupt(jobs + b + "/checkpoint.pb");       // both bad: fails
  Truncate(jobs + b + "/checkpoint.prev.pb", 12);
  Corrupt(jobs + c + "/meta.pb");  // fails naming meta.pb
  StartServer(port_, every);

  const std::string log = Slurp(dir_ + "/server.log");
  EXPECT_TRUE(absl::StrContains(
      log,
      absl::StrCat("job ", a, ": '", jobs, a, "/checkpoint.pb' is damaged")))
      << log;
  EXPECT_TRUE(absl::StrContains(log, "resuming from the previous checkpoint"))
      << log;
  v1::JobStatus sb = Status(b);
  EXPECT_EQ(sb.state(), v1::JOB_STATE_FAILED);
  EXPECT_TRUE(absl::StrContains(sb.error(), jobs + b + "/checkpoint.pb"))
      << sb.error();
  EXPECT_TRUE(absl::StrContains(sb.error(), jobs + b + "/checkpoint.prev.pb"))
      << sb.error();
  v1::JobStatus sc = Status(c);
  EXPECT_EQ(sc.state(), v1::JOB_STATE_FAILED);
  EXPECT_TRUE(absl::StrContains(sc.error(), jobs + c + "/meta.pb"))
      << sc.error();
  std::string out;
  ASSERT_EQ(Cli(Remote({"list"}), &out), 0) << out;
  EXPECT_TRUE(absl::StrContains(out, c)) << out;

  ExpectSameAsReference(a);
  ExpectSameAsReference(d);  // undamaged
  EXPECT_EQ(Status(a).restarts(), 1);
}

}  // namespace
}  // namespace scoe
