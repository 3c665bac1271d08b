// Local learning commands: `scoe train` (the random baseline's learner on
// random valid scenarios) and `scoe eval` (a model's greedy agent on random
// valid scenarios, against the exact optimum).
#include <chrono>
#include <cstdio>
#include <deque>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli_common.h"
#include "common/dqn.h"
#include "common/evaluation.h"
#include "common/text_proto.h"

namespace scoe::cli {
namespace {

struct TrainArgs {
  LayoutOptions layout;
  int64_t episodes = 0;
  uint64_t seed = 1;
  std::string out;
  std::string state_out;
  std::string preset = "standard";
  std::string config;
  double progress_seconds = 5;
  int threads = 2;
  int64_t save_every = 0;
};

int RunTrain(const TrainArgs& a) {
  auto layout = a.layout.Load();
  if (!layout.ok()) return Fail(layout.status());
  if (a.episodes < 1 || a.episodes > 100000000) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        "--episodes: ", a.episodes, " is not allowed (1 to 100000000)")));
  }
  auto config = DqnPreset(a.preset);
  if (!config.ok()) return Fail(config.status());
  if (!a.config.empty()) {
    auto text = ReadFile(a.config);
    if (!text.ok()) return Fail(text.status());
    DqnConfig overrides;
    if (auto s = ParseTextProto(*text, a.config, &overrides); !s.ok())
      return Fail(s);
    config->MergeFrom(overrides);
  }
  auto learner = DqnLearner::Create(*config, *layout, a.seed);
  if (!learner.ok()) return Fail(learner.status());
  DqnLearner& l = **learner;
  if (a.threads < 1 || a.threads > 2) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--threads: ", a.threads, " is not allowed (1 or 2)")));
  }
  l.set_parallel(a.threads == 2);
  if (a.save_every < 0) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        "--save-every: ", a.save_every, " is not allowed (0 or more)")));
  }
  ScenarioSpace space(*layout);
  Rng scenarios = Rng::Derive(a.seed, "train-scenarios");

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
        static_cast<long long>(a.episodes), l.epsilon(), recent_scores.size(),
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
  for (int64_t e = 0; e < a.episodes; ++e) {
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
        a.progress_seconds) {
      print(false);
    }
    if (a.save_every > 0 && (e + 1) % a.save_every == 0 && e + 1 < a.episodes) {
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
  std::string model;
  int count = 1000;
  uint64_t seed = 1;
  bool json = false;
  int batch = 500;
};

int RunEval(const EvalArgs& a) {
  Model model;
  if (auto s = ReadBinaryProto(a.model, &model); !s.ok()) return Fail(s);
  auto layout = LayoutFromProto(model.layout());
  if (!layout.ok()) return Fail(layout.status());
  if (a.count < 1 || a.count > 1000000) {
    return Fail(absl::InvalidArgumentError(
        absl::StrCat("--count: ", a.count, " is not allowed (1 to 1000000)")));
  }
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) return Fail(net.status());
  const std::vector<uint64_t> test = TestSet(*layout, a.seed, a.count);
  auto optimum = OptimalScores(*layout, test);
  if (!optimum.ok()) return Fail(optimum.status());
  const auto start = std::chrono::steady_clock::now();
  const TestResult r = EvaluateTestSet(*layout, *net, test, *optimum, a.batch);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
          .count();
  if (a.json) {
    std::printf(
        "{\"scenarios\": %d, \"mean_score\": %.3f, \"success_rate\": %.4f, "
        "\"mean_optimality_gap\": %.3f, \"mean_optimal_score\": %.3f, "
        "\"seconds\": %.3f}\n",
        a.count, r.mean_score, r.success_rate, r.mean_gap, r.mean_optimum,
        secs);
  } else {
    std::printf("model           %s (version %lld, %lld training episodes)\n",
                a.model.c_str(), static_cast<long long>(model.version()),
                static_cast<long long>(model.episodes()));
    std::printf("scenarios       %d (seed %llu)\n", a.count,
                static_cast<unsigned long long>(a.seed));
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
    cmd->add_option("--episodes", a->episodes, "Training episodes")->required();
    cmd->add_option("--seed", a->seed,
                    "Random seed (weights, exploration, scenarios)");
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
    cmd->add_option("--progress-seconds", a->progress_seconds,
                    "Seconds between progress lines");
    cmd->add_option("--save-every", a->save_every,
                    "Also write the model every this many episodes, to "
                    "<out>.<episodes> (0, the default: only at the end)");
    cmd->add_option("--threads", a->threads,
                    "1, or 2 (default): the target network's forward pass on a "
                    "second core; results are identical");
    SetRunner(cmd, [a]() { return RunTrain(*a); });
  }
  {
    auto a = std::make_shared<EvalArgs>();
    auto* cmd = app.add_subcommand(
        "eval", "Evaluate a model's greedy agent on random valid scenarios");
    cmd->add_option("--model", a->model, "Model file written by train or run")
        ->required();
    cmd->add_option("--count", a->count, "Scenarios (default 1000)");
    cmd->add_option("--seed", a->seed, "Seed of the scenario set (default 1)");
    cmd->add_flag("--json", a->json, "One JSON object instead of a table");
    cmd->add_option("--batch", a->batch,
                    "Episodes stepped in lockstep (default 500)");
    SetRunner(cmd, [a]() { return RunEval(*a); });
  }
  AddSuiteCommands(app);
}

}  // namespace scoe::cli
