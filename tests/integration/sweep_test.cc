// Sweeps end to end (docs/sweeps.md): a 2x2 sweep of the tiny job run by
// `scoe sweep run` in one process and by a real scoe-server with two learners
// and an evaluator on loopback. The reference for each job is `scoe run
// --config` of its resolved spec (`scoe sweep show --specs`); both ways must
// give exactly its results, survive an interruption (a deleted results
// directory; a killed server) and never run a job twice.
#include <sys/stat.h>

#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/integration/harness.h"

namespace scoe {
namespace {

using it::kTinySpec;
using it::Slurp;
using std::chrono::milliseconds;
using std::chrono::steady_clock;

const std::vector<std::string> kLabels = {
    "mode=scoe,seed=7", "mode=scoe,seed=8", "mode=random,seed=7",
    "mode=random,seed=8"};

int64_t MTimeNs(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return -1;
  return static_cast<int64_t>(st.st_mtim.tv_sec) * 1000000000 +
         st.st_mtim.tv_nsec;
}

class Sweeps : public it::ProcessTest {
 protected:
  void SetUp() override {
    it::ProcessTest::SetUp();
    if (HasFatalFailure()) return;
    file_ = dir_ + "/sweep.textproto";
    std::ofstream(file_) << "name: \"it\"\nbase {\n"
                         << kTinySpec
                         << "}\n"
                            "axes { field: \"mode\" values: [\"scoe\", "
                            "\"random\"] }\n"
                            "axes { field: \"seed\" range { from: 7 to: 8 } "
                            "}\n";
    std::string out;
    ASSERT_EQ(Cli({"sweep", "show", file_, "--specs", dir_ + "/specs"}, &out),
              0)
        << out;
    // "sweep s...: 4 jobs (axes: mode, seed)"
    std::vector<std::string> words = absl::StrSplit(out, ' ');
    ASSERT_GE(words.size(), 2u);
    sweep_id_ = words[1].substr(0, words[1].size() - 1);
    ASSERT_EQ(sweep_id_.size(), 17u) << out;
    // The references, all at once.
    ASSERT_EQ(::mkdir((dir_ + "/reference").c_str(), 0755), 0);
    std::vector<pid_t> refs;
    for (const std::string& label : kLabels) {
      ASSERT_FALSE(Slurp(Spec(label)).empty()) << label;
      refs.push_back(Spawn({it::Bin("client/scoe"), "run", "--config",
                            Spec(label), "--threads", "1", "--out", Ref(label)},
                           absl::StrCat("reference-", label, ".log")));
    }
    for (pid_t p : refs) ASSERT_EQ(WaitFor(p, milliseconds(120000)), 0);
  }
  std::string Spec(const std::string& label) const {
    return absl::StrCat(dir_, "/specs/", label, ".textproto");
  }
  std::string Ref(const std::string& label) const {
    return absl::StrCat(dir_, "/reference/", label);
  }
  // Exactly `scoe run`'s results, spec included.
  void ExpectReference(const std::string& results_dir) {
    for (const std::string& label : kLabels) {
      SCOPED_TRACE(label);
      const std::string d = absl::StrCat(results_dir, "/", label);
      it::ExpectSameResults(d, Ref(label));
      EXPECT_EQ(Slurp(d + "/spec.textproto"),
                Slurp(Ref(label) + "/spec.textproto"));
      EXPECT_EQ(Slurp(d + "/train.csv"), Slurp(Ref(label) + "/train.csv"));
    }
    // sweep.csv: a header and one succeeded row per job, in product order.
    std::vector<std::string> rows = absl::StrSplit(
        Slurp(results_dir + "/sweep.csv"), '\n', absl::SkipEmpty());
    ASSERT_EQ(rows.size(), 5u) << Slurp(results_dir + "/sweep.csv");
    EXPECT_TRUE(absl::StartsWith(
        rows[0], "mode,seed,job_id,state,episodes,final_mean_score,"))
        << rows[0];
    for (size_t j = 0; j < kLabels.size(); ++j) {
      std::vector<std::string> cells = absl::StrSplit(rows[j + 1], ',');
      ASSERT_GE(cells.size(), 6u);
      EXPECT_EQ(absl::StrCat("mode=", cells[0], ",seed=", cells[1]),
                kLabels[j]);
      EXPECT_EQ(cells[3], "succeeded");
      EXPECT_EQ(cells[4], "40");
    }
  }
  // Fetches the sweep's status into `st`, which is left as it was when the
  // call fails. The deadline is generous: in the full suite this call shares
  // 2 cores and the disk with the workers' jobs and with other tests (an
  // image build, for one), and the server persists every job it creates.
  grpc::Status GetSweep(v1::SweepStatus* st) {
    v1::GetSweepRequest req;
    req.set_sweep_id(sweep_id_);
    v1::SweepStatus fresh;
    auto ctx = rpc::MakeContext("", absl::Seconds(30));
    grpc::Status status = jobs_->GetSweep(ctx.get(), req, &fresh);
    if (status.ok()) *st = std::move(fresh);
    return status;
  }

