// Throughput of the smart factory domain on one core: environment steps per
// second (with and without writing the observation) and exact solves per
// second. Not a test; run
//   ./build/bench/domain_bench --benchmark_repetitions=5
//     --benchmark_report_aggregates_only=true
// Targets (issue): >= 30M steps/s bare, >= 10M with the observation, >= 2,000
// solves/s.
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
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

BENCHMARK(BM_EnvStep)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EnvStepWithObservation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Solve)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace scoe

BENCHMARK_MAIN();
