// Throughput of the smart factory domain on one core: environment steps per
// second (with and without writing the observation) and exact solves per
// second; the cost of scenario ids (an enumeration of the default space, the
// index built on it, lookups both ways). Not a test; run
//   ./build/bench/domain_bench --benchmark_repetitions=5
//     --benchmark_report_aggregates_only=true
// Targets (issue): >= 30M steps/s bare, >= 10M with the observation, >= 2,000
// solves/s.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <utility>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"

namespace scoe {
namespace {

constexpr int kScenarios = 64;
constexpr int kActionsPerScenario = 1 << 14;

struct Workload {
  std::vector<Scenario> scenarios;
  std::vector<uint8_t> actions;  // kActionsPerScenario per scenario
};

// Random but pre-generated, so the generator is not measured.
const Workload& GetWorkload() {
  static const Workload* const w = [] {
    auto* w = new Workload;
    const FactoryLayout& layout = DefaultLayout();
    ScenarioSpace space(layout);
    Rng rng = Rng::Derive(7, "domain-bench");
    for (int i = 0; i < kScenarios; ++i)
      w->scenarios.push_back(space.Sample(rng));
    w->actions.resize(kScenarios * kActionsPerScenario);
    for (auto& a : w->actions)
      a = static_cast<uint8_t>(rng.Uniform(kNumActions));
    return w;
  }();
  return *w;
}

// Steps SmartFactoryEnv through the Environment interface, resetting on done.
void RunSteps(benchmark::State& state, bool observe) {
  const Workload& w = GetWorkload();
  const FactoryLayout& layout = DefaultLayout();
  std::vector<SmartFactoryEnv> envs;
  envs.reserve(kScenarios);
  for (const Scenario& s : w.scenarios) envs.emplace_back(layout, s);
  std::vector<float> obs(envs[0].observation_size());
  int64_t steps = 0;
  float total = 0;
  for (auto _ : state) {
    for (int e = 0; e < kScenarios; ++e) {
      Environment& env = envs[e];
      const uint8_t* a = &w.actions[e * kActionsPerScenario];
      for (int i = 0; i < kActionsPerScenario; ++i) {
        const StepResult r = env.Step(a[i]);
        total += r.reward;
        if (observe) env.WriteObservation(absl::MakeSpan(obs));
        if (r.done) env.Reset();
      }
    }
    steps += int64_t{kScenarios} * kActionsPerScenario;
    benchmark::DoNotOptimize(obs.data());
    benchmark::ClobberMemory();
  }
  benchmark::DoNotOptimize(total);
  state.counters["steps/s"] = benchmark::Counter(static_cast<double>(steps),
                                                 benchmark::Counter::kIsRate);
}

void BM_EnvStep(benchmark::State& state) { RunSteps(state, false); }
void BM_EnvStepWithObservation(benchmark::State& state) {
  RunSteps(state, true);
}

void BM_Solve(benchmark::State& state) {
  const FactoryLayout& layout = DefaultLayout();
  ScenarioSpace space(layout);
  Rng rng = Rng::Derive(11, "domain-bench-solve");
  std::vector<Scenario> scenarios;
  for (int i = 0; i < 256; ++i) scenarios.push_back(space.Sample(rng));
  Solver solver(layout);
  int64_t solved = 0;
  int64_t score = 0;
  for (auto _ : state) {
    for (const Scenario& s : scenarios) {
      auto sol = solver.Solve(s);
      if (!sol.ok()) {
        state.SkipWithError("a sampled scenario has no plan");
        return;
      }
      score += sol->score;
    }
    solved += static_cast<int64_t>(scenarios.size());
  }
  benchmark::DoNotOptimize(score);
  state.counters["solves/s"] = benchmark::Counter(static_cast<double>(solved),
                                                  benchmark::Counter::kIsRate);
}

// The canonical enumeration alone, then the id index (enumeration + map).
void BM_EnumerateMasks(benchmark::State& state) {
  const ScenarioSpace space(DefaultLayout());
  for (auto _ : state) benchmark::DoNotOptimize(space.EnumerateMasks());
}

void BM_ScenarioIndexBuild(benchmark::State& state) {
  for (auto _ : state) {
    auto index = ScenarioIndex::Build(DefaultLayout());
    if (!index.ok()) {
      state.SkipWithError("no index of the default layout");
      return;
    }
    benchmark::DoNotOptimize(index->count());
  }
}

// IdOf then MaskOf over every valid scenario, in a shuffled order.
void BM_ScenarioIdRoundTrip(benchmark::State& state) {
  const auto index = ScenarioIndex::Build(DefaultLayout());
  std::vector<uint64_t> masks = index->masks();
  Rng rng = Rng::Derive(12, "domain-bench-ids");
  for (size_t i = masks.size(); i > 1; --i) {
    std::swap(masks[i - 1], masks[rng.Uniform(i)]);
  }
  int64_t sum = 0;
  for (auto _ : state) {
    for (uint64_t m : masks) sum += *index->MaskOf(*index->IdOf(m)) & 1;
  }
  benchmark::DoNotOptimize(sum);
  state.counters["lookups/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * masks.size()),
                         benchmark::Counter::kIsRate);
}

BENCHMARK(BM_EnvStep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EnvStepWithObservation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Solve)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EnumerateMasks)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ScenarioIndexBuild)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ScenarioIdRoundTrip)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace scoe

BENCHMARK_MAIN();
