// Certify during training (eval.certify_every) through scoe-server against
// `scoe certify`'s in-process engine, on the default layout (229,765
// scenarios). Distributed: a `random` job of the `quick` preset that trains
// --episodes episodes with one scoe-worker learner and certifies its model at
// 0 and at the end as evaluation units on --evaluators scoe-worker evaluator
// processes on loopback; its certification of the trained model is timed by
// the job's own clock (the curve point's whole_space_seconds: from queueing
// the units to the reduced figures). Baseline, measured after it in the same
// run: the same model certified in process on one thread (EvaluateAll, what
// `scoe certify --threads 1` spends on the agent), and on two threads (the
// ceiling of two cores). Prints scenarios/s, the ratios, the CPU the server
// and the evaluators spent during the distributed certification, and the
// load average before each measurement (the machine may be shared).
//
// Usage: certify_bench [--episodes N] [--evaluators E] [--unit-size U]
//                      [--no-ceiling]
// (binaries from $SCOE_BIN_DIR, default: the build directory of this program).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "bench/fleet.h"
#include "common/base/file_io.h"
#include "common/base/text_proto.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/evolution/job_spec.h"
#include "common/learner/dqn.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/testing/process_cpu.h"
#include "tests/testing/temp_dir.h"

namespace {

using scoe::bench::LoadAverage;

[[noreturn]] void Die(const std::string& what) {
  scoe::bench::Die("certify_bench", what);
}

struct Distributed {
  double submit_seconds = 0;  // Submit: the server solves the optima
  double seconds = 0;         // the certification of the trained model
  int failed = -1;
  double server_cpu = 0, evaluator_cpu = 0;
  scoe::Model model;
};

Distributed RunDistributed(const scoe::JobSpec& spec, int evaluators,
                           const std::string& dir) {
  const scoe::bench::ServerProcess server = scoe::bench::StartServer(dir);
  if (server.addr.empty()) {
    scoe::bench::StopAll({server.pid});
    Die("the server did not start (see server.log)");
  }
  std::vector<pid_t> pids = {server.pid};
  const std::string& addr = server.addr;
  pids.push_back(
      scoe::bench::StartWorker(addr, "learner", dir + "/learner.log"));
  for (int i = 0; i < evaluators; ++i) {
    pids.push_back(scoe::bench::StartWorker(
        addr, "evaluator", absl::StrCat(dir, "/evaluator-", i, ".log")));
  }
  scoe::rpc::ClientOptions o;
  o.server = addr;
  auto stub = scoe::v1::JobService::NewStub(*scoe::rpc::MakeChannel(o));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  scoe::v1::SubmitRequest req;
  *req.mutable_spec() = spec;
  scoe::v1::SubmitResponse sub;
  // Creating the job solves the whole space's optima unless cached.
  auto ctx = scoe::rpc::MakeContext("", absl::Seconds(600));
  const auto submitted = std::chrono::steady_clock::now();
  grpc::Status s = stub->Submit(ctx.get(), req, &sub);
  if (!s.ok()) Die(absl::StrCat("submit: ", s.error_message()));
  Distributed out;
  out.submit_seconds = std::chrono::duration<double>(
                           std::chrono::steady_clock::now() - submitted)
                           .count();
  std::vector<double> cpu_start, cpu_end;
  for (;;) {
    scoe::v1::GetJobRequest g;
    g.set_job_id(sub.job_id());
    scoe::v1::JobStatus st;
    auto c2 = scoe::rpc::MakeContext("", absl::Seconds(10));
    if (!stub->Get(c2.get(), g, &st).ok()) Die("get: the server went away");
    const bool certifying_trained =
        st.phase() == "certify" && st.episodes() == spec.episodes();
    if (certifying_trained && cpu_start.empty()) {
      for (pid_t p : pids) cpu_start.push_back(scoe::ProcessCpuSeconds(p));
    }
    if (!certifying_trained && !cpu_start.empty() && cpu_end.empty()) {
      for (pid_t p : pids) cpu_end.push_back(scoe::ProcessCpuSeconds(p));
    }
    if (st.state() == scoe::v1::JOB_STATE_FAILED) {
      Die(absl::StrCat("the job failed: ", st.error()));
    }
    if (st.state() == scoe::v1::JOB_STATE_SUCCEEDED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  scoe::bench::StopAll(pids);
  if (!cpu_end.empty()) {
    out.server_cpu = cpu_end[0] - cpu_start[0];
    for (size_t p = 2; p < pids.size(); ++p)
      out.evaluator_cpu += cpu_end[p] - cpu_start[p];
  }
  const std::string results =
      absl::StrCat(dir, "/data/jobs/", sub.job_id(), "/results");
  auto curve = scoe::ReadFile(results + "/curve.csv");
  if (!curve.ok()) Die(std::string(curve.status().message()));
  std::vector<std::string> lines =
      absl::StrSplit(*curve, '\n', absl::SkipEmpty());
  const std::vector<std::string> last = absl::StrSplit(lines.back(), ',');
  if (last.size() != 14 || !absl::SimpleAtod(last[13], &out.seconds) ||
      !absl::SimpleAtoi(last[9], &out.failed)) {
    Die(absl::StrCat("unexpected curve.csv row: ", lines.back()));
  }
  if (auto st = scoe::ReadBinaryProto(results + "/model.pb", &out.model);
      !st.ok()) {
    Die(std::string(st.message()));
  }
  return out;
}

// Wall and CPU seconds to play every mask in process on `threads` threads,
// and the failures.
struct Local {
  double seconds = 0, cpu = 0;
  int failed = 0;
};

Local InProcess(const scoe::FactoryLayout& layout, const scoe::Model& model,
                const std::vector<uint64_t>& masks, int threads) {
  auto net = scoe::NetworkFromModel(model, layout);
  if (!net.ok()) Die(std::string(net.status().message()));
  Local out;
  const double cpu = scoe::ProcessCpuSeconds(getpid());
  const auto t = std::chrono::steady_clock::now();
  const std::vector<scoe::EpisodeOutcome> o =
      scoe::EvaluateAll(layout, *net, masks, threads, 500, nullptr);
  out.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t)
          .count();
  out.cpu = scoe::ProcessCpuSeconds(getpid()) - cpu;
  for (const auto& e : o) out.failed += !e.success;
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);  // lines as they come
  int episodes = 250, evaluators = 2, unit_size = scoe::kCertifyUnitSize;
  bool ceiling = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--no-ceiling") {
      ceiling = false;
      continue;
    }
    if (i + 1 >= argc) Die(absl::StrCat(a, " needs a value"));
    const int v = std::atoi(argv[++i]);
    if (a == "--episodes" && v >= 1) {
      episodes = v;
    } else if (a == "--evaluators" && v >= 1) {
      evaluators = v;
    } else if (a == "--unit-size" && v >= 1) {
      unit_size = v;
    } else {
      Die(absl::StrCat("unknown flag or bad value: ", a, " ", argv[i]));
    }
  }
  auto preset = scoe::JobPreset("quick");
  scoe::JobSpec spec = *preset;
  spec.set_mode("random");
  spec.set_seed(1);
  spec.set_episodes(episodes);
  spec.mutable_eval()->set_test_count(100);
  spec.mutable_eval()->set_snapshot_every(episodes);
  spec.mutable_eval()->set_certify_every(episodes);
  spec.mutable_eval()->set_certify_unit_size(unit_size);
  const scoe::TempDir tmp("scoe-certify-bench-");
  if (!tmp.ok()) Die(tmp.error());
  // The server's optima cache: here, not the user's.
  setenv("XDG_CACHE_HOME", (tmp.path() + "/cache").c_str(), 1);
  const scoe::FactoryLayout& layout = scoe::DefaultLayout();
  auto masks = scoe::EnumerateWholeSpace(layout);
  if (!masks.ok()) Die(std::string(masks.status().message()));
  const double n = static_cast<double>(masks->size());

  std::printf(
      "certify of a %d-episode `quick` random agent, %zu scenarios, "
      "units of %d\n",
      episodes, masks->size(), unit_size);
  std::printf("load average before the distributed run: %s\n",
              LoadAverage().c_str());
  const Distributed d = RunDistributed(spec, evaluators, tmp.path());
  std::printf("load average before the in-process run:  %s\n",
              LoadAverage().c_str());
  const Local one = InProcess(layout, d.model, *masks, 1);
  const double one_secs = one.seconds;
  const int one_failed = one.failed;
  std::printf("%-46s %9.0f scenarios/s  %6.1fs  1.00x  (failed %d)\n",
              "in-process certify, 1 thread", n / one_secs, one_secs,
              one_failed);
  std::printf("    cpu: %.1fs\n", one.cpu);
  if (ceiling) {
    std::printf("load average before the 2-thread run:     %s\n",
                LoadAverage().c_str());
    const Local two = InProcess(layout, d.model, *masks, 2);
    std::printf("%-46s %9.0f scenarios/s  %6.1fs  %.2fx  (failed %d)\n",
                "in-process certify, 2 threads (the ceiling)", n / two.seconds,
                two.seconds, one_secs / two.seconds, two.failed);
    std::printf("    cpu: %.1fs\n", two.cpu);
  }
  const std::string name =
      absl::StrCat("server + ", evaluators, " evaluators (certify units)");
  std::printf("%-46s %9.0f scenarios/s  %6.1fs  %.2fx  (failed %d)\n",
              name.c_str(), n / d.seconds, d.seconds, one_secs / d.seconds,
              d.failed);
  std::printf(
      "    Submit took %.1fs (the server enumerated the space and "
      "solved its optima, none cached)\n",
      d.submit_seconds);
  std::printf(
      "    cpu during it: server %.1fs, evaluators %.1fs; cores busy: "
      "server %.2f, evaluators %.2f\n",
      d.server_cpu, d.evaluator_cpu, d.server_cpu / d.seconds,
      d.evaluator_cpu / d.seconds);
  if (d.failed != one_failed) {
    std::printf(
        "MISMATCH: the job's certification and the in-process one "
        "disagree\n");
    return 1;
  }
  std::printf("same figures in both (failed %d)\n", d.failed);
  return 0;
}
