#include "common/eval/certify.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "common/domain/scenario.h"
#include "common/domain/solver.h"
#include "common/domain/split.h"

namespace scoe {
namespace {

// Runs body(t) for t in [0, threads) on that many threads; meanwhile the
// calling thread reports `done` of `total` every quarter second.
void RunWithProgress(int threads, int64_t total,
                     const std::atomic<int64_t>& done, absl::string_view stage,
                     const CertifyProgress& progress,
                     const std::function<void(int)>& body) {
  std::atomic<int> running{threads};
  absl::Notification finished;
  std::vector<std::thread> pool;
  pool.reserve(threads);
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t]() {
      body(t);
      if (running.fetch_sub(1) == 1) finished.Notify();
    });
  }
  while (!finished.WaitForNotificationWithTimeout(absl::Milliseconds(250))) {
    if (progress) progress(stage, done.load(), total);
  }
  for (auto& th : pool) th.join();
  if (progress) progress(stage, done.load(), total);
}

int ClampThreads(int threads, int64_t work) {
  return static_cast<int>(std::max<int64_t>(
      1, std::min<int64_t>(threads, std::max<int64_t>(work, 1))));
}

// The scores of `outcomes`, ascending.
std::vector<int> SortedScores(absl::Span<const EpisodeOutcome> outcomes) {
  std::vector<int> s;
  s.reserve(outcomes.size());
  for (const EpisodeOutcome& o : outcomes) s.push_back(o.score);
  std::sort(s.begin(), s.end());
  return s;
}

// 1 + the number of scores strictly below `score`.
int RankOf(const std::vector<int>& sorted, int score) {
  return 1 + static_cast<int>(
                 std::lower_bound(sorted.begin(), sorted.end(), score) -
                 sorted.begin());
}

// ceil(n * fraction), at least 1 (for n >= 1).
int64_t TailSize(size_t n, double fraction) {
  const int64_t k = static_cast<int64_t>(std::ceil(n * fraction - 1e-9));
  return std::clamp<int64_t>(k, 1, static_cast<int64_t>(n));
}

}  // namespace

CertifiedScenario DescribeCertified(const FactoryLayout& layout, uint64_t mask,
                                    int optimum, const EpisodeOutcome& o,
                                    int rank, const ScenarioIndex* index) {
  CertifiedScenario c;
  c.set_scenario(FormatScenario(layout, ScenarioFromMask(mask)));
  if (index != nullptr) {
    if (auto id = index->IdOf(mask); id.ok()) {
      c.set_id(static_cast<int32_t>(*id));
    }
  }
  c.set_score(o.score);
  c.set_success(o.success);
  c.set_steps(o.steps);
  c.set_has_plan(optimum != kNoPlan);
  if (optimum != kNoPlan) {
    c.set_optimum(optimum);
    c.set_gap(optimum - o.score);
  }
  c.set_rank(rank);
  return c;
}

absl::StatusOr<std::vector<int>> SolveAll(const FactoryLayout& layout,
                                          absl::Span<const uint64_t> masks,
                                          int threads,
                                          const CertifyProgress& progress) {
  constexpr int64_t kChunk = 1024;
  const int64_t n = static_cast<int64_t>(masks.size());
  threads = ClampThreads(threads, (n + kChunk - 1) / kChunk);
  std::vector<int> optima(masks.size(), kNoPlan);
  std::vector<absl::Status> errors(threads);
  std::atomic<int64_t> next{0}, done{0};
  RunWithProgress(threads, n, done, "optima", progress, [&](int t) {
    Solver solver(layout);
    while (errors[t].ok()) {
      const int64_t begin = next.fetch_add(kChunk);
      if (begin >= n) break;
      const int64_t end = std::min(begin + kChunk, n);
      for (int64_t i = begin; i < end; ++i) {
        auto s = solver.OptimalScore(ScenarioFromMask(masks[i]));
        if (s.ok()) {
          optima[i] = *s;
        } else if (!absl::IsNotFound(s.status())) {
          errors[t] = absl::InvalidArgumentError(absl::StrCat(
              "scenario ", FormatScenario(layout, ScenarioFromMask(masks[i])),
              ": ", s.status().message()));
          break;
        }
      }
      done += end - begin;
    }
  });
  for (const absl::Status& e : errors) {
    if (!e.ok()) return e;
  }
  return optima;
}

