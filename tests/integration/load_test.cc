// Load test of scoe-server (ctest label `load`): one real server and one real
// learner process on loopback, and 64 evaluator connections (threads of this
// test, each with its own channel, TCP connection and UnitRunner: the
// simulated evaluators of tests/testing/sim_fleet.h) running two
// jobs at once with evaluation units of 1 and 10 scenarios — about 1,700
// units. Checks that every unit is completed exactly once (no unit accepted
// twice, every deliberate re-send and abandoned lease accounted for, the
// server's counters agreeing with the clients'), and that both jobs give
// exactly the `scoe run` result. Reports the LeaseUnit and CompleteUnit round
// trips (p50, p99) and the server's CPU time per unit.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/base/text_proto.h"
#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/integration/harness.h"
#include "tests/testing/process_cpu.h"
#include "tests/testing/sim_fleet.h"

namespace scoe {
namespace {

using std::chrono::milliseconds;
using std::chrono::steady_clock;

constexpr int kEvaluators = 64;
// Every kResendEvery-th unit a thread runs is handed in twice; the second
// must be answered accepted = false.
constexpr int kResendEvery = 25;
// This many leases are abandoned (never completed): they must expire and
// their units be completed by someone else.
constexpr int kAbandoned = 3;

// Job size: test_count sets the snapshot units (3 snapshots), the GA adds
// a few dozen units per round.
std::string Spec(int unit_size) {
  return absl::StrCat(R"(preset: "quick"
episodes: 40
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 500 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: )",
                      unit_size, "\n");
}

using it::Bin;
using it::CurveScores;
using it::Slurp;

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * v.size()));
  return v[i];
}

class Load : public it::ProcessTest {
 protected:
  int Run(const std::vector<std::string>& args, const std::string& log,
          milliseconds timeout = milliseconds(120000)) {
    return WaitFor(Spawn(args, log), timeout);
  }
};

