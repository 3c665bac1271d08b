// Capacity of scoe-server against a simulated fleet: a real scoe-server, a
// real scoe-worker learner, and N simulated evaluators (threads of this
// process, each with its own channel and TCP connection:
// tests/testing/sim_fleet.h) that answer every
// evaluation unit at once from a recording of the same job, so the server is
// the only thing that does evaluation work at its own speed. Every job must
// still end byte-identical to `scoe run` (curve scores, hardest.csv,
// model.pb): the bench checks that and exits 1 on a mismatch.
//
// The recording is taken once, in this process, by driving the job's
// Coordinator with a UnitRunner (what `scoe run --threads 1` does): every
// evaluation unit's bytes -> its EvalResult. Jobs of one spec and seed issue
// the same units, so one recording serves any number of jobs at once.
//
// For each cell (evaluators, jobs, server CPUs) the jobs are submitted
// first (Submit's work per job stays out of the figures), then the learner
// and the evaluators start; it reports, medians of --repeats runs, from
// their start to the last job's end:
//   - server CPU (utime + stime of the server process, /proc/PID/stat) per
//     1,000 evaluated episodes and per evaluation unit, over the whole run
//     and over its busy slots (20 ms sampling slots in which at least one
//     evaluation result was accepted; the rest is the learner's units and
//     idle long polls);
//   - evaluation units/s and episodes/s absorbed during the busy slots;
//   - LeaseUnit round trip p50/p99 (calls with wait_ms 0 that returned a
//     unit; an empty one is followed by a 1 s long poll, not timed) and
//     CompleteUnit round trip p50/p99, as the evaluators saw them;
//   - the server's peak resident memory (VmHWM).
//
// Usage: capacity_bench [--quick | --matrix] [--evaluators N,N..]
//                       [--jobs N,N..] [--unit-size U] [--test-count T]
//                       [--server-cpus C,C..] [--repeats R]
// --quick: 16 evaluators, 2 jobs, units of 100, 1 repeat (the ctest).
// --matrix: 16, 64 and 256 evaluators x 1, 8 and 32 jobs.
// --connect-first: every evaluator registers before any leases (a fleet
// already connected when the work comes; without it the evaluators
// connect, register and lease all at once, with the first units).
//                       [--mu M] [--generations G]
// Defaults: 64 evaluators, 8 jobs, units of 500, 1,000 test scenarios, a
// population of 500 for 10 generations, the
// server on CPUs 0..C-1 for each C of --server-cpus (default: not pinned),
// 3 repeats. Binaries from $SCOE_BIN_DIR (default: this build's).
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "bench/fleet.h"
#include "common/base/text_proto.h"
#include "common/evolution/coordinator.h"
#include "common/evolution/job_spec.h"
#include "common/runner/results_dir.h"
#include "common/runner/unit_runner.h"
#include "proto/scoe_service.grpc.pb.h"
#include "rpc/transport.h"
#include "tests/testing/process_cpu.h"
#include "tests/testing/sim_fleet.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using bench::Median;
using bench::Percentile;
using Clock = std::chrono::steady_clock;

[[noreturn]] void Die(const std::string& what) {
  bench::Die("capacity_bench", what);
}

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The job every cell runs J copies of: the shape of a `paper` job's
// evaluation stream (a population of `mu` re-evaluated after each round, a
// unit or more of new children per generation, a phase boundary and a
// checkpoint after each, a 1,000-scenario test set) on the `quick` learner,
// cut to two 10-episode training rounds (curriculum.population_share) so
// that evaluation, not the learner, dominates.
JobSpec Spec(int unit_size, int test_count, int mu, int generations) {
  JobSpec spec = *JobPreset("quick");
  spec.set_seed(1);
  spec.set_episodes(20);
  spec.mutable_ga()->set_mu(mu);
  spec.mutable_ga()->set_generations(generations);
  spec.mutable_ga()->set_tournament(std::max(2, mu / 2));
  spec.mutable_curriculum()->set_population_share(10.0 / mu);
  spec.mutable_eval()->set_test_count(test_count);
  spec.mutable_eval()->set_snapshot_every(20);
  spec.mutable_eval()->set_hardest_count(5);
  spec.set_eval_unit_size(unit_size);
  return spec;
}

