// `scoe run` (a whole job in this process) and `scoe compare` (SCoE and the
// random baseline over several seeds on the same test set).
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/time/clock.h"
#include "client/cli_common.h"
#include "client/job_options.h"
#include "common/base/text_proto.h"
#include "common/evolution/job_spec.h"
#include "common/runner/local_runner.h"
#include "common/runner/results_dir.h"
#include "flags/cli_flags.h"

namespace scoe::cli {
namespace {

// A live one-line progress display (rewritten in place on a terminal, a line
// every few seconds otherwise).
class ProgressLine {
 public:
  explicit ProgressLine(std::string label)
      : label_(std::move(label)), start_(absl::Now()) {
    tty_ = isatty(fileno(stderr));
  }
  void Update(const Coordinator& c, bool force = false) {
    const absl::Time now = absl::Now();
    if (!force &&
        now - last_ < (tty_ ? absl::Milliseconds(200) : absl::Seconds(10)))
      return;
    last_ = now;
    const double elapsed = absl::ToDoubleSeconds(now - start_);
    const double frac = static_cast<double>(c.episodes()) / c.spec().episodes();
    std::string eta = "?";
    if (frac > 0.02)
      eta = absl::StrFormat("%.0fs", elapsed * (1 - frac) / frac);
    std::string snap = "-";
    if (!c.curve().empty()) {
      snap = absl::StrFormat("score %.1f success %.1f%%",
                             c.curve().back().mean_score(),
                             100 * c.curve().back().success_rate());
    }
    std::fprintf(
        stderr,
        "%s%s episodes %lld/%lld  phase %s  generation %d  last test: %s  "
        "elapsed %.0fs  eta %s%s",
        tty_ ? "\r\033[K" : "", label_.c_str(),
        static_cast<long long>(c.episodes()),
        static_cast<long long>(c.spec().episodes()),
        Coordinator::PhaseName(c.phase()), c.generation(), snap.c_str(),
        elapsed, eta.c_str(), tty_ ? "" : "\n");
    if (force && tty_) std::fprintf(stderr, "\n");
  }

