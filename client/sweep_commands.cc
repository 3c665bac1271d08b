// `scoe sweep show|run|submit|status|results|list`: sweeps (docs/sweeps.md),
// run in this process or on scoe-server. Both write the same results
// directory: one directory per job named by its label, each what `scoe run
// --out` writes, and sweep.csv.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/synchronization/mutex.h"
#include "absl/time/clock.h"
#include "client/cli_common.h"
#include "client/job_options.h"
#include "client/remote.h"
#include "common/base/text_proto.h"
#include "common/experiment/sweep.h"
#include "common/experiment/sweep_results.h"
#include "common/results/results_files.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "flags/cli_flags.h"
#include "rpc/job_state.h"
#include "rpc/transport.h"

namespace scoe::cli {
namespace {

// --parallel: jobs at once in `scoe sweep run`.
inline constexpr int kMaxParallel = 64;
inline constexpr int kMaxThreads = 1024;

// Reads and expands a sweep file; errors name the file. The file's spec is
// stored in `*spec` if given.
absl::StatusOr<ExpandedSweep> LoadSweep(const std::string& path,
                                        SweepSpec* spec_out = nullptr) {
  auto spec = ReadSweepSpec(path);
  if (!spec.ok()) return spec.status();
  if (spec_out != nullptr) *spec_out = *spec;
  auto sweep = ExpandSweep(*spec);
  if (!sweep.ok()) {
    return absl::Status(sweep.status().code(),
                        absl::StrCat(path, ": ", sweep.status().message()));
  }
  return sweep;
}

// Prints rows as left-aligned columns, two spaces apart.
void PrintTable(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width;
  for (const auto& r : rows) {
    if (width.size() < r.size()) width.resize(r.size(), 0);
    for (size_t c = 0; c < r.size(); ++c)
      width[c] = std::max(width[c], r[c].size());
  }
  for (const auto& r : rows) {
    std::string line;
    for (size_t c = 0; c < r.size(); ++c) {
      if (c + 1 == r.size()) {
        absl::StrAppend(&line, r[c]);
      } else {
        absl::StrAppend(&line, r[c],
                        std::string(width[c] - r[c].size() + 2, ' '));
      }
    }
    std::printf("%s\n", line.c_str());
  }
}

// One row of a sweep's table (`sweep status`, the end of `sweep run`).
struct JobLine {
  std::vector<std::string> values;
  std::string job_id, state, phase;
  int64_t episodes = -1, total = -1;
  // The last test snapshot (the final one once the job is done).
  std::optional<CurvePoint> test;
  double wall = -1;
};

void PrintJobTable(const std::vector<std::string>& fields,
                   const std::vector<JobLine>& jobs) {
  std::vector<std::vector<std::string>> rows;
  std::vector<std::string> head = fields;
  for (const char* h : {"job", "state", "phase", "episodes", "score", "success",
                        "gap", "wall s"}) {
    head.push_back(h);
  }
  rows.push_back(head);
  for (const JobLine& j : jobs) {
    std::vector<std::string> r = j.values;
    r.push_back(j.job_id);
    r.push_back(j.state);
    r.push_back(j.phase.empty() ? "-" : j.phase);
    r.push_back(j.episodes < 0 ? "-" : absl::StrCat(j.episodes, "/", j.total));
    if (j.test) {
      r.push_back(absl::StrFormat("%.1f", j.test->mean_score()));
      r.push_back(absl::StrFormat("%.1f%%", 100 * j.test->success_rate()));
      r.push_back(absl::StrFormat("%.1f", j.test->mean_gap()));
    } else {
      r.insert(r.end(), {"-", "-", "-"});
    }
    r.push_back(j.wall < 0 ? "-" : absl::StrFormat("%.1f", j.wall));
    rows.push_back(std::move(r));
  }
  PrintTable(rows);
}

// ---- sweep show ----

struct ShowArgs {
  std::string file;
  std::string specs;  // write DIR/<label>.textproto per job
};

int RunShow(const ShowArgs& a) {
  auto sweep = LoadSweep(a.file);
  if (!sweep.ok()) return Fail(sweep.status());
  std::printf("sweep %s: %zu jobs (axes: %s)\n", sweep->id.c_str(),
              sweep->jobs.size(), absl::StrJoin(sweep->fields, ", ").c_str());
  std::vector<std::vector<std::string>> rows = {{"#", "job", "label"}};
  for (size_t i = 0; i < sweep->jobs.size(); ++i) {
    rows.push_back(
        {absl::StrCat(i + 1), sweep->jobs[i].id, sweep->jobs[i].label});
  }
  PrintTable(rows);
  if (!a.specs.empty()) {
    if (auto s = MakeDirs(a.specs); !s.ok()) return Fail(s);
    for (const SweepJob& j : sweep->jobs) {
      if (auto s =
              WriteFileAtomic(absl::StrCat(a.specs, "/", j.label, ".textproto"),
                              ToTextProto(j.spec));
          !s.ok()) {
        return Fail(s);
      }
    }
  }
  return 0;
}

// ---- sweep run ----

struct RunArgs {
  std::string file, out;
  std::optional<int> parallel;  // default 1
  std::optional<int> threads;   // default: cores / parallel
};

// What the jobs of a local sweep are doing, shared by their threads.
class LocalProgress {
 public:
  explicit LocalProgress(size_t jobs) : state_(jobs, "not run") {}
  void Set(size_t job, const std::string& state) {
    absl::MutexLock lock(&mu_);
    state_[job] = state;
    ++changes_;
  }
  void Update(size_t job, const Coordinator& c) {
    absl::MutexLock lock(&mu_);
    line_[job] = absl::StrFormat("%d/%d %s", c.episodes(), c.spec().episodes(),
                                 Coordinator::PhaseName(c.phase()));
  }
  std::string state(size_t job) {
    absl::MutexLock lock(&mu_);
    return state_[job];
  }
  int64_t changes() {
    absl::MutexLock lock(&mu_);
    return changes_;
  }
  // "running: label 400/1500 train, ..."
  std::string Running(const ExpandedSweep& sweep) {
    absl::MutexLock lock(&mu_);
    std::vector<std::string> parts;
    for (size_t j = 0; j < state_.size(); ++j) {
      if (state_[j] != "running") continue;
      auto it = line_.find(j);
      parts.push_back(
          absl::StrCat(sweep.jobs[j].label, " ",
                       it == line_.end() ? "starting" : it->second));
    }
    return absl::StrJoin(parts, ", ");
  }

