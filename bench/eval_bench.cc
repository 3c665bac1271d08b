// Greedy evaluation throughput: the lockstep engine (batch 500, one batched
// forward pass per step) against one episode at a time (EvaluateOne, forward
// batch 1), on the same 500 valid scenarios of the default layout with the
// same default-size network. Models: untrained, briefly trained (a few
// hundred episodes), or the weights of a saved model file ($SCOE_MODEL, a
// binary scoe.Model such as a results directory's model.pb).
//
// Each benchmark reports episodes/s ("episodes_per_s"); the lockstep ones
// also report "x_one_at_a_time", the ratio to the one-at-a-time baseline with
// loop detection measured in the same run (target >= 20), and
// "x_one_no_loops", the ratio to one at a time stepped to the end.
//   ./build/bench/eval_bench --benchmark_repetitions=3
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "absl/time/clock.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/eval/evaluation.h"
#include "common/eval/evaluator.h"
#include "common/learner/dqn.h"

namespace scoe {
namespace {

constexpr int kScenarios = 500;
constexpr int kTrainEpisodes = 300;

const std::vector<uint64_t>& Masks() {
  static const auto* masks =
      new std::vector<uint64_t>(TestSet(DefaultLayout(), 2024, kScenarios));
  return *masks;
}

nn::Network MustNetwork(const Model& m) {
  auto net = NetworkFromModel(m, DefaultLayout());
  if (!net.ok()) {
    std::fprintf(stderr, "eval_bench: %s\n",
                 std::string(net.status().message()).c_str());
    std::exit(1);
  }
  return *net;
}

// "untrained" or "trained" (SCOE_MODEL's weights if set, else a learner
// trained here for kTrainEpisodes on random scenarios).
nn::Network& Net(const std::string& which) {
  static auto* nets = new std::map<std::string, std::unique_ptr<nn::Network>>();
  auto it = nets->find(which);
  if (it != nets->end()) return *it->second;
  const FactoryLayout& l = DefaultLayout();
  std::unique_ptr<nn::Network> net;
  const char* path = std::getenv("SCOE_MODEL");
  if (which == "trained" && path != nullptr && *path != '\0') {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    Model m;
    if (!m.ParseFromString(ss.str())) {
      std::fprintf(stderr, "eval_bench: %s is not a scoe.Model\n", path);
      std::exit(1);
    }
    net = std::make_unique<nn::Network>(MustNetwork(m));
    std::fprintf(stderr, "eval_bench: trained model from %s (%lld episodes)\n",
                 path, static_cast<long long>(m.episodes()));
  } else {
    auto learner = DqnLearner::Create(DqnConfig(), l, 1);
    if (!learner.ok()) std::exit(1);
    if (which == "trained") {
      const absl::Time start = absl::Now();
      ScenarioSpace space(l);
      Rng rng(7);
      for (int i = 0; i < kTrainEpisodes; ++i)
        (*learner)->TrainEpisode(space.Sample(rng));
      std::fprintf(stderr, "eval_bench: trained %d episodes in %.1f s\n",
                   kTrainEpisodes, absl::ToDoubleSeconds(absl::Now() - start));
    }
    net = std::make_unique<nn::Network>(MustNetwork((*learner)->ExportModel()));
  }
  return *nets->emplace(which, std::move(net)).first->second;
}

// Episodes/s of the one-at-a-time baseline, per model and loop setting,
// measured once (the denominators of the ratios).
double BaselineRate(const std::string& which, bool loops) {
  static auto* rates = new std::map<std::pair<std::string, bool>, double>();
  auto it = rates->find({which, loops});
  if (it != rates->end()) return it->second;
  nn::Network& net = Net(which);
  const absl::Time start = absl::Now();
  for (uint64_t m : Masks()) {
    benchmark::DoNotOptimize(EvaluateOne(net, DefaultLayout(), m, loops));
  }
  const double rate = kScenarios / absl::ToDoubleSeconds(absl::Now() - start);
  (*rates)[{which, loops}] = rate;
  return rate;
}

void Report(benchmark::State& state, int64_t episodes) {
  state.counters["episodes_per_s"] = benchmark::Counter(
      static_cast<double>(episodes), benchmark::Counter::kIsRate);
  state.SetItemsProcessed(episodes);
}

void BM_Lockstep(benchmark::State& state, const std::string& which) {
  nn::Network& net = Net(which);
  const double baseline = BaselineRate(which, true);
  const double baseline_no_loops = BaselineRate(which, false);
  LockstepEvaluator eval(DefaultLayout(), kScenarios, /*loop_detection=*/true);
  std::vector<EpisodeOutcome> out;
  int64_t episodes = 0;
  const absl::Time start = absl::Now();
  for (auto _ : state) {
    eval.Evaluate(net, Masks(), &out);
    benchmark::DoNotOptimize(out.data());
    episodes += kScenarios;
  }
  const double rate = episodes / absl::ToDoubleSeconds(absl::Now() - start);
  Report(state, episodes);
  state.counters["x_one_at_a_time"] = rate / baseline;
  state.counters["x_one_no_loops"] = rate / baseline_no_loops;
  state.counters["loop_cut_fraction"] =
      static_cast<double>(eval.stats().loop_cuts) / eval.stats().episodes;
  state.counters["steps_per_episode"] =
      static_cast<double>(eval.stats().steps_simulated) / eval.stats().episodes;
}

void BM_OneAtATime(benchmark::State& state, const std::string& which,
                   bool loops) {
  nn::Network& net = Net(which);
  int64_t episodes = 0;
  for (auto _ : state) {
    for (uint64_t m : Masks()) {
      const EpisodeOutcome o = EvaluateOne(net, DefaultLayout(), m, loops);
      benchmark::DoNotOptimize(o);
    }
    episodes += kScenarios;
  }
  Report(state, episodes);
}

BENCHMARK_CAPTURE(BM_Lockstep, untrained, std::string("untrained"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneAtATime, untrained_loops, std::string("untrained"),
                  true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneAtATime, untrained_no_loops, std::string("untrained"),
                  false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_Lockstep, trained, std::string("trained"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneAtATime, trained_loops, std::string("trained"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_OneAtATime, trained_no_loops, std::string("trained"),
                  false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace scoe

BENCHMARK_MAIN();