std::vector<EpisodeOutcome> EvaluateAll(const FactoryLayout& layout,
                                        const nn::Network& net,
                                        absl::Span<const uint64_t> masks,
                                        int threads, int batch,
                                        const CertifyProgress& progress) {
  // Thread t plays masks t, t + T, t + 2T, ...: every thread gets a like mix
  // of the space and drains its lockstep batch once per piece, not once per
  // small chunk.
  constexpr int64_t kPiece = 1 << 14;
  const int64_t n = static_cast<int64_t>(masks.size());
  threads = ClampThreads(threads, n);
  batch = std::max(1, batch);
  std::vector<EpisodeOutcome> outcomes(masks.size());
  std::atomic<int64_t> done{0};
  RunWithProgress(threads, n, done, "agent", progress, [&](int t) {
    nn::Network local(net);
    LockstepEvaluator eval(layout, batch);
    std::vector<uint64_t> piece;
    std::vector<EpisodeOutcome> out;
    int64_t i = t;
    while (i < n) {
      piece.clear();
      const int64_t first = i;
      for (; i < n && static_cast<int64_t>(piece.size()) < kPiece;
           i += threads) {
        piece.push_back(masks[i]);
      }
      eval.Evaluate(local, piece, &out);
      for (size_t k = 0; k < out.size(); ++k) {
        outcomes[first + static_cast<int64_t>(k) * threads] = out[k];
      }
      done += static_cast<int64_t>(piece.size());
    }
  });
  return outcomes;
}

double Quantile(absl::Span<const double> sorted, double q) {
  if (sorted.empty()) return 0;
  const double h = (static_cast<double>(sorted.size()) - 1) * q;
  const size_t lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= sorted.size()) return sorted.back();
  return sorted[lo] +
         (h - static_cast<double>(lo)) * (sorted[lo + 1] - sorted[lo]);
}

double LowerTailMean(absl::Span<const double> sorted, double fraction) {
  if (sorted.empty()) return 0;
  const int64_t k = TailSize(sorted.size(), fraction);
  double sum = 0;
  for (int64_t i = 0; i < k; ++i) sum += sorted[i];
  return sum / static_cast<double>(k);
}

double UpperTailMean(absl::Span<const double> sorted, double fraction) {
  if (sorted.empty()) return 0;
  const int64_t k = TailSize(sorted.size(), fraction);
  double sum = 0;
  for (int64_t i = 0; i < k; ++i) sum += sorted[sorted.size() - 1 - i];
  return sum / static_cast<double>(k);
}

Distribution Summarize(std::vector<double> values, bool low_is_bad) {
  Distribution d;
  d.set_count(static_cast<int32_t>(values.size()));
  if (values.empty()) return d;
  std::sort(values.begin(), values.end());
  double sum = 0;
  for (double v : values) sum += v;
  d.set_mean(sum / static_cast<double>(values.size()));
  d.set_min(values.front());
  d.set_max(values.back());
  d.set_p1(Quantile(values, 0.01));
  d.set_p5(Quantile(values, 0.05));
  d.set_p25(Quantile(values, 0.25));
  d.set_p50(Quantile(values, 0.50));
  d.set_p75(Quantile(values, 0.75));
  d.set_p95(Quantile(values, 0.95));
  d.set_p99(Quantile(values, 0.99));
  d.set_cvar1(low_is_bad ? LowerTailMean(values, 0.01)
                         : UpperTailMean(values, 0.01));
  d.set_cvar5(low_is_bad ? LowerTailMean(values, 0.05)
                         : UpperTailMean(values, 0.05));
  return d;
}

