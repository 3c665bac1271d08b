// Evaluation throughput through scoe-server against the in-process engine.
// Baseline: UnitRunner::RunEval on one thread over the units of a test-set
// snapshot. Distributed: the same snapshot as a job on a real scoe-server with
// 1 and 2 scoe-worker evaluator processes on loopback, timed by the job's own
// snapshot clock (Coordinator TimeBreakdown.snapshot_seconds), without and
// with pipelined leases. Prints episodes/s (medians of --repeats runs), the
// ratio to the baseline, and two evaluators against one; for each
// distributed row also the CPU time the server and the evaluators spent
// during the snapshot (from /proc/PID/stat, sampled when the job is first
// seen in its snapshot phase and when it leaves it) and the cores that adds
// up to, so that a ratio short of its target shows where the CPU went.
//
// Usage: server_bench [--scenarios N] [--unit-size U] [--repeats R]
//                     [--evaluator-flags "FLAGS"]
// --evaluator-flags: extra scoe-worker flags for the evaluators of the
// pipelined rows (e.g. "--depth 2 --lease-scenarios 2000"), to try settings.
// (binaries from $SCOE_BIN_DIR, default: the build directory of this program).
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "bench/fleet.h"
#include "common/evolution/coordinator.h"
#include "common/evolution/job_spec.h"
#include "common/runner/unit_runner.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/testing/process_cpu.h"
#include "tests/testing/temp_dir.h"