// Every evaluation unit of the job (its bytes) and its result.
struct Recording {
  absl::flat_hash_map<std::string, EvalResult> results;
  absl::flat_hash_map<int64_t, TrainResult> train;  // by unit id
  int64_t eval_units = 0, episodes = 0, train_units = 0;
};

Recording Record(const JobSpec& spec) {
  auto made = Coordinator::Create(spec);
  if (!made.ok()) Die(made.status().ToString());
  Coordinator& c = **made;
  UnitRunner runner;
  Recording rec;
  while (!c.done()) {
    std::vector<WorkUnit> units = c.TakeUnits();
    if (units.empty()) Die("recording: the coordinator has no work");
    for (const WorkUnit& u : units) {
      UnitResult r;
      r.set_unit_id(u.unit_id());
      if (u.has_train()) {
        auto t = runner.RunTrain(u.train());
        if (!t.ok()) Die(t.status().ToString());
        rec.train[u.unit_id()] = *t;
        *r.mutable_train() = std::move(*t);
        ++rec.train_units;
      } else {
        auto e = runner.RunEval(u.eval(), c.model());
        if (!e.ok()) Die(e.status().ToString());
        rec.results[u.eval().SerializeAsString()] = *e;
        *r.mutable_eval() = std::move(*e);
        ++rec.eval_units;
        rec.episodes += r.eval().outcomes_size();
      }
      if (auto s = c.Complete(r); !s.ok()) Die(s.ToString());
    }
  }
  return rec;
}

// The baseline: the CPU seconds this process spends driving `jobs` fresh
// Coordinators of `spec` from the recording, one after the other, and
// writing each one's results directory under `dir` (what the server does
// for a job apart from the protocol and its durability: checking and
// consuming every result, the phase boundaries with their breeding, the
// job's end; the first job's end builds the layout's scenario index, as the
// server's does). Creating the coordinators (Submit's work) is not counted.
double CoordinatorAloneSeconds(const JobSpec& spec, const Recording& rec,
                               int jobs, const std::string& dir) {
  double cpu = 0;
  for (int j = 0; j < jobs; ++j) {
    auto made = Coordinator::Create(spec);
    if (!made.ok()) Die(made.status().ToString());
    Coordinator& c = **made;
    const double t0 = ProcessCpuSeconds(getpid());
    while (!c.done()) {
      std::vector<SharedUnit> units = c.TakeSharedUnits();
      if (units.empty()) Die("baseline: the coordinator has no work");
      for (const SharedUnit& u : units) {
        UnitResult r;
        r.set_unit_id(u.unit.unit_id());
        if (u.unit.has_train()) {
          auto it = rec.train.find(u.unit.unit_id());
          if (it == rec.train.end()) Die("baseline: a training unit is new");
          *r.mutable_train() = it->second;
        } else {
          auto it = rec.results.find(u.unit.eval().SerializeAsString());
          if (it == rec.results.end()) Die("baseline: a unit is new");
          *r.mutable_eval() = it->second;
        }
        if (auto s = c.Complete(std::move(r)); !s.ok()) Die(s.ToString());
      }
    }
    if (auto s = WriteResults(c, absl::StrCat(dir, "/job-", j)); !s.ok())
      Die(s.ToString());
    cpu += ProcessCpuSeconds(getpid()) - t0;
  }
  return cpu;
}

// A simulated evaluator's answers: each unit's result from the recording
// (its models are fetched, as a real evaluator's, and dropped).
class FromRecording final : public testing::Answerer {
 public:
  explicit FromRecording(const Recording& rec) : rec_(rec) {}
  void AddModel(const std::string&, int64_t, Model) override {}
  absl::StatusOr<EvalResult> Answer(const WorkUnit& unit) override {
    auto it = rec_.results.find(unit.eval().SerializeAsString());
    if (it == rec_.results.end()) {
      return absl::NotFoundError(absl::StrCat("job ", unit.job_id(), " unit ",
                                              unit.unit_id(),
                                              " is not in the recording"));
    }
    return it->second;
  }

 private:
  const Recording& rec_;
};

