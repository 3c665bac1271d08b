// Local learning commands: `scoe train` (the random baseline's learner on
// random valid scenarios), `scoe eval` (a model's greedy agent on random
// valid scenarios, against the exact optimum) and `scoe version` (the
// identity of the network's arithmetic).
#include <chrono>
#include <cstdio>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli_common.h"
#include "common/base/text_proto.h"
#include "common/eval/evaluation.h"
#include "common/learner/dqn.h"
#include "common/nn/numerics.h"
#include "flags/cli_flags.h"

namespace scoe::cli {
namespace {

inline constexpr uint64_t kMaxSeed = std::numeric_limits<uint64_t>::max();

// Numeric flags are std::nullopt when not given; the defaults are applied
// where they are used.
struct TrainArgs {
  LayoutOptions layout;
  std::optional<int64_t> episodes;  // required
  std::optional<uint64_t> seed;     // default 1
  std::string out;
  std::string state_out;
  std::string preset = "standard";
  std::string config;
  std::optional<double> progress_seconds;  // default 5
  std::optional<int> threads;              // default 2
  std::optional<int64_t> save_every;       // default 0: only at the end
};

int RunTrain(const TrainArgs& a) {
  auto layout = a.layout.Load();
  if (!layout.ok()) return Fail(layout.status());
  const int64_t episodes = *a.episodes;
  const uint64_t seed = a.seed.value_or(1);
  const double progress_seconds = a.progress_seconds.value_or(5);
  auto config = DqnPreset(a.preset);
  if (!config.ok()) return Fail(config.status());
  if (!a.config.empty()) {
    DqnConfig overrides;
    if (auto s = ReadTextProto(a.config, &overrides); !s.ok()) return Fail(s);
    config->MergeFrom(overrides);
  }
  auto learner = DqnLearner::Create(*config, *layout, seed);
  if (!learner.ok()) return Fail(learner.status());
  DqnLearner& l = **learner;
  l.set_parallel(a.threads.value_or(2) == 2);
  ScenarioSpace space(*layout);
  Rng scenarios = Rng::Derive(seed, "train-scenarios");

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  auto last = start;
  int64_t last_actions = 0, last_grads = 0;
  std::deque<int> recent_scores;
  std::deque<bool> recent_success;
  int64_t recent_sum = 0, recent_succ = 0;
  auto print = [&](bool final) {
    const auto now = Clock::now();
    const double dt = std::chrono::duration<double>(now - last).count();
    const double total = std::chrono::duration<double>(now - start).count();
    std::printf(
        "%s episodes %lld/%lld  epsilon %.3f  mean return (last %zu) %.1f  "
        "success %.1f%%  env steps/s %.0f  gradient steps/s %.0f  elapsed "
        "%.0fs\n",
        final ? "done:" : "train:", static_cast<long long>(l.episodes()),
        static_cast<long long>(episodes), l.epsilon(), recent_scores.size(),
        recent_scores.empty()
            ? 0.0
            : static_cast<double>(recent_sum) / recent_scores.size(),
        recent_scores.empty() ? 0.0
                              : 100.0 * recent_succ / recent_scores.size(),
        dt > 0 ? (l.actions() - last_actions) / dt : 0.0,
        dt > 0 ? (l.gradient_steps() - last_grads) / dt : 0.0, total);
    std::fflush(stdout);
    last = now;
    last_actions = l.actions();
    last_grads = l.gradient_steps();
  };
  for (int64_t e = 0; e < episodes; ++e) {
    const TrainEpisodeResult r = l.TrainEpisode(space.Sample(scenarios));
    recent_scores.push_back(r.score);
    recent_success.push_back(r.success);
    recent_sum += r.score;
    recent_succ += r.success;
    if (recent_scores.size() > 100) {
      recent_sum -= recent_scores.front();
      recent_succ -= recent_success.front();
      recent_scores.pop_front();
      recent_success.pop_front();
    }
    if (std::chrono::duration<double>(Clock::now() - last).count() >=
        progress_seconds) {
      print(false);
    }
    if (a.save_every && (e + 1) % *a.save_every == 0 && e + 1 < episodes) {
      const std::string path = absl::StrCat(a.out, ".", e + 1);
      if (auto s = WriteBinaryProto(path, l.ExportModel()); !s.ok())
        return Fail(s);
      std::printf("saved: %s after %.1fs\n", path.c_str(),
                  std::chrono::duration<double>(Clock::now() - start).count());
      std::fflush(stdout);
    }
  }
  l.set_model_version(1);
  print(true);
  if (auto s = WriteBinaryProto(a.out, l.ExportModel()); !s.ok())
    return Fail(s);
  LearnerState state;
  l.SaveState(&state);
  const std::string state_path =
      a.state_out.empty() ? a.out + ".learner" : a.state_out;
  if (auto s = WriteBinaryProto(state_path, state); !s.ok()) return Fail(s);
  std::printf("model: %s\nlearner state: %s (%zu bytes)\n", a.out.c_str(),
              state_path.c_str(), state.ByteSizeLong());
  return 0;
}

struct EvalArgs {
  ModelOptions agent;
  std::optional<int> count;      // default 1000
  std::optional<uint64_t> seed;  // default 1
  bool json = false;
  std::optional<int> batch;  // default 500
};

int RunEval(const EvalArgs& a) {
  auto loaded = a.agent.Load();
  if (!loaded.ok()) return Fail(loaded.status());
  const Model& model = *loaded;
  auto layout = LayoutFromProto(model.layout());
  if (!layout.ok()) return Fail(layout.status());
  const int count = a.count.value_or(1000);
  const uint64_t seed = a.seed.value_or(1);
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) return Fail(net.status());
  const std::vector<uint64_t> test = TestSet(*layout, seed, count);
  auto optimum = OptimalScores(*layout, test);
  if (!optimum.ok()) return Fail(optimum.status());
  const auto start = std::chrono::steady_clock::now();
  const TestResult r =
      EvaluateTestSet(*layout, *net, test, *optimum, a.batch.value_or(500));
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  if (a.json) {
    std::printf(
        "{\"scenarios\": %d, \"mean_score\": %.3f, \"success_rate\": %.4f, "
        "\"mean_optimality_gap\": %.3f, \"mean_optimal_score\": %.3f, "
        "\"seconds\": %.3f}\n",
        count, r.mean_score, r.success_rate, r.mean_gap, r.mean_optimum, secs);
  } else {
    std::printf("model           %s (version %lld, %lld training episodes)\n",
                a.agent.path().c_str(), static_cast<long long>(model.version()),
                static_cast<long long>(model.episodes()));
    std::printf("scenarios       %d (seed %llu)\n", count,
                static_cast<unsigned long long>(seed));
    std::printf("mean score      %.1f\n", r.mean_score);
    std::printf("success rate    %.1f%%\n", 100 * r.success_rate);
    std::printf("optimality gap  %.1f (mean optimum %.1f)\n", r.mean_gap,
                r.mean_optimum);
    std::printf("time            %.2fs\n", secs);
  }
  return 0;
}

}  // namespace