SplitReport SplitOf(absl::Span<const uint64_t> masks,
                    absl::Span<const EpisodeOutcome> outcomes) {
  SplitReport split;
  double score[2] = {0, 0};
  for (size_t i = 0; i < masks.size(); ++i) {
    const bool sealed = HalfOf(masks[i]) == Half::kSealed;
    HalfCounts* h = sealed ? split.mutable_sealed() : split.mutable_training();
    h->set_scenarios(h->scenarios() + 1);
    h->set_successes(h->successes() + outcomes[i].success);
    score[sealed] += outcomes[i].score;
  }
  for (const bool sealed : {false, true}) {
    HalfCounts* h = sealed ? split.mutable_sealed() : split.mutable_training();
    h->set_failed(h->scenarios() - h->successes());
    if (h->scenarios() > 0) {
      h->set_success_rate(static_cast<double>(h->successes()) / h->scenarios());
      h->set_mean_score(score[sealed] / h->scenarios());
    }
  }
  return split;
}

CertifyReport BuildReport(const FactoryLayout& layout,
                          absl::Span<const uint64_t> masks,
                          absl::Span<const int> optima,
                          absl::Span<const EpisodeOutcome> outcomes, int worst,
                          const ScenarioIndex* index) {
  CertifyReport r;
  r.set_format_version(kCertifyFormatVersion);
  *r.mutable_layout() = layout.source;
  const size_t n = masks.size();
  r.set_scenarios(static_cast<int32_t>(n));
  std::vector<double> scores, gaps, optimum;
  scores.reserve(n);
  gaps.reserve(n);
  optimum.reserve(n);
  int successes = 0, loop_cuts = 0, without_plan = 0;
  for (size_t i = 0; i < n; ++i) {
    const EpisodeOutcome& o = outcomes[i];
    successes += o.success;
    loop_cuts += o.loop_cut;
    scores.push_back(o.score);
    if (optima[i] == kNoPlan) {
      ++without_plan;
    } else {
      gaps.push_back(optima[i] - o.score);
      optimum.push_back(optima[i]);
    }
  }
  r.set_successes(successes);
  r.set_failed(static_cast<int32_t>(n) - successes);
  r.set_success_rate(n == 0 ? 0 : static_cast<double>(successes) / n);
  r.set_loop_cuts(loop_cuts);
  r.set_without_plan(without_plan);
  *r.mutable_score() = Summarize(std::move(scores), /*low_is_bad=*/true);
  *r.mutable_gap() = Summarize(std::move(gaps), /*low_is_bad=*/false);
  *r.mutable_optimum() = Summarize(std::move(optimum), /*low_is_bad=*/true);
  *r.mutable_split() = SplitOf(masks, outcomes);

  // Lowest score first; a stable sort keeps equal scores in mask order.
  std::vector<int> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = static_cast<int>(i);
  const size_t shown = std::min<size_t>(std::max(worst, 0), n);
  std::partial_sort(order.begin(), order.begin() + shown, order.end(),
                    [&](int a, int b) {
                      return outcomes[a].score != outcomes[b].score
                                 ? outcomes[a].score < outcomes[b].score
                                 : a < b;
                    });
  const std::vector<int> sorted = SortedScores(outcomes);
  for (size_t k = 0; k < shown; ++k) {
    const int i = order[k];
    *r.add_worst() =
        DescribeCertified(layout, masks[i], optima[i], outcomes[i],
                          RankOf(sorted, outcomes[i].score), index);
  }
  return r;
}