// The number in field `name` ("VmHWM:", "Threads:") of /proc/PID/status (0
// if unreadable).
double StatusField(pid_t pid, absl::string_view name) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(in, line)) {
    if (!absl::StartsWith(line, name)) continue;
    std::vector<std::string> f =
        absl::StrSplit(line, absl::ByAnyChar(" \t"), absl::SkipWhitespace());
    double v = 0;
    if (f.size() >= 2 && absl::SimpleAtod(f[1], &v)) return v;
  }
  return 0;
}

// VmHWM of the process, in MiB.
double PeakRssMiB(pid_t pid) { return StatusField(pid, "VmHWM:") / 1024; }

// curve.csv without the wall-clock column (train_seconds).
std::string CurveScores(const std::string& csv) {
  std::string out;
  for (absl::string_view line : absl::StrSplit(csv, '\n')) {
    std::vector<std::string> f = absl::StrSplit(line, ',');
    if (f.size() < 2) continue;
    f.erase(f.begin() + 1);
    absl::StrAppend(&out, absl::StrJoin(f, ","), "\n");
  }
  return out;
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The reference result files `scoe run` wrote.
struct Reference {
  std::string curve, hardest, model;
};

// Empty if the job's results are the reference's, else what differs.
std::string Compare(const v1::FetchResultsResponse& got, const Reference& ref) {
  std::map<std::string, std::string> files;
  for (const v1::ResultFile& f : got.files()) files[f.name()] = f.content();
  std::string diff;
  if (CurveScores(files["curve.csv"]) != ref.curve) diff += " curve.csv";
  if (files["hardest.csv"] != ref.hardest) diff += " hardest.csv";
  if (files["model.pb"] != ref.model) diff += " model.pb";
  return diff;
}

struct Measured {
  int evaluators = 0, jobs = 0, cpus = 0;
  double wall = 0, cpu = 0, busy_cpu = 0, busy_seconds = 0, rss_mib = 0;
  int threads = 0;  // the server's most threads at once (sampled)
  int64_t units = 0, episodes = 0;
  int64_t calls =
      0;  // the evaluators' calls: leases, long polls, models, completions
  double coordinator_cpu = 0;  // the baseline, CoordinatorAloneSeconds
  double lease_p50 = 0, lease_p99 = 0, complete_p50 = 0, complete_p99 = 0;

  double MsPer1000() const {
    return 1e6 * cpu / std::max<int64_t>(episodes, 1);
  }
  double BusyMsPer1000() const {
    return 1e6 * busy_cpu / std::max<int64_t>(episodes, 1);
  }
  // Server CPU outside the busy slots (training units, idle long polls), per
  // job.
  double OtherMsPerJob() const { return 1e3 * (cpu - busy_cpu) / jobs; }
  double UsPerUnit() const { return 1e6 * cpu / std::max<int64_t>(units, 1); }
  double CoordinatorUsPerUnit() const {
    return 1e6 * coordinator_cpu / std::max<int64_t>(units, 1);
  }
  double CallsPerUnit() const {
    return static_cast<double>(calls) / std::max<int64_t>(units, 1);
  }
  double UnitsPerSecond() const { return units / std::max(busy_seconds, 1e-9); }
  double EpisodesPerSecond() const {
    return episodes / std::max(busy_seconds, 1e-9);
  }
};

// One run: server, learner, `evaluators` simulated evaluators, `jobs` jobs
// submitted at once, to the end; then every job's results against `ref`.
Measured RunCell(const JobSpec& spec, const Recording& rec,
                 const Reference& ref, int evaluators, int jobs, int cpus,
                 bool connect_first, const std::string& dir) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const bench::ServerProcess server = bench::StartServer(dir, {}, cpus);
  if (server.addr.empty()) {
    bench::StopAll({server.pid});
    Die(absl::StrCat("the server did not start (see ", dir, "/server.log)"));
  }
  rpc::ClientOptions o;
  o.server = server.addr;
  auto stub = v1::JobService::NewStub(*rpc::MakeChannel(o));
  // Every job submitted before any worker exists: Submit's own work
  // (resolving the spec, solving the test set's optima, the first
  // checkpoint) is a cost per job, not per episode, and stays out of the
  // measurement.
  std::vector<std::string> ids;
  for (int j = 0; j < jobs; ++j) {
    v1::SubmitRequest req;
    *req.mutable_spec() = spec;
    v1::SubmitResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(120));
    ctx->set_wait_for_ready(true);
    grpc::Status s = stub->Submit(ctx.get(), req, &resp);
    if (!s.ok()) Die(absl::StrCat("submit: ", s.error_message()));
    ids.push_back(resp.job_id());
  }

  // The sampler: the server's CPU and the accepted evaluation units, every
  // 20 ms, from just before the workers start to the last job's end.
  struct Sample {
    double t, cpu;
    int64_t units;
    int threads;
  };
  std::vector<Sample> samples;
  std::atomic<bool> sampling{true};
  const auto t0 = Clock::now();
  samples.push_back({0, ProcessCpuSeconds(server.pid), 0,
                     static_cast<int>(StatusField(server.pid, "Threads:"))});
  // The evaluators lease as scoe-worker does (up to 16 units, about 1,000
  // scenarios per response) and answer from the recording.
  testing::SimFleetOptions fleet_options;
  fleet_options.address = server.addr;
  fleet_options.evaluators = evaluators;
  fleet_options.max_scenarios = 1000;
  fleet_options.connect_first = connect_first;
  fleet_options.answerer = [&rec](int) {
    return std::make_unique<FromRecording>(rec);
  };
  std::atomic<const testing::SimFleet*> started{nullptr};
  std::thread sampler([&]() {
    while (sampling.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      const testing::SimFleet* f = started.load();
      samples.push_back(
          {Since(t0), ProcessCpuSeconds(server.pid), f ? f->units() : 0,
           static_cast<int>(StatusField(server.pid, "Threads:"))});
    }
  });
  const pid_t learner =
      bench::StartWorker(server.addr, "learner", dir + "/learner.log");
  testing::SimFleet fleet(fleet_options);
  started = &fleet;
  std::string failure;
  for (const std::string& id : ids) {
    const auto deadline = Clock::now() + std::chrono::seconds(900);
    v1::JobStatus st;
    while (Clock::now() < deadline && !fleet.failed()) {
      v1::GetJobRequest g;
      g.set_job_id(id);
      auto ctx = rpc::MakeContext("", absl::Seconds(5));
      if (stub->Get(ctx.get(), g, &st).ok() &&
          st.state() != v1::JOB_STATE_RUNNING)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (st.state() != v1::JOB_STATE_SUCCEEDED) {
      failure = absl::StrCat("job ", id, " did not succeed (state ", st.state(),
                             "): ", st.error());
      break;
    }
  }
  sampling = false;
  sampler.join();
  Measured cell;
  cell.evaluators = evaluators;
  cell.jobs = jobs;
  cell.cpus = cpus;
  cell.wall = samples.back().t - samples.front().t;
  cell.cpu = samples.back().cpu - samples.front().cpu;
  for (const Sample& x : samples)
    cell.threads = std::max(cell.threads, x.threads);
  for (size_t i = 1; i < samples.size(); ++i) {
    if (samples[i].units == samples[i - 1].units) continue;
    cell.busy_seconds += samples[i].t - samples[i - 1].t;
    cell.busy_cpu += samples[i].cpu - samples[i - 1].cpu;
  }
  cell.rss_mib = PeakRssMiB(server.pid);
  const testing::SimTally tally = fleet.Finish();
  cell.units = fleet.units();
  cell.episodes = fleet.episodes();
  cell.lease_p50 = Percentile(tally.lease_ms, 0.5);
  cell.lease_p99 = Percentile(tally.lease_ms, 0.99);
  cell.complete_p50 = Percentile(tally.complete_ms, 0.5);
  cell.complete_p99 = Percentile(tally.complete_ms, 0.99);
  cell.calls = tally.quick_leases + tally.long_polls + tally.model_fetches +
               static_cast<int64_t>(tally.complete_ms.size());
  for (const std::string& e : tally.errors)
    std::fprintf(stderr, "capacity_bench: %s\n", e.c_str());
  if (failure.empty() && !tally.errors.empty()) failure = tally.errors[0];
  if (failure.empty() && cell.units != jobs * rec.eval_units) {
    failure = absl::StrCat(cell.units, " evaluation units accepted, ",
                           jobs * rec.eval_units, " expected");
  }
  for (size_t j = 0; j < ids.size() && failure.empty(); ++j) {
    v1::FetchResultsRequest req;
    req.set_job_id(ids[j]);
    v1::FetchResultsResponse resp;
    auto ctx = rpc::MakeContext("", absl::Seconds(60));
    grpc::Status s = stub->FetchResults(ctx.get(), req, &resp);
    if (!s.ok()) {
      failure = absl::StrCat("fetch ", ids[j], ": ", s.error_message());
    } else if (std::string diff = Compare(resp, ref); !diff.empty()) {
      failure =
          absl::StrCat("job ", ids[j], " differs from `scoe run` in", diff);
    }
  }
  bench::StopAll({learner, server.pid});
  if (failure.empty()) {
    cell.coordinator_cpu =
        CoordinatorAloneSeconds(spec, rec, jobs, dir + "/baseline");
  }
  if (!failure.empty()) {
    std::printf("MISMATCH: %s (logs in %s)\n", failure.c_str(), dir.c_str());
    std::fflush(stdout);
    std::_Exit(1);  // keep the directory for the logs
  }
  return cell;
}