  std::string file_, sweep_id_;
};

TEST_F(Sweeps, LocalRunGivesScoeRunResultsAndResumes) {
  const std::string out_dir = dir_ + "/local";
  std::string out;
  ASSERT_EQ(Cli({"sweep", "run", file_, "--out", out_dir, "--parallel", "2",
                 "--threads", "1"},
                &out),
            0)
      << out;
  ExpectReference(out_dir);
  // Interrupted: one job's directory is gone. Only that job runs again.
  const std::string kept = out_dir + "/" + kLabels[0] + "/model.pb";
  const int64_t kept_mtime = MTimeNs(kept);
  ASSERT_EQ(
      std::system(
          absl::StrCat("rm -rf '", out_dir, "/", kLabels[2], "'").c_str()),
      0);
  ASSERT_EQ(Cli({"sweep", "run", file_, "--out", out_dir}, &out), 0) << out;
  EXPECT_NE(out.find("4 jobs, 3 already complete"), std::string::npos) << out;
  EXPECT_NE(out.find(kLabels[2] + " (job"), std::string::npos) << out;
  EXPECT_EQ(out.find(kLabels[0] + " (job"), std::string::npos) << out;
  EXPECT_EQ(MTimeNs(kept), kept_mtime);
  ExpectReference(out_dir);
  // A directory holding another job's results is never overwritten.
  ASSERT_EQ(std::system(absl::StrCat("rm -rf '", out_dir, "/", kLabels[3],
                                     "' && cp -r '", out_dir, "/", kLabels[1],
                                     "' '", out_dir, "/", kLabels[3], "'")
                            .c_str()),
            0);
  EXPECT_EQ(Cli({"sweep", "run", file_, "--out", out_dir}, &out), 2) << out;
  EXPECT_NE(out.find("holds the results of another job"), std::string::npos)
      << out;
}

TEST_F(Sweeps, ServerRunsLearnersManyJobsAtOnceAndResumesAfterARestart) {
  pid_t server = StartServer(it::FreePort());
  StartWorker("learner");
  StartWorker("learner");
  StartWorker("evaluator");
  std::string out;
  // Refused before anything is created, naming the axis.
  const std::string bad = dir_ + "/bad.textproto";
  std::ofstream(bad) << "axes { field: \"ga.mux\" values: [\"1\"] }\n";
  EXPECT_EQ(Cli(Remote({"sweep", "submit", bad}), &out), 2) << out;
  EXPECT_NE(out.find("axis ga.mux"), std::string::npos) << out;
  EXPECT_EQ(Cli(Remote({"sweep", "status", "s0000000000000000"}), &out), 2);
  EXPECT_NE(out.find("NOT_FOUND"), std::string::npos) << out;

  ASSERT_EQ(CliLastLine(Remote({"sweep", "submit", file_})), sweep_id_);
  v1::SweepStatus st;
  const grpc::Status got = GetSweep(&st);
  ASSERT_TRUE(got.ok()) << "GetSweep: " << got.error_code() << " "
                        << got.error_message();
  ASSERT_EQ(st.jobs_size(), 4);
  // The last job waits for a learner to free up: cancel it while queued.
  const std::string last = st.sweep().jobs(3).job_id();
  ASSERT_EQ(Status(last).state(), v1::JOB_STATE_QUEUED);
  ASSERT_EQ(Cli(Remote({"cancel", last}), &out), 0) << out;
  EXPECT_EQ(Status(last).state(), v1::JOB_STATE_CANCELLED);

  // Two jobs at once (one per learner), never more; the server is killed
  // while a job is half way.
  int max_running = 0;
  auto poll = [&]() {
    if (!GetSweep(&st).ok()) return false;  // Polled again.
    int running = 0;
    bool half_way = false;
    for (const v1::JobStatus& j : st.jobs()) {
      running += j.state() == v1::JOB_STATE_RUNNING;
      half_way |= j.state() == v1::JOB_STATE_RUNNING && j.episodes() >= 20;
    }
    max_running = std::max(max_running, running);
    return half_way;
  };
  const auto end = steady_clock::now() + milliseconds(120000);
  while (!poll() && steady_clock::now() < end)
    std::this_thread::sleep_for(milliseconds(5));
  ASSERT_LT(steady_clock::now(), end) << "no job got half way";
  Kill(server);
  server = StartServer(port_);
  // The same file again: the same sweep, no new job; the cancelled one is
  // queued again.
  ASSERT_EQ(Cli(Remote({"sweep", "submit", file_}), &out), 0) << out;
  EXPECT_NE(out.find(absl::StrCat("resubmitted sweep ", sweep_id_,
                                  ": 4 jobs (0 new, 3 already there, 1 "
                                  "queued again)")),
            std::string::npos)
      << out;
  EXPECT_EQ(out.substr(out.rfind(sweep_id_)), sweep_id_ + "\n") << out;
  {
    v1::ListResponse list;
    auto ctx = rpc::MakeContext("", absl::Seconds(30));
    ASSERT_TRUE(jobs_->List(ctx.get(), v1::ListRequest(), &list).ok());
    std::set<std::string> ids;
    for (const v1::JobStatus& j : list.jobs()) ids.insert(j.job_id());
    std::set<std::string> want;
    for (const SweepJobRecord& j : st.sweep().jobs()) want.insert(j.job_id());
    EXPECT_EQ(list.jobs_size(), 4);
    EXPECT_EQ(ids, want);
  }
  const auto done_by = steady_clock::now() + milliseconds(200000);
  while (steady_clock::now() < done_by) {
    poll();
    bool all = st.jobs_size() == 4;
    for (const v1::JobStatus& j : st.jobs())
      all &= j.state() == v1::JOB_STATE_SUCCEEDED;
    if (all) break;
    std::this_thread::sleep_for(milliseconds(5));
  }
  EXPECT_EQ(max_running, 2);
  int resumed = 0;
  for (const v1::JobStatus& j : st.jobs()) {
    EXPECT_EQ(j.state(), v1::JOB_STATE_SUCCEEDED) << j.job_id() << j.error();
    resumed += j.restarts() > 0;
  }
  EXPECT_GE(resumed, 1);
  EXPECT_EQ(st.sweep().resubmissions(), 1);

  ASSERT_EQ(Cli(Remote({"sweep", "status", sweep_id_}), &out), 0) << out;
  EXPECT_NE(out.find("4 jobs: 4 succeeded"), std::string::npos) << out;
  EXPECT_NE(out.find("random  8"), std::string::npos) << out;
  const std::string res = dir_ + "/fetched";
  ASSERT_EQ(Cli(Remote({"sweep", "results", sweep_id_, "--out", res}), &out), 0)
      << out;
  ExpectReference(res);
  // Fetched once: a second call finds every directory complete.
  ASSERT_EQ(Cli(Remote({"sweep", "results", sweep_id_, "--out", res}), &out), 0)
      << out;
  EXPECT_NE(out.find("(0 fetched, 4 already there)"), std::string::npos) << out;
  ASSERT_EQ(Cli(Remote({"sweep", "list"}), &out), 0) << out;
  EXPECT_NE(out.find(sweep_id_ + " it: 4 jobs: 4 succeeded"), std::string::npos)
      << out;
}

}  // namespace
}  // namespace scoe