absl::StatusOr<HardestCheck> CheckHardest(
    const FactoryLayout& layout, absl::Span<const uint64_t> masks,
    absl::Span<const int> optima, absl::Span<const EpisodeOutcome> outcomes,
    absl::Span<const uint64_t> hardest, const ScenarioIndex* index) {
  HardestCheck h;
  h.set_count(static_cast<int32_t>(hardest.size()));
  if (masks.empty()) {
    if (hardest.empty()) return h;
    return absl::InvalidArgumentError("no certified scenarios to rank against");
  }
  absl::flat_hash_map<uint64_t, int> position;
  position.reserve(masks.size());
  for (size_t i = 0; i < masks.size(); ++i) {
    position.emplace(masks[i], static_cast<int>(i));
  }
  const std::vector<int> sorted = SortedScores(outcomes);
  const int64_t k = TailSize(sorted.size(), 0.01);
  const int threshold = sorted[k - 1];
  h.set_worst1_size(static_cast<int32_t>(k));
  h.set_worst1_threshold(threshold);
  int in = 0;
  for (uint64_t m : hardest) {
    auto it = position.find(m);
    if (it == position.end()) {
      return absl::InvalidArgumentError(
          absl::StrCat("scenario ", FormatScenario(layout, ScenarioFromMask(m)),
                       " is not among the certified scenarios"));
    }
    const int i = it->second;
    *h.add_scenarios() =
        DescribeCertified(layout, m, optima[i], outcomes[i],
                          RankOf(sorted, outcomes[i].score), index);
    in += outcomes[i].score <= threshold;
  }
  h.set_in_worst1(in);
  return h;
}

absl::StatusOr<MembersCheck> CheckMembers(
    const FactoryLayout& layout, absl::Span<const uint64_t> masks,
    absl::Span<const int> optima, absl::Span<const EpisodeOutcome> outcomes,
    absl::Span<const uint64_t> members) {
  std::vector<uint64_t> distinct;
  absl::flat_hash_set<uint64_t> seen;
  for (uint64_t m : members) {
    if (seen.insert(m).second) distinct.push_back(m);
  }
  auto h = CheckHardest(layout, masks, optima, outcomes, distinct);
  if (!h.ok()) return h.status();
  MembersCheck c;
  c.set_rows(static_cast<int32_t>(members.size()));
  c.set_distinct(static_cast<int32_t>(distinct.size()));
  c.set_worst1_size(h->worst1_size());
  c.set_worst1_threshold(h->worst1_threshold());
  int32_t in_worst = 0;
  for (const EpisodeOutcome& o : outcomes) {
    in_worst += o.score <= h->worst1_threshold();
  }
  c.set_worst1_scenarios(in_worst);
  c.set_held(h->in_worst1());
  c.set_share(in_worst > 0 ? static_cast<double>(h->in_worst1()) / in_worst
                           : 0.0);
  return c;
}