std::vector<int> IntList(const std::string& flag, const std::string& text) {
  std::vector<int> out;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    int v = 0;
    if (!absl::SimpleAtoi(part, &v) || v < 0 || v > 4096) {
      Die(absl::StrCat(flag, " ", text,
                       ": expected a comma-separated list of integers "
                       "0..4096"));
    }
    out.push_back(v);
  }
  return out;
}

int IntFlag(const std::string& flag, const std::string& text, int lo, int hi) {
  int v = 0;
  if (!absl::SimpleAtoi(text, &v) || v < lo || v > hi)
    Die(absl::StrCat(flag, " ", text, ": expected an integer ", lo, "..", hi));
  return v;
}

int Main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::vector<int> evaluators = {64}, jobs = {8}, cpus = {0};
  int unit_size = 500, test_count = 1000, mu = 500, generations = 10,
      repeats = 3;
  bool connect_first = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") {
      evaluators = {16};
      jobs = {2};
      unit_size = 100;
      test_count = 200;
      mu = 50;
      generations = 2;
      repeats = 1;
      continue;
    }
    if (a == "--connect-first") {
      connect_first = true;
      continue;
    }
    if (a == "--matrix") {
      evaluators = {16, 64, 256};
      jobs = {1, 8, 32};
      continue;
    }
    if (i + 1 >= argc) Die(absl::StrCat(a, " needs a value"));
    const std::string v = argv[++i];
    if (a == "--evaluators") {
      evaluators = IntList(a, v);
    } else if (a == "--jobs") {
      jobs = IntList(a, v);
    } else if (a == "--server-cpus") {
      cpus = IntList(a, v);
    } else if (a == "--unit-size") {
      unit_size = IntFlag(a, v, 1, 100000);
    } else if (a == "--mu") {
      mu = IntFlag(a, v, 10, 100000);
    } else if (a == "--generations") {
      generations = IntFlag(a, v, 1, 10000);
    } else if (a == "--test-count") {
      test_count = IntFlag(a, v, 1, 200000);
    } else if (a == "--repeats") {
      repeats = IntFlag(a, v, 1, 100);
    } else {
      Die(absl::StrCat("unknown flag ", a,
                       " (--quick, --matrix, --connect-first, --evaluators, "
                       "--jobs, "
                       "--server-cpus, --unit-size, --test-count, --mu, "
                       "--generations, --repeats)"));
    }
  }
  for (int e : evaluators)
    if (e < 1) Die("--evaluators: every count must be at least 1");
  for (int j : jobs)
    if (j < 1) Die("--jobs: every count must be at least 1");
  const int ncpu = static_cast<int>(std::thread::hardware_concurrency());
  for (int c : cpus) {
    if (c > ncpu)
      Die(absl::StrCat("--server-cpus ", c, ": this machine has ", ncpu));
  }
  const JobSpec spec = Spec(unit_size, test_count, mu, generations);
  const TempDir tmp("scoe-capacity-bench-");
  if (!tmp.ok()) Die(tmp.error());

  // The reference: `scoe run` of the same spec.
  const std::string spec_path = tmp.path() + "/spec.textproto";
  std::ofstream(spec_path) << ToTextProto(spec);
  const std::string ref_dir = tmp.path() + "/reference";
  const pid_t run =
      testing::Spawn({bench::Bin("client/scoe"), "run", "--config", spec_path,
                      "--threads", "1", "--out", ref_dir},
                     tmp.path() + "/reference.log");
  int status = 0;
  waitpid(run, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    Die(absl::StrCat("scoe run failed: ",
                     Slurp(tmp.path() + "/reference.log")));
  const Reference ref{CurveScores(Slurp(ref_dir + "/curve.csv")),
                      Slurp(ref_dir + "/hardest.csv"),
                      Slurp(ref_dir + "/model.pb")};
  const auto r0 = Clock::now();
  const Recording rec = Record(spec);
  std::printf(
      "job: `quick` learner, %d episodes, GA mu %d x %d generations, %d test "
      "scenarios, units of %d: %ld evaluation units (%ld episodes) and %ld "
      "training units per job; recorded in %.1f s\n",
      static_cast<int>(spec.episodes()), spec.ga().mu(),
      spec.ga().generations(), test_count, unit_size,
      static_cast<long>(rec.eval_units), static_cast<long>(rec.episodes),
      static_cast<long>(rec.train_units), Since(r0));
  std::printf("load average: %s; %d CPUs; median of %d%s\n",
              bench::LoadAverage().c_str(), ncpu, repeats,
              connect_first ? "; the fleet connects and registers before its "
                              "first lease"
                            : "");
  std::printf(
      "%5s %4s %4s | %9s %9s %8s %8s | %8s %6s %9s | %8s %9s | %13s %13s | "
      "%6s %4s %6s\n",
      "evals", "jobs", "cpus", "ms/1k ep", "busy", "us/unit", "ms/job",
      "coord us", "x coord", "calls/unit", "units/s", "episodes/s",
      "lease p50/99", "compl p50/99", "RSS MB", "thr", "wall s");
  for (int c : cpus) {
    for (int j : jobs) {
      for (int e : evaluators) {
        std::vector<Measured> runs;
        for (int r = 0; r < repeats; ++r) {
          runs.push_back(RunCell(spec, rec, ref, e, j, c, connect_first,
                                 absl::StrCat(tmp.path(), "/run")));
        }
        auto med = [&](auto field) {
          std::vector<double> v;
          for (const Measured& cell : runs) v.push_back(field(cell));
          return Median(v);
        };
        std::printf(
            "%5d %4d %4s | %9.3f %9.3f %8.0f %8.1f | %8.0f %6.2f %9.1f | %8.0f "
            "%9.0f | %6.2f %6.2f %6.2f %6.2f | %6.0f %4.0f %6.1f\n",
            e, j, c == 0 ? "all" : absl::StrCat(c).c_str(),
            med([](const Measured& x) { return x.MsPer1000(); }),
            med([](const Measured& x) { return x.BusyMsPer1000(); }),
            med([](const Measured& x) { return x.UsPerUnit(); }),
            med([](const Measured& x) { return x.OtherMsPerJob(); }),
            med([](const Measured& x) { return x.CoordinatorUsPerUnit(); }),
            med([](const Measured& x) {
              return x.UsPerUnit() / std::max(x.CoordinatorUsPerUnit(), 1e-9);
            }),
            med([](const Measured& x) { return x.CallsPerUnit(); }),
            med([](const Measured& x) { return x.UnitsPerSecond(); }),
            med([](const Measured& x) { return x.EpisodesPerSecond(); }),
            med([](const Measured& x) { return x.lease_p50; }),
            med([](const Measured& x) { return x.lease_p99; }),
            med([](const Measured& x) { return x.complete_p50; }),
            med([](const Measured& x) { return x.complete_p99; }),
            med([](const Measured& x) { return x.rss_mib; }),
            med([](const Measured& x) { return double(x.threads); }),
            med([](const Measured& x) { return x.wall; }));
      }
    }
  }
  std::printf("every job byte-identical to `scoe run`\n");
  return 0;
}

}  // namespace
}  // namespace scoe

int main(int argc, char** argv) { return scoe::Main(argc, argv); }