void AddLearnCommands(CLI::App& app) {
  {
    auto a = std::make_shared<TrainArgs>();
    auto* cmd = app.add_subcommand("train",
                                   "Train a DQN on random valid scenarios (the "
                                   "random baseline's learner)");
    a->layout.Add(cmd);
    flags::AddNumber<int64_t>(cmd, "--episodes", &a->episodes, 1, 100000000,
                              "Training episodes, 1..100000000")
        ->required();
    flags::AddNumber<uint64_t>(
        cmd, "--seed", &a->seed, 0, kMaxSeed,
        "Random seed (weights, exploration, scenarios), 0..2^64-1 (default 1)");
    cmd->add_option("--out", a->out,
                    "Where to write the model (binary scoe.Model)")
        ->required();
    cmd->add_option(
        "--state-out", a->state_out,
        "Where to write the learner state (default: <out>.learner)");
    cmd->add_option("--preset", a->preset,
                    "Learner preset: paper, standard (default) or fast");
    cmd->add_option("--config", a->config,
                    "DqnConfig textproto whose fields override the preset");
    flags::AddNumber(cmd, "--progress-seconds", &a->progress_seconds, 0.0,
                     86400.0,
                     "Seconds between progress lines, 0..86400 (default 5; 0: "
                     "a line after every episode)");
    flags::AddNumber(cmd, "--threads", &a->threads, 1, 2,
                     "1, or 2 (default): the target network's forward pass on "
                     "a second core; results are identical");
    flags::AddNumber<int64_t>(
        cmd, "--save-every", &a->save_every, 1, 1000000000,
        "Also write the model every this many episodes, to <out>.<episodes> "
        "(1..1000000000; default: only at the end)");
    SetRunner(cmd, [a]() { return RunTrain(*a); });
  }
  {
    auto a = std::make_shared<EvalArgs>();
    auto* cmd = app.add_subcommand(
        "eval", "Evaluate a model's greedy agent on random valid scenarios");
    a->agent.Add(cmd);
    flags::AddNumber(cmd, "--count", &a->count, 1, 1000000,
                     "Scenarios, 1..1000000 (default 1000)");
    flags::AddNumber<uint64_t>(
        cmd, "--seed", &a->seed, 0, kMaxSeed,
        "Seed of the scenario set, 0..2^64-1 (default 1)");
    cmd->add_flag("--json", a->json, "One JSON object instead of a table");
    flags::AddNumber(cmd, "--batch", &a->batch, 1, 10000,
                     "Episodes stepped in lockstep, 1..10000 (default 500)");
    SetRunner(cmd, [a]() { return RunEval(*a); });
  }
  {
    auto* cmd = app.add_subcommand(
        "version",
        "Print this binary's numerics fingerprint and kernel path (what "
        "scoe-server pins a job to; see docs/distributed.md)");
    SetRunner(cmd, []() {
      std::printf("scoe %s\n", nn::NumericsDescription().c_str());
      return 0;
    });
  }
  AddSuiteCommands(app);
}

}  // namespace scoe::cli