std::string FormatReport(const CertifyReport& r) {
  std::string out;
  const Layout& l = r.layout();
  absl::StrAppendFormat(
      &out, "model            %s (version %d, %d training episodes)\n",
      r.model(), r.model_version(), r.model_episodes());
  absl::StrAppendFormat(&out,
                        "layout           %dx%d grid, %d obstacles, "
                        "max_steps %d\n",
                        l.rows(), l.cols(), l.num_obstacles(), l.max_steps());
  absl::StrAppendFormat(&out, "scenarios        %d (every valid one)\n",
                        r.scenarios());
  absl::StrAppendFormat(&out,
                        "success          %.2f%% (%d); failed %d; loop cuts "
                        "%d\n",
                        100 * r.success_rate(), r.successes(), r.failed(),
                        r.loop_cuts());
  for (const bool sealed : {false, true}) {
    const HalfCounts& h = sealed ? r.split().sealed() : r.split().training();
    if (h.scenarios() == 0) continue;
    absl::StrAppendFormat(&out, "  %-14s %.2f%% of %d; failed %d\n",
                          sealed ? "sealed half" : "training half",
                          100 * h.success_rate(), h.scenarios(), h.failed());
  }
  if (r.without_plan() > 0) {
    absl::StrAppendFormat(&out,
                          "without a plan   %d (no plan within max_steps; "
                          "left out of gap and optimum)\n",
                          r.without_plan());
  }
  absl::StrAppendFormat(&out,
                        "\n%-15s %8s %8s %8s %8s %8s %8s %8s %8s %8s "
                        "%8s %8s %8s\n",
                        "", "mean", "min", "p1", "p5", "p25", "p50", "p75",
                        "p95", "p99", "max", "CVaR1%", "CVaR5%");
  auto row = [&](const char* name, const Distribution& d) {
    absl::StrAppendFormat(&out,
                          "%-15s %8.1f %8.0f %8.1f %8.1f %8.1f %8.1f %8.1f "
                          "%8.1f %8.1f %8.0f %8.1f %8.1f\n",
                          name, d.mean(), d.min(), d.p1(), d.p5(), d.p25(),
                          d.p50(), d.p75(), d.p95(), d.p99(), d.max(),
                          d.cvar1(), d.cvar5());
  };
  row("score", r.score());
  row("optimality gap", r.gap());
  row("optimum", r.optimum());
  absl::StrAppend(&out,
                  "(CVaR: the mean of the worst 1% / 5% of scenarios: lowest "
                  "scores, largest gaps, lowest optima)\n");
  auto table = [&](const auto& rows, bool with_row_number) {
    absl::StrAppendFormat(&out, "%s%6s  %-24s %7s %7s %7s %8s %6s %8s\n",
                          with_row_number ? "  row " : "", "rank", "scenario",
                          "score", "optimum", "gap", "success", "steps", "id");
    int k = 0;
    for (const CertifiedScenario& c : rows) {
      const std::string opt =
          c.has_plan() ? absl::StrCat(c.optimum()) : std::string("-");
      const std::string gap =
          c.has_plan() ? absl::StrCat(c.gap()) : std::string("-");
      if (with_row_number) absl::StrAppendFormat(&out, "%5d ", ++k);
      const std::string id =
          c.has_id() ? absl::StrCat(c.id()) : std::string("-");
      absl::StrAppendFormat(&out, "%6d  %-24s %7d %7s %7s %8s %6d %8s\n",
                            c.rank(), c.scenario(), c.score(), opt, gap,
                            c.success() ? "yes" : "no", c.steps(), id);
    }
  };
  if (r.worst_size() > 0) {
    absl::StrAppendFormat(&out,
                          "\nthe %d worst scenarios (lowest score; equal "
                          "scores in canonical order; rank 1 = worst):\n",
                          r.worst_size());
    table(r.worst(), false);
  }
  if (r.has_hardest()) {
    const HardestCheck& h = r.hardest();
    absl::StrAppendFormat(
        &out,
        "\n%s: %d of %d scenarios are among the worst 1%% of the space (the "
        "%d lowest scores: score <= %d)\n",
        h.source(), h.in_worst1(), h.count(), h.worst1_size(),
        h.worst1_threshold());
    table(h.scenarios(), true);
  }
  if (r.has_members()) {
    const MembersCheck& m = r.members();
    absl::StrAppendFormat(
        &out,
        "\n%s: held %d of the worst 1%% (%d scenarios: score <= %d; %d "
        "distinct of %d rows): %.2f%%\n",
        m.source(), m.held(), m.worst1_scenarios(), m.worst1_threshold(),
        m.distinct(), m.rows(), 100 * m.share());
  }
  // A report without timing (a certify job's: its time is the job's) has
  // no time line.
  if (!r.has_timing()) return out;
  const CertifyTiming& t = r.timing();
  absl::StrAppendFormat(&out,
                        "\ntime             %.1fs on %d threads (enumeration "
                        "%.1fs, optima %.1fs from %s, agent %.1fs)\n",
                        t.total_seconds(), t.threads(), t.enumerate_seconds(),
                        t.optima_seconds(), t.optima_source(),
                        t.agent_seconds());
  return out;
}

}  // namespace scoe