 private:
  absl::Mutex mu_;
  std::vector<std::string> state_ ABSL_GUARDED_BY(mu_);
  std::map<size_t, std::string> line_ ABSL_GUARDED_BY(mu_);
  int64_t changes_ ABSL_GUARDED_BY(mu_) = 0;
};

absl::Status WriteSweepCsv(const ExpandedSweep& sweep, const std::string& out,
                           const std::vector<std::string>& states) {
  std::vector<SweepCsvRow> rows;
  for (size_t j = 0; j < sweep.jobs.size(); ++j) {
    rows.push_back({sweep.jobs[j].values, sweep.jobs[j].id, states[j],
                    out + "/" + sweep.jobs[j].label});
  }
  auto csv = SweepCsv(sweep.fields, rows);
  if (!csv.ok()) return csv.status();
  return WriteFileAtomic(out + "/sweep.csv", *csv);
}

int RunRun(const RunArgs& a) {
  auto sweep = LoadSweep(a.file);
  if (!sweep.ok()) return Fail(sweep.status());
  if (auto s = MakeDirs(a.out); !s.ok()) return Fail(s);
  const size_t n = sweep->jobs.size();
  LocalProgress progress(n);
  std::vector<size_t> todo;
  for (size_t j = 0; j < n; ++j) {
    auto done = HasCompleteResults(a.out + "/" + sweep->jobs[j].label,
                                   sweep->jobs[j].id);
    if (!done.ok()) return Fail(done.status());
    if (*done) {
      progress.Set(j, "succeeded");
    } else {
      todo.push_back(j);
    }
  }
  const int parallel = a.parallel.value_or(1);
  const int cores =
      std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int threads = a.threads.value_or(std::max(1, cores / parallel));
  std::fprintf(stderr,
               "sweep %s: %zu jobs, %zu already complete in %s; running %zu, "
               "%d at a time, %d threads each\n",
               sweep->id.c_str(), n, n - todo.size(), a.out.c_str(),
               todo.size(), std::min<int>(parallel, todo.size()), threads);
  std::atomic<size_t> next{0};
  std::atomic<int> running_threads{0};
  absl::Mutex errors_mu;
  std::vector<std::string> errors;
  auto work = [&]() {
    for (size_t k = next++; k < todo.size(); k = next++) {
      const size_t j = todo[k];
      const SweepJob& job = sweep->jobs[j];
      progress.Set(j, "running");
      const absl::Time start = absl::Now();
      auto c = RunJob(job.spec, threads, [&](const Coordinator& coord) {
        progress.Update(j, coord);
      });
      absl::Status s =
          c.ok() ? WriteResults(**c, a.out + "/" + job.label) : c.status();
      if (!s.ok()) {
        progress.Set(j, "failed");
        absl::MutexLock lock(&errors_mu);
        errors.push_back(absl::StrCat(job.label, ": ", s.message()));
        std::fprintf(stderr, "sweep: %s failed: %s\n", job.label.c_str(),
                     std::string(s.message()).c_str());
        continue;
      }
      const CurvePoint& p = (*c)->curve().back();
      std::fprintf(stderr,
                   "sweep: %s (job %s) done in %.1fs: score %.1f, success "
                   "%.1f%%, gap %.1f\n",
                   job.label.c_str(), job.id.c_str(),
                   absl::ToDoubleSeconds(absl::Now() - start), p.mean_score(),
                   100 * p.success_rate(), p.mean_gap());
      progress.Set(j, "succeeded");
    }
    --running_threads;
  };
  std::vector<std::thread> pool;
  const int workers = std::min<int>(parallel, todo.size());
  running_threads = workers;
  for (int t = 0; t < workers; ++t) pool.emplace_back(work);
  // sweep.csv after every finished job; a progress line every 10 s.
  auto write_csv = [&]() {
    std::vector<std::string> states;
    for (size_t j = 0; j < n; ++j) states.push_back(progress.state(j));
    return WriteSweepCsv(*sweep, a.out, states);
  };
  absl::Status csv = write_csv();
  int64_t seen = progress.changes();
  absl::Time last_line = absl::Now();
  while (running_threads > 0) {
    absl::SleepFor(absl::Milliseconds(100));
    if (progress.changes() != seen) {
      seen = progress.changes();
      if (csv.ok()) csv = write_csv();
    }
    if (absl::Now() - last_line >= absl::Seconds(10)) {
      last_line = absl::Now();
      std::fprintf(stderr, "sweep: running: %s\n",
                   progress.Running(*sweep).c_str());
    }
  }
  for (auto& t : pool) t.join();
  if (csv.ok()) csv = write_csv();
  if (!csv.ok()) return Fail(csv);

  std::vector<JobLine> lines;
  for (size_t j = 0; j < n; ++j) {
    JobLine l;
    l.values = sweep->jobs[j].values;
    l.job_id = sweep->jobs[j].id;
    l.state = progress.state(j);
    if (l.state == "succeeded") {
      auto summary = ReadSummary(a.out + "/" + sweep->jobs[j].label);
      if (summary.ok()) {
        CurvePoint p;
        double v = 0;
        if (absl::SimpleAtod((*summary)["final_mean_score"], &v))
          p.set_mean_score(v);
        if (absl::SimpleAtod((*summary)["final_success_rate"], &v))
          p.set_success_rate(v);
        if (absl::SimpleAtod((*summary)["final_mean_gap"], &v))
          p.set_mean_gap(v);
        l.test = p;
        int64_t e = 0;
        if (absl::SimpleAtoi((*summary)["episodes"], &e)) l.episodes = e;
        l.total = sweep->jobs[j].spec.episodes();
      }
    }
    lines.push_back(std::move(l));
  }
  PrintJobTable(sweep->fields, lines);
  std::printf("sweep %s: results in %s (sweep.csv, one directory per job)\n",
              sweep->id.c_str(), a.out.c_str());
  if (!errors.empty()) {
    return Fail(absl::InternalError(
        absl::StrCat(errors.size(), " of ", n,
                     " jobs failed: ", absl::StrJoin(errors, "; "))));
  }
  return 0;
}

// ---- remote ----

struct SweepSubmitArgs {
  Remote remote;
  std::string file;
};

int RunSweepSubmit(const SweepSubmitArgs& a) {
  // Validated here first: the same errors without a round trip.
  SweepSpec spec;
  auto sweep = LoadSweep(a.file, &spec);
  if (!sweep.ok()) return Fail(sweep.status());
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::SubmitSweepRequest req;
  *req.mutable_sweep() = spec;
  v1::SubmitSweepResponse resp;
  if (auto s = conn->Call(&v1::JobService::Stub::SubmitSweep, req, &resp,
                          absl::Seconds(120));
      !s.ok()) {
    return Fail(s);
  }
  std::fprintf(stderr,
               "%s sweep %s: %zu jobs (%d new, %d already there, %d queued "
               "again)\n",
               resp.known() ? "resubmitted" : "submitted",
               resp.sweep_id().c_str(), sweep->jobs.size(), resp.created(),
               resp.kept(), resp.requeued());
  if (resp.sweep_id() != sweep->id) {
    std::fprintf(stderr,
                 "scoe: note: this scoe names the sweep %s, the server %s "
                 "(different versions or default layouts?)\n",
                 sweep->id.c_str(), resp.sweep_id().c_str());
  }
  std::printf("%s\n", resp.sweep_id().c_str());
  return 0;
}

struct SweepArgs {
  Remote remote;
  std::string sweep_id;
  std::string out;
};

absl::StatusOr<v1::SweepStatus> FetchSweep(const SweepArgs& a,
                                           const Connection& conn) {
  v1::GetSweepRequest req;
  req.set_sweep_id(a.sweep_id);
  v1::SweepStatus st;
  if (auto s = conn.Call(&v1::JobService::Stub::GetSweep, req, &st,
                         absl::Seconds(30));
      !s.ok()) {
    return s;
  }
  return st;
}

JobLine LineOf(const SweepJobRecord& job, const v1::JobStatus& st) {
  JobLine l;
  l.values.assign(job.values().begin(), job.values().end());
  l.job_id = job.job_id();
  l.state = st.state() == v1::JOB_STATE_UNSPECIFIED
                ? st.error()
                : rpc::JobStateName(st.state());
  l.phase = st.phase();
  l.episodes = st.episodes();
  l.total = st.total_episodes();
  if (st.has_last_test()) l.test = st.last_test();
  l.wall = st.wall_seconds();
  return l;
}

void PrintSweepHeader(const v1::SweepStatus& st) {
  std::map<std::string, int> by_state;
  for (const v1::JobStatus& j : st.jobs())
    by_state[rpc::JobStateName(j.state())]++;
  std::vector<std::string> counts;
  for (const char* s :
       {"succeeded", "running", "queued", "failed", "cancelled"})
    if (by_state[s] > 0) counts.push_back(absl::StrCat(by_state[s], " ", s));
  const std::string& name = st.sweep().spec().name();
  std::printf("sweep %s%s%s: %d jobs: %s\n", st.sweep().sweep_id().c_str(),
              name.empty() ? "" : " ", name.c_str(), st.jobs_size(),
              absl::StrJoin(counts, ", ").c_str());
}

int RunStatus(const SweepArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  auto st = FetchSweep(a, *conn);
  if (!st.ok()) return Fail(st.status());
  PrintSweepHeader(*st);
  std::vector<JobLine> lines;
  for (int j = 0; j < st->jobs_size(); ++j)
    lines.push_back(LineOf(st->sweep().jobs(j), st->jobs(j)));
  const auto& fields = st->sweep().fields();
  PrintJobTable({fields.begin(), fields.end()}, lines);
  return 0;
}

int RunList(const SweepArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  v1::ListSweepsResponse resp;
  if (auto s = conn->Call(&v1::JobService::Stub::ListSweeps,
                          v1::ListSweepsRequest(), &resp, absl::Seconds(30));
      !s.ok()) {
    return Fail(s);
  }
  for (const v1::SweepStatus& st : resp.sweeps()) PrintSweepHeader(st);
  return 0;
}

// Exit 0 when every job's results are in DIR, kExitNo when some jobs have
// not succeeded (what is finished is written all the same).
int RunResults(const SweepArgs& a) {
  auto conn = Connection::Open(a.remote);
  if (!conn.ok()) return Fail(conn.status());
  auto st = FetchSweep(a, *conn);
  if (!st.ok()) return Fail(st.status());
  if (auto s = MakeDirs(a.out); !s.ok()) return Fail(s);
  std::vector<SweepCsvRow> rows;
  std::vector<std::string> unfinished;
  int fetched = 0, present = 0;
  for (int k = 0; k < st->jobs_size(); ++k) {
    const SweepJobRecord& job = st->sweep().jobs(k);
    const v1::JobStatus& js = st->jobs(k);
    const std::string dir = a.out + "/" + job.label();
    rows.push_back({{job.values().begin(), job.values().end()},
                    job.job_id(),
                    rpc::JobStateName(js.state()),
                    dir});
    if (js.state() != v1::JOB_STATE_SUCCEEDED) {
      unfinished.push_back(
          absl::StrCat(job.label(), " (", rpc::JobStateName(js.state()), ")"));
      continue;
    }
    auto done = HasCompleteResults(dir, job.job_id());
    if (!done.ok()) return Fail(done.status());
    if (*done) {
      ++present;
      continue;
    }
    v1::FetchResultsRequest req;
    req.set_job_id(job.job_id());
    v1::FetchResultsResponse resp;
    if (auto s = conn->Call(&v1::JobService::Stub::FetchResults, req, &resp,
                            absl::Seconds(60));
        !s.ok()) {
      return Fail(s);
    }
    if (auto w = WriteFetchedResults(resp, dir); !w.ok()) return Fail(w);
    ++fetched;
  }
  const auto& fields = st->sweep().fields();
  auto csv = SweepCsv({fields.begin(), fields.end()}, rows);
  if (!csv.ok()) return Fail(csv.status());
  if (auto w = WriteFileAtomic(a.out + "/sweep.csv", *csv); !w.ok())
    return Fail(w);
  std::printf(
      "sweep %s: %d of %d jobs' results in %s (%d fetched, %d already "
      "there) and sweep.csv\n",
      st->sweep().sweep_id().c_str(), fetched + present, st->jobs_size(),
      a.out.c_str(), fetched, present);
  if (!unfinished.empty()) {
    std::fprintf(stderr, "scoe: %zu jobs have not succeeded: %s\n",
                 unfinished.size(), absl::StrJoin(unfinished, ", ").c_str());
    return kExitNo;
  }
  return 0;
}

}  // namespace

void AddSweepCommands(CLI::App& app) {
  auto* sweep = app.add_subcommand(
      "sweep", "Sweeps: many jobs from one file (docs/sweeps.md)");
  sweep->require_subcommand(1);
  {
    auto a = std::make_shared<ShowArgs>();
    auto* cmd = sweep->add_subcommand(
        "show", "Expand and check a sweep file; print its jobs and their ids");
    cmd->add_option("file", a->file, "Sweep file (SweepSpec textproto)")
        ->required();
    cmd->add_option("--specs", a->specs,
                    "Also write each job's resolved spec to DIR/<label>."
                    "textproto (a `scoe run --config` file)");
    SetRunner(cmd, [a]() { return RunShow(*a); });
  }
  {
    auto a = std::make_shared<RunArgs>();
    auto* cmd = sweep->add_subcommand(
        "run",
        "Run a sweep in this process; skips jobs whose results are complete");
    cmd->add_option("file", a->file, "Sweep file (SweepSpec textproto)")
        ->required();
    cmd->add_option("--out", a->out, "Results directory of the sweep")
        ->required();
    flags::AddNumber(cmd, "--parallel", &a->parallel, 1, kMaxParallel,
                     "Jobs at once, 1..64 (default 1)");
    flags::AddNumber(cmd, "--threads", &a->threads, 1, kMaxThreads,
                     "Threads per job, 1..1024 (default: cores / --parallel)");
    SetRunner(cmd, [a]() { return RunRun(*a); });
  }
  {
    auto a = std::make_shared<SweepSubmitArgs>();
    auto* cmd = sweep->add_subcommand(
        "submit",
        "Submit a sweep to scoe-server (prints its id); jobs already there "
        "are not started again");
    a->remote.Add(cmd);
    cmd->add_option("file", a->file, "Sweep file (SweepSpec textproto)")
        ->required();
    SetRunner(cmd, [a]() { return RunSweepSubmit(*a); });
  }
  {
    auto a = std::make_shared<SweepArgs>();
    auto* cmd = sweep->add_subcommand("list", "List the server's sweeps");
    a->remote.Add(cmd);
    SetRunner(cmd, [a]() { return RunList(*a); });
  }
  struct Spec {
    const char* name;
    const char* help;
    int (*run)(const SweepArgs&);
  };
  const Spec specs[] = {
      {"status",
       "A sweep's jobs: axis values, job id, state, progress, figures",
       RunStatus},
      {"results",
       "Fetch every finished job's results and write sweep.csv (exit 1 if "
       "some jobs have not succeeded)",
       RunResults},
  };
  for (const Spec& sp : specs) {
    auto a = std::make_shared<SweepArgs>();
    auto* cmd = sweep->add_subcommand(sp.name, sp.help);
    a->remote.Add(cmd);
    cmd->add_option("sweep", a->sweep_id, "Sweep id (from scoe sweep submit)")
        ->required();
    if (std::string(sp.name) == "results") {
      cmd->add_option("--out", a->out, "Results directory of the sweep")
          ->required();
    }
    auto run = sp.run;
    SetRunner(cmd, [a, run]() { return run(*a); });
  }
}

}  // namespace scoe::cli