namespace {

using scoe::bench::Median;

// One distributed snapshot: its rate and the CPU seconds the server and all
// evaluators spent while it ran.
struct Snapshot {
  double rate = 0;
  double seconds = 0;
  double server_cpu = 0;
  double evaluator_cpu = 0;
};

scoe::JobSpec Spec(int scenarios, int unit_size) {
  auto s = scoe::JobPreset("quick");
  scoe::JobSpec spec = *s;
  spec.mutable_eval()->set_test_count(scenarios);
  spec.set_eval_unit_size(unit_size);
  spec.set_seed(1);
  return spec;
}

// The first snapshot's units of a job and the model they evaluate.
struct Work {
  std::vector<scoe::WorkUnit> units;
  scoe::Model model;
};

Work MakeWork(const scoe::JobSpec& spec) {
  auto c = scoe::Coordinator::Create(spec);
  if (!c.ok()) {
    std::fprintf(stderr, "%s\n", c.status().ToString().c_str());
    std::exit(2);
  }
  return Work{(*c)->TakeUnits(), (*c)->model()};
}

// Runs every unit of `work` on one fresh runner; returns the episodes and
// the wall-clock interval, in seconds since the epoch. `warm`: one unit
// first, untimed (buffers touched, network built); a fresh runner is what a
// worker has on a job's first units.
struct Timed {
  double episodes = 0, start = 0, end = 0;
};
Timed RunUnits(const Work& work, bool warm) {
  scoe::UnitRunner runner;
  if (warm) (void)runner.RunEval(work.units[0].eval(), work.model);
  Timed t;
  t.start = absl::ToUnixMicros(absl::Now()) * 1e-6;
  for (const auto& u : work.units) {
    auto r = runner.RunEval(u.eval(), work.model);
    t.episodes += r->outcomes_size();
  }
  t.end = absl::ToUnixMicros(absl::Now()) * 1e-6;
  return t;
}

// Episodes/s of the in-process engine over the snapshot's units.
double InProcess(const Work& work, bool warm) {
  const Timed t = RunUnits(work, warm);
  return t.episodes / (t.end - t.start);
}

// `copies` processes, each running every unit on its own fresh runner, all
// started at once: their total episodes over the time from the first start
// to the last end. What the machine's cores give to independent evaluation
// processes with no server at all, the ceiling of N evaluators over one.
double InProcessCopies(const Work& work, int copies) {
  int go[2], back[2];
  if (pipe(go) != 0 || pipe(back) != 0) {
    std::perror("pipe");
    std::exit(2);
  }
  std::vector<pid_t> kids;
  for (int k = 0; k < copies; ++k) {
    const pid_t pid = fork();
    if (pid == 0) {
      char c;
      if (read(go[0], &c, 1) != 1) _exit(1);
      const Timed t = RunUnits(work, false);
      _exit(write(back[1], &t, sizeof(t)) == sizeof(t) ? 0 : 1);
    }
    kids.push_back(pid);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // all forked
  const std::string start(copies, 'g');
  if (write(go[1], start.data(), copies) != copies) std::exit(2);
  double episodes = 0, first = 1e300, last = 0;
  for (int k = 0; k < copies; ++k) {
    Timed t;
    if (read(back[0], &t, sizeof(t)) != sizeof(t)) {
      std::fprintf(stderr, "a copy of the in-process run failed\n");
      std::exit(2);
    }
    episodes += t.episodes;
    first = std::min(first, t.start);
    last = std::max(last, t.end);
  }
  for (pid_t p : kids) waitpid(p, nullptr, 0);
  for (int fd : {go[0], go[1], back[0], back[1]}) close(fd);
  return episodes / (last - first);
}

// A snapshot through the server with `evaluators` workers.
Snapshot Distributed(const scoe::JobSpec& spec, int evaluators,
                     const std::string& dir,
                     const std::vector<std::string>& worker_flags) {
  const scoe::bench::ServerProcess server = scoe::bench::StartServer(dir);
  if (server.addr.empty()) {
    scoe::bench::StopAll({server.pid});
    scoe::bench::Die("server_bench", "the server did not start");
  }
  std::vector<pid_t> pids = {server.pid};
  const std::string& addr = server.addr;
  for (int i = 0; i < evaluators; ++i) {
    pids.push_back(scoe::bench::StartWorker(
        addr, "evaluator", absl::StrCat(dir, "/evaluator-", i, ".log"),
        worker_flags));
  }
  scoe::rpc::ClientOptions o;
  o.server = addr;
  auto stub = scoe::v1::JobService::NewStub(*scoe::rpc::MakeChannel(o));
  // Let the workers register and start long-polling.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  scoe::v1::SubmitRequest req;
  *req.mutable_spec() = spec;
  scoe::v1::SubmitResponse sub;
  auto ctx = scoe::rpc::MakeContext("", absl::Seconds(120));
  grpc::Status s = stub->Submit(ctx.get(), req, &sub);
  Snapshot out;
  // CPU seconds of every process when the snapshot phase was first seen.
  std::vector<double> cpu_start;
  if (!s.ok()) {
    std::fprintf(stderr, "submit: %s\n", s.error_message().c_str());
  } else {
    // No learner: the job stops after the first snapshot.
    for (int i = 0; i < 30000; ++i) {
      scoe::v1::GetJobRequest g;
      g.set_job_id(sub.job_id());
      scoe::v1::JobStatus st;
      auto c2 = scoe::rpc::MakeContext("", absl::Seconds(5));
      stub->Get(c2.get(), g, &st);
      if (st.phase() == "snapshot" && cpu_start.empty()) {
        for (pid_t p : pids) cpu_start.push_back(scoe::ProcessCpuSeconds(p));
      }
      if (st.phase() != "snapshot" && !cpu_start.empty()) {
        out.seconds = st.time().snapshot_seconds();
        out.rate = st.time().evaluations() / out.seconds;
        out.server_cpu = scoe::ProcessCpuSeconds(pids[0]) - cpu_start[0];
        for (size_t p = 1; p < pids.size(); ++p) {
          out.evaluator_cpu += scoe::ProcessCpuSeconds(pids[p]) - cpu_start[p];
        }
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  scoe::bench::StopAll(pids);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int scenarios = 4000, unit_size = 500, repeats = 3;
  std::vector<std::string> extra;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    const int v = std::atoi(argv[i + 1]);
    if (a == "--scenarios")
      scenarios = v;
    else if (a == "--unit-size")
      unit_size = v;
    else if (a == "--repeats")
      repeats = v;
    else if (a == "--evaluator-flags")
      extra = absl::StrSplit(argv[i + 1], ' ', absl::SkipEmpty());
  }
  const scoe::JobSpec spec = Spec(scenarios, unit_size);
  const scoe::TempDir tmp("scoe-bench-");
  if (!tmp.ok()) {
    std::fprintf(stderr, "%s\n", tmp.error().c_str());
    return 1;
  }
  const std::string& dir = tmp.path();
  // The median of `repeats` runs (the machine may be shared: medians are
  // steadier than single runs).
  auto median = [&](auto fn) {
    std::vector<double> v;
    for (int r = 0; r < repeats; ++r) v.push_back(fn());
    return Median(v);
  };
  const Work work = MakeWork(spec);
  const double warm = median([&]() { return InProcess(work, true); });
  const double local = median([&]() { return InProcess(work, false); });
  const double two = median([&]() { return InProcessCopies(work, 2); });
  std::printf("scenarios %d, unit size %d, median of %d%s%s\n", scenarios,
              unit_size, repeats, extra.empty() ? "" : "; evaluator flags ",
              absl::StrJoin(extra, " ").c_str());
  std::printf("%-44s %10.0f episodes/s  %.2fx\n",
              "in-process RunEval, warm runner", warm, warm / local);
  std::printf("%-44s %10.0f episodes/s  1.00x\n",
              "in-process RunEval, fresh runner", local);
  std::printf("%-44s %10.0f episodes/s  %.2fx\n",
              "2 in-process copies at once (no server)", two, two / local);
  struct Row {
    const char* name;
    int evaluators;
    std::vector<std::string> flags;
  };
  const Row rows[] = {
      {"server + 1 evaluator, depth 0 (no pipeline)", 1, {"--depth", "0"}},
      {"server + 1 evaluator (pipelined)", 1, extra},
      {"server + 2 evaluators (pipelined)", 2, extra},
  };
  double rate[3];
  for (int i = 0; i < 3; ++i) {
    std::vector<Snapshot> runs;
    for (int r = 0; r < repeats; ++r) {
      std::filesystem::remove_all(dir + "/data");
      runs.push_back(Distributed(spec, rows[i].evaluators, dir, rows[i].flags));
    }
    const Snapshot m = Median(runs, [](const Snapshot& a, const Snapshot& b) {
      return a.rate < b.rate;
    });
    rate[i] = m.rate;
    std::printf("%-44s %10.0f episodes/s  %.2fx\n", rows[i].name, rate[i],
                rate[i] / local);
    // The CPU of the median run: per 1,000 episodes, and in cores (CPU
    // seconds over the snapshot's wall seconds).
    const double k = m.rate * m.seconds / 1000.0;
    std::printf(
        "    cpu per 1000 episodes: server %.1f ms, evaluators %.1f ms;"
        " cores busy: server %.2f, evaluators %.2f\n",
        1000 * m.server_cpu / k, 1000 * m.evaluator_cpu / k,
        m.server_cpu / m.seconds, m.evaluator_cpu / m.seconds);
  }
  std::printf("%-44s %21.2fx\n", "2 evaluators / 1 evaluator",
              rate[2] / rate[1]);
  std::printf("%-44s %21.2fx\n", "2 in-process copies / 1 (the ceiling)",
              two / local);
  return 0;
}