TEST_F(Load, SixtyFourEvaluatorsSmallUnitsExactlyOnce) {
  const std::vector<int> unit_sizes = {1, 10};
  for (int size : unit_sizes) {
    const std::string spec = absl::StrCat(dir_, "/spec", size, ".textproto");
    std::ofstream(spec) << Spec(size);
    ASSERT_EQ(
        Run({Bin("client/scoe"), "run", "--config", spec, "--seed", "7",
             "--threads", "1", "--out", absl::StrCat(dir_, "/reference", size)},
            absl::StrCat("reference", size, ".log")),
        0);
  }
  const std::string port_file = dir_ + "/port";
  const pid_t server =
      Spawn({Bin("server/scoe-server"), "--listen", "127.0.0.1:0", "--data-dir",
             dir_ + "/data", "--lease-seconds", "2", "--port-file", port_file},
            "server.log");
  const auto start_by = steady_clock::now() + milliseconds(20000);
  while (Slurp(port_file).empty() && steady_clock::now() < start_by)
    std::this_thread::sleep_for(milliseconds(20));
  const int port = std::atoi(Slurp(port_file).c_str());
  ASSERT_GT(port, 0) << "server did not start";
  const std::string addr = absl::StrCat("127.0.0.1:", port);
  Spawn({Bin("worker/scoe-worker"), "--server", addr, "--role", "learner"},
        "learner.log");

  // Each evaluator leases (first without waiting, which is the latency
  // sample, then with a long poll), runs with a UnitRunner of its own and
  // completes; the fleet stops and joins them however the test leaves this
  // scope.
  testing::SimFleetOptions fleet_options;
  fleet_options.address = addr;
  fleet_options.evaluators = kEvaluators;
  fleet_options.name_prefix = "load-";
  // Units per response: 1..4, varying across threads.
  fleet_options.max_units = [](int i) { return 1 + i % 4; };
  fleet_options.long_poll_ms = 300;
  fleet_options.resend_every = kResendEvery;
  fleet_options.abandon = kAbandoned;
  fleet_options.answerer = [](int) {
    return std::make_unique<testing::RunningAnswerer>();
  };
  testing::SimFleet fleet(fleet_options);
  const double cpu0 = ProcessCpuSeconds(server);

  rpc::ClientOptions o;
  o.server = addr;
  auto jobs = v1::JobService::NewStub(*rpc::MakeChannel(o));
  std::vector<std::string> ids;
  for (int size : unit_sizes) {
    v1::SubmitRequest req;
    ASSERT_TRUE(
        ParseTextProto(Spec(size), "load spec", req.mutable_spec()).ok());
    req.mutable_spec()->set_seed(7);
    v1::SubmitResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(60));
    ctx->set_wait_for_ready(true);
    grpc::Status s = jobs->Submit(ctx.get(), req, &resp);
    ASSERT_TRUE(s.ok()) << s.error_code() << ": " << s.error_message();
    ids.push_back(resp.job_id());
  }
  // Both jobs to the end, within 3 minutes.
  std::vector<v1::JobStatus> final(ids.size());
  const auto end = steady_clock::now() + milliseconds(180000);
  for (size_t j = 0; j < ids.size(); ++j) {
    while (steady_clock::now() < end) {
      v1::GetJobRequest g;
      g.set_job_id(ids[j]);
      auto ctx = rpc::MakeContext("", absl::Seconds(5));
      if (jobs->Get(ctx.get(), g, &final[j]).ok() &&
          final[j].state() != v1::JOB_STATE_RUNNING)
        break;
      if (fleet.failed()) break;
      std::this_thread::sleep_for(milliseconds(50));
    }
  }
  const double cpu = ProcessCpuSeconds(server) - cpu0;
  testing::SimTally tally = fleet.Finish();
  for (const std::string& e : tally.errors) ADD_FAILURE() << e;
  // Every LeaseUnit call without wait is a latency sample, empty or not.
  tally.lease_ms.insert(tally.lease_ms.end(), tally.empty_lease_ms.begin(),
                        tally.empty_lease_ms.end());

  // The counters once every evaluator has stopped: a re-send can reach the
  // server after the job has ended.
  for (size_t j = 0; j < ids.size(); ++j) {
    v1::GetJobRequest g;
    g.set_job_id(ids[j]);
    auto ctx = rpc::MakeContext("", absl::Seconds(5));
    ASSERT_TRUE(jobs->Get(ctx.get(), g, &final[j]).ok());
  }
  int64_t server_completed = 0, server_duplicates = 0, server_expired = 0;
  for (size_t j = 0; j < ids.size(); ++j) {
    ASSERT_EQ(final[j].state(), v1::JOB_STATE_SUCCEEDED)
        << ids[j] << ": " << final[j].error();
    server_completed += final[j].units_completed();
    server_duplicates += final[j].duplicate_completions();
    server_expired += final[j].leases_expired();
  }
  // Exactly once: no unit accepted twice, and the clients' accepted units
  // plus the learner's are the server's count.
  int64_t eval_accepted = 0;
  for (const auto& [unit, n] : tally.accepted) {
    EXPECT_EQ(n, 1) << unit.first << " unit " << unit.second;
    eval_accepted += n;
  }
  // Training units: one per 10 episodes of a 40-episode job... counted by the
  // server; the evaluators' share must be all the rest.
  std::set<std::string> accepted_jobs;
  for (const auto& [unit, n] : tally.accepted) accepted_jobs.insert(unit.first);
  EXPECT_EQ(accepted_jobs.size(), ids.size());
  const int64_t train_units = server_completed - eval_accepted;
  EXPECT_GE(train_units, 2 * static_cast<int64_t>(ids.size()));
  EXPECT_LE(train_units, 8 * static_cast<int64_t>(ids.size()));
  EXPECT_GT(eval_accepted, 1500);
  // Every re-send was refused, and the server counted exactly the refused
  // completions (re-sends and late firsts) as duplicates.
  EXPECT_GT(tally.resent, 20);
  EXPECT_EQ(tally.resent_refused, tally.resent);
  EXPECT_EQ(server_duplicates, tally.resent + tally.first_refused);
  // The abandoned leases expired and their units were issued again.
  EXPECT_EQ(tally.abandoned, kAbandoned);
  EXPECT_GE(server_expired, kAbandoned);

  for (size_t j = 0; j < ids.size(); ++j) {
    v1::FetchResultsRequest req;
    req.set_job_id(ids[j]);
    v1::FetchResultsResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(60));
    ASSERT_TRUE(jobs->FetchResults(ctx.get(), req, &resp).ok());
    const std::string res = absl::StrCat(dir_, "/results-", ids[j]);
    ASSERT_EQ(::mkdir(res.c_str(), 0755), 0);
    for (const v1::ResultFile& f : resp.files())
      std::ofstream(res + "/" + f.name(), std::ios::binary) << f.content();
    const std::string ref = absl::StrCat(dir_, "/reference", unit_sizes[j]);
    EXPECT_FALSE(CurveScores(res).empty());
    EXPECT_EQ(CurveScores(res), CurveScores(ref)) << ids[j];
    EXPECT_EQ(Slurp(res + "/hardest.csv"), Slurp(ref + "/hardest.csv"));
    EXPECT_EQ(Slurp(res + "/model.pb"), Slurp(ref + "/model.pb")) << ids[j];
  }

  const std::string report = absl::StrFormat(
      "load: %d evaluator connections, %d units accepted (%d evaluation), "
      "%d duplicates refused, %d leases expired; LeaseUnit p50 %.2f ms p99 "
      "%.2f ms (%d calls); CompleteUnit p50 %.2f ms p99 %.2f ms (%d calls); "
      "server CPU %.2f s = %.0f us per unit",
      kEvaluators, server_completed, eval_accepted, server_duplicates,
      server_expired, Percentile(tally.lease_ms, 0.5),
      Percentile(tally.lease_ms, 0.99), tally.lease_ms.size(),
      Percentile(tally.complete_ms, 0.5), Percentile(tally.complete_ms, 0.99),
      tally.complete_ms.size(), cpu,
      1e6 * cpu / std::max<int64_t>(1, server_completed));
  std::printf("%s\n", report.c_str());
  RecordProperty("report", report);
}

}  // namespace
}  // namespace scoe
