// Load test of scoe-server (ctest label `load`): one real server and one real
// learner process on loopback, and 64 evaluator connections (threads of this
// test, each with its own channel, TCP connection and UnitRunner) running two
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
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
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
#include "common/nn/numerics.h"
#include "common/runner/unit_runner.h"
#include "gtest/gtest.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/integration/harness.h"
#include "tests/testing/process_cpu.h"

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

// What all evaluator threads saw, merged.
struct Tally {
  std::mutex mu;
  std::map<std::pair<std::string, int64_t>, int> accepted;  // per unit
  int64_t resent = 0;          // deliberate second completions
  int64_t resent_refused = 0;  // ... answered accepted = false
  int64_t first_refused = 0;   // first completions answered accepted = false
  int64_t abandoned = 0;
  std::vector<double> lease_ms, complete_ms;
  std::vector<std::string> errors;
};

// One evaluator connection: registers, leases (first without waiting, which
// is the latency sample, then with a long poll), runs, completes.
void Evaluator(const std::string& addr, int index, std::atomic<bool>* stop,
               std::atomic<int>* to_abandon, Tally* tally) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(rpc::kMaxMessageBytes);
  args.SetMaxSendMessageSize(rpc::kMaxMessageBytes);
  // A channel of its own: one TCP connection per evaluator.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  auto stub = v1::WorkerService::NewStub(grpc::CreateCustomChannel(
      addr, grpc::InsecureChannelCredentials(), args));
  auto fail = [&](const std::string& what, const grpc::Status& s) {
    std::lock_guard<std::mutex> lock(tally->mu);
    tally->errors.push_back(
        absl::StrCat("evaluator ", index, ": ", what, ": ", s.error_message()));
  };
  v1::RegisterRequest reg;
  reg.set_role(v1::ROLE_EVALUATOR);
  reg.set_name(absl::StrCat("load-", index));
  // The same arithmetic as the learner (UnitRunner runs in this process): a
  // worker without a fingerprint gets no units of a pinned job.
  reg.set_numerics_fingerprint(nn::NumericsFingerprint());
  v1::RegisterResponse me;
  {
    auto ctx = rpc::MakeContext("", absl::Seconds(10));
    if (grpc::Status s = stub->Register(ctx.get(), reg, &me); !s.ok()) {
      return fail("register", s);
    }
  }
  UnitRunner runner;  // units of both jobs: it checks the weights themselves
  std::map<std::pair<std::string, int64_t>, std::unique_ptr<Model>> models;
  std::vector<double> lease_ms, complete_ms;
  int64_t ran = 0, resent = 0, resent_refused = 0, first_refused = 0,
          abandoned = 0;
  std::vector<std::pair<std::string, int64_t>> accepted;
  while (!stop->load()) {
    v1::LeaseUnitRequest lreq;
    lreq.set_worker_id(me.worker_id());
    // Units per response: 1..4, varying across threads.
    lreq.set_max_units(1 + index % 4);
    lreq.set_wait_ms(0);
    v1::LeaseUnitResponse lease;
    const auto t0 = steady_clock::now();
    auto ctx = rpc::MakeContext("", absl::Seconds(15));
    grpc::Status s = stub->LeaseUnit(ctx.get(), lreq, &lease);
    lease_ms.push_back(
        std::chrono::duration<double, std::milli>(steady_clock::now() - t0)
            .count());
    if (s.ok() && !lease.has_unit()) {
      lreq.set_wait_ms(300);
      auto wait_ctx = rpc::MakeContext("", absl::Seconds(15));
      s = stub->LeaseUnit(wait_ctx.get(), lreq, &lease);
    }
    if (!s.ok()) {
      fail("lease", s);
      break;
    }
    if (!lease.has_unit()) continue;
    std::vector<std::pair<WorkUnit, int64_t>> units;
    units.emplace_back(lease.unit(), lease.lease_id());
    for (const v1::LeasedUnit& m : lease.more())
      units.emplace_back(m.unit(), m.lease_id());
    for (const auto& [unit, lease_id] : units) {
      if (!unit.has_eval()) {
        fail("lease", grpc::Status(grpc::StatusCode::INTERNAL,
                                   "an evaluator got a training unit"));
        continue;
      }
      if (to_abandon->fetch_sub(1) > 0) {
        ++abandoned;
        continue;
      }
      const auto key =
          std::make_pair(unit.job_id(), unit.eval().model_version());
      if (models.find(key) == models.end()) {
        v1::GetModelRequest greq;
        greq.set_job_id(key.first);
        greq.set_version(key.second);
        v1::GetModelResponse model;
        auto mctx = rpc::MakeContext("", absl::Seconds(30));
        if (grpc::Status g = stub->GetModel(mctx.get(), greq, &model);
            !g.ok()) {
          // The job moved on (a re-issued stale unit): let the lease lapse.
          continue;
        }
        models[key] =
            std::make_unique<Model>(std::move(*model.mutable_model()));
      }
      auto result = runner.RunEval(unit.eval(), *models[key]);
      if (!result.ok()) {
        fail("run", grpc::Status(grpc::StatusCode::INTERNAL,
                                 result.status().ToString()));
        continue;
      }
      v1::CompleteUnitRequest creq;
      creq.set_worker_id(me.worker_id());
      creq.set_lease_id(lease_id);
      creq.mutable_result()->set_job_id(unit.job_id());
      creq.mutable_result()->set_unit_id(unit.unit_id());
      *creq.mutable_result()->mutable_eval() = std::move(*result);
      const int sends = ++ran % kResendEvery == 0 ? 2 : 1;
      for (int k = 0; k < sends; ++k) {
        v1::CompleteUnitResponse cresp;
        const auto c0 = steady_clock::now();
        auto cctx = rpc::MakeContext("", absl::Seconds(60));
        grpc::Status c = stub->CompleteUnit(cctx.get(), creq, &cresp);
        complete_ms.push_back(
            std::chrono::duration<double, std::milli>(steady_clock::now() - c0)
                .count());
        if (!c.ok()) {
          fail("complete", c);
          break;
        }
        if (k == 0) {
          if (cresp.accepted())
            accepted.emplace_back(unit.job_id(), unit.unit_id());
          else
            ++first_refused;
        } else {
          ++resent;
          if (!cresp.accepted()) ++resent_refused;
        }
      }
    }
    // Pick up the next units at once if there are any.
  }
  std::lock_guard<std::mutex> lock(tally->mu);
  for (const auto& k : accepted) ++tally->accepted[k];
  tally->resent += resent;
  tally->resent_refused += resent_refused;
  tally->first_refused += first_refused;
  tally->abandoned += abandoned;
  tally->lease_ms.insert(tally->lease_ms.end(), lease_ms.begin(),
                         lease_ms.end());
  tally->complete_ms.insert(tally->complete_ms.end(), complete_ms.begin(),
                            complete_ms.end());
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

  Tally tally;
  std::atomic<bool> stop{false};
  std::atomic<int> to_abandon{kAbandoned};
  std::vector<std::thread> evaluators;
  // Stops and joins the evaluators however the test leaves this scope.
  struct Joiner {
    std::atomic<bool>* stop;
    std::vector<std::thread>* threads;
    ~Joiner() {
      *stop = true;
      for (std::thread& t : *threads)
        if (t.joinable()) t.join();
    }
  } joiner{&stop, &evaluators};
  for (int i = 0; i < kEvaluators; ++i)
    evaluators.emplace_back(Evaluator, addr, i, &stop, &to_abandon, &tally);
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
      std::this_thread::sleep_for(milliseconds(50));
    }
  }
  const double cpu = ProcessCpuSeconds(server) - cpu0;
  stop = true;
  for (std::thread& t : evaluators) t.join();
  for (const std::string& e : tally.errors) ADD_FAILURE() << e;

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