 private:
  std::string label_;
  absl::Time start_;
  absl::Time last_ = absl::InfinitePast();
  bool tty_ = false;
};

void PrintSummary(const Coordinator& c, const std::string& dir) {
  const CurvePoint& p = c.curve().back();
  const TimeBreakdown& t = c.time();
  const double evals = static_cast<double>(t.evaluations());
  std::printf(
      "%s job, seed %llu: %lld episodes; final test score %.1f, success "
      "%.1f%%, "
      "optimality gap %.1f\n"
      "time: train %.1fs, re-evaluation %.1fs, generations %.1fs (%lld), test "
      "snapshots "
      "%.1fs\nevaluations %lld, cache hits %lld (%.1f%%), loop cuts %lld "
      "(%.1f%% of "
      "evaluations)\nresults in %s\n",
      c.spec().mode().c_str(), static_cast<unsigned long long>(c.spec().seed()),
      static_cast<long long>(c.episodes()), p.mean_score(),
      100 * p.success_rate(), p.mean_gap(), t.train_seconds(),
      t.reevaluate_seconds(), t.generation_seconds(),
      static_cast<long long>(t.generations()), t.snapshot_seconds(),
      static_cast<long long>(t.evaluations()),
      static_cast<long long>(t.cache_hits()),
      100.0 * t.cache_hits() / std::max(1.0, evals + t.cache_hits()),
      static_cast<long long>(t.loop_cuts()),
      100.0 * t.loop_cuts() / std::max(1.0, evals), dir.c_str());
  if (p.has_whole_space_success_rate()) {
    std::printf(
        "whole space (eval.certify_every): success %.2f%%, failed %d, mean "
        "score %.1f, optimality gap %.1f, loop cuts %d, certified in %.1fs\n",
        100 * p.whole_space_success_rate(), p.whole_space_failed(),
        p.whole_space_mean_score(), p.whole_space_mean_gap(),
        p.whole_space_loop_cuts(), p.whole_space_seconds());
  }
  if (c.spec().eval().sealed_split() && p.has_sealed_success_rate()) {
    std::printf(
        "sealed split: training half %.2f%% (failed %d), sealed half %.2f%% "
        "(failed %d)\n",
        100 * p.training_half_success_rate(), p.training_half_failed(),
        100 * p.sealed_success_rate(), p.sealed_failed());
  }
  if (t.counterexample_seconds() > 0) {
    std::printf(
        "counterexample passes and re-checks %.1fs (%.2f of training's "
        "time), %lld scenarios in passes\n",
        t.counterexample_seconds(),
        t.counterexample_seconds() / std::max(1e-9, t.train_seconds()),
        static_cast<long long>(t.counterexample_evaluations()));
  }
}

// --threads: up to this many worker threads (default: all cores).
inline constexpr int kMaxThreads = 1024;

int ThreadsOrCores(const std::optional<int>& threads) {
  return threads.value_or(
      std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
}

struct RunArgs {
  JobOptions job;
  std::string out;
  std::optional<int> threads;
};

int RunRun(const RunArgs& a) {
  auto spec = a.job.Build();
  if (!spec.ok()) return Fail(spec.status());
  const int threads = ThreadsOrCores(a.threads);
  ProgressLine line(spec->mode());
  auto job =
      RunJob(*spec, threads, [&](const Coordinator& c) { line.Update(c); });
  if (!job.ok()) return Fail(job.status());
  line.Update(**job, true);
  if (auto s = WriteResults(**job, a.out); !s.ok()) return Fail(s);
  PrintSummary(**job, a.out);
  return 0;
}

struct CompareArgs {
  JobOptions job;
  std::string out;
  std::string seeds = "1,2,3";
  std::optional<int> threads;
};

struct Stat {
  std::vector<double> v;
  double Mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
  }
  double Sd() const {
    if (v.size() < 2) return 0;
    const double m = Mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return std::sqrt(s / (v.size() - 1));
  }
};

int RunCompare(const CompareArgs& a) {
  std::vector<uint64_t> seeds;
  for (absl::string_view part : absl::StrSplit(a.seeds, ',')) {
    auto s = flags::ParseNumber<uint64_t>("--seeds", part, 0,
                                          std::numeric_limits<uint64_t>::max());
    if (!s.ok()) return Fail(s.status());
    seeds.push_back(*s);
  }
  const int threads = ThreadsOrCores(a.threads);
  if (auto s = MakeDirs(a.out); !s.ok()) return Fail(s);
  struct Row {
    Stat score, success, gap, seconds;
  };
  Row rows[2];
  const char* modes[2] = {"scoe", "random"};
  std::string csv =
      "mode,seed,final_mean_score,final_success_rate,final_mean_gap,train_"
      "seconds\n";
  for (int m = 0; m < 2; ++m) {
    for (uint64_t seed : seeds) {
      JobOptions opts = a.job;
      opts.mode = modes[m];
      opts.seed = seed;
      auto spec = opts.Build();
      if (!spec.ok()) return Fail(spec.status());
      ProgressLine line(absl::StrCat(modes[m], " seed ", seed));
      auto job =
          RunJob(*spec, threads, [&](const Coordinator& c) { line.Update(c); });
      if (!job.ok()) return Fail(job.status());
      line.Update(**job, true);
      // The one folder-name scheme of results (experiments/README.md).
      const std::string dir =
          absl::StrCat(a.out, "/mode=", modes[m], ",seed=", seed);
      if (auto s = WriteResults(**job, dir); !s.ok()) return Fail(s);
      const CurvePoint& p = (*job)->curve().back();
      rows[m].score.v.push_back(p.mean_score());
      rows[m].success.v.push_back(p.success_rate());
      rows[m].gap.v.push_back(p.mean_gap());
      rows[m].seconds.v.push_back(p.train_seconds());
      absl::StrAppendFormat(&csv, "%s,%d,%.3f,%.4f,%.3f,%.3f\n", modes[m], seed,
                            p.mean_score(), p.success_rate(), p.mean_gap(),
                            p.train_seconds());
    }
  }
  if (auto s = WriteFileAtomic(a.out + "/compare.csv", csv); !s.ok())
    return Fail(s);
  std::printf("\n%-7s %-20s %-20s %-20s %-16s\n", "mode", "final test score",
              "success rate %", "optimality gap", "wall time s");
  for (int m = 0; m < 2; ++m) {
    const Row& r = rows[m];
    std::printf(
        "%-7s %8.1f +- %-8.1f %8.1f +- %-8.1f %8.1f +- %-8.1f %6.1f +- "
        "%-6.1f\n",
        modes[m], r.score.Mean(), r.score.Sd(), 100 * r.success.Mean(),
        100 * r.success.Sd(), r.gap.Mean(), r.gap.Sd(), r.seconds.Mean(),
        r.seconds.Sd());
  }
  std::printf(
      "(mean +- standard deviation over seeds %s; per-run results in %s)\n",
      a.seeds.c_str(), a.out.c_str());
  return 0;
}

}  // namespace

void AddRunCommands(CLI::App& app) {
  {
    auto a = std::make_shared<RunArgs>();
    auto* cmd = app.add_subcommand("run", "Run a whole job in this process");
    a->job.Add(cmd);
    cmd->add_option("--out", a->out, "Results directory")->required();
    flags::AddNumber(cmd, "--threads", &a->threads, 1, kMaxThreads,
                     "Worker threads, 1..1024 (default: all cores)");
    SetRunner(cmd, [a]() { return RunRun(*a); });
  }
  {
    auto a = std::make_shared<CompareArgs>();
    auto* cmd = app.add_subcommand(
        "compare",
        "Run SCoE and the random baseline for several seeds; print a table");
    a->job.Add(cmd, /*with_mode_and_seed=*/false);
    cmd->add_option("--seeds", a->seeds,
                    "Comma-separated seeds (default 1,2,3)");
    cmd->add_option("--out", a->out, "Results directory")->required();
    flags::AddNumber(cmd, "--threads", &a->threads, 1, kMaxThreads,
                     "Worker threads, 1..1024 (default: all cores)");
    SetRunner(cmd, [a]() { return RunCompare(*a); });
  }
}

}  // namespace scoe::cli
