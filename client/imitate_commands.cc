// `scoe imitate`: behaviour cloning of the exact planner into the agent's
// network on one half of the sealed split (common/imitation/imitation.h),
// written as a model `scoe certify` takes; `scoe certify-split`: a model's
// whole-space certification reported for the whole space and each half of
// the split (the per-half figures certify itself does not give).
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli_common.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario_index.h"
#include "common/eval/certify.h"
#include "common/eval/certify_units.h"
#include "common/eval/optima_cache.h"
#include "common/imitation/imitation.h"
#include "common/imitation/scenario_split.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "flags/cli_flags.h"
#include "google/protobuf/util/json_util.h"

namespace scoe::cli {
namespace {

struct ImitateArgs {
  LayoutOptions layout;
  std::string out;
  std::string preset = "fast";
  std::string config;
  std::string half = "training";
  std::optional<uint64_t> seed;
  std::optional<int> scenarios, dagger_rounds, dagger_scenarios, batch;
  std::optional<int64_t> steps, dagger_steps;
  std::optional<double> learning_rate, final_learning_rate;
};

int RunImitate(const ImitateArgs& a) {
  auto layout = a.layout.Load();
  if (!layout.ok()) return Fail(layout.status());
  auto half = ParseHalfSelection(a.half);
  if (!half.ok()) return Fail(half.status());
  if (*half == HalfSelection::kSealed) {
    return Fail(absl::InvalidArgumentError(
        "--half: 'sealed' (allowed: training, all; the sealed half is kept "
        "for testing)"));
  }
  auto preset = DqnPreset(a.preset);
  if (!preset.ok()) return Fail(preset.status());
  if (!a.config.empty()) {
    DqnConfig overrides;
    if (auto s = ReadTextProto(a.config, &overrides); !s.ok()) return Fail(s);
    preset->MergeFrom(overrides);
  }
  ImitationOptions o;
  o.half = *half;
  o.network = preset->network();
  if (a.seed) o.seed = *a.seed;
  if (a.scenarios) o.scenarios = *a.scenarios;
  if (a.steps) o.steps = *a.steps;
  if (a.dagger_rounds) o.dagger_rounds = *a.dagger_rounds;
  if (a.dagger_scenarios) o.dagger_scenarios = *a.dagger_scenarios;
  if (a.dagger_steps) o.dagger_steps = *a.dagger_steps;
  if (a.batch) o.batch = *a.batch;
  if (a.learning_rate) o.learning_rate = *a.learning_rate;
  if (a.final_learning_rate) o.final_learning_rate = *a.final_learning_rate;
  std::printf(
      "round rolled_out successes optimal added_states data_size mean_loss "
      "train_accuracy seconds\n");
  auto result = TrainImitation(*layout, o, [](const ImitationRound& r) {
    std::printf("%d %lld %lld %lld %lld %lld %.5f %.5f %.1f\n", r.round,
                static_cast<long long>(r.rolled_out),
                static_cast<long long>(r.successes),
                static_cast<long long>(r.optimal),
                static_cast<long long>(r.added_states),
                static_cast<long long>(r.data_size), r.mean_loss,
                r.train_accuracy, r.seconds);
    std::fflush(stdout);
  });
  if (!result.ok()) return Fail(result.status());
  if (auto s = WriteBinaryProto(a.out, result->model); !s.ok()) return Fail(s);
  std::printf("model: %s\n", a.out.c_str());
  return 0;
}

struct CertifySplitArgs {
  ModelOptions agent;
  bool json = false;
  std::optional<int> threads;
  std::optional<int> batch;
  std::optional<int> worst;
};

int RunCertifySplit(const CertifySplitArgs& a) {
  auto model = a.agent.Load();
  if (!model.ok()) return Fail(model.status());
  auto layout = LayoutFromProto(model->layout());
  if (!layout.ok()) return Fail(layout.status());
  auto net = NetworkFromModel(*model, *layout);
  if (!net.ok()) return Fail(net.status());
  const int threads = a.threads.value_or(
      std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  auto masks = EnumerateWholeSpace(*layout);
  if (!masks.ok()) return Fail(masks.status());
  const ScenarioIndex index = ScenarioIndex::FromEnumeration(*layout, *masks);
  // The optima from certify's cache when it checks out, else the planner.
  const std::string dir = DefaultCacheDir();
  auto optima = dir.empty() ? absl::NotFoundError("no cache directory")
                            : LoadOptimaCache(OptimaCachePath(dir, *layout),
                                              *layout, *masks);
  if (!optima.ok()) optima = SolveAll(*layout, *masks, threads, nullptr);
  if (!optima.ok()) return Fail(optima.status());
  const std::vector<EpisodeOutcome> outcomes = EvaluateAll(
      *layout, *net, *masks, threads, a.batch.value_or(500), nullptr);
  std::string json = "{\n";
  for (HalfSelection half : {HalfSelection::kAll, HalfSelection::kTraining,
                             HalfSelection::kSealed}) {
    std::vector<uint64_t> m;
    std::vector<int> opt;
    std::vector<EpisodeOutcome> out;
    for (size_t i = 0; i < masks->size(); ++i) {
      if (!InSelection(half, (*masks)[i])) continue;
      m.push_back((*masks)[i]);
      opt.push_back((*optima)[i]);
      out.push_back(outcomes[i]);
    }
    CertifyReport report =
        BuildReport(*layout, m, opt, out, a.worst.value_or(10), &index);
    report.set_model(a.agent.path());
    report.set_model_version(model->version());
    report.set_model_episodes(model->episodes());
    if (a.json) {
      google::protobuf::util::JsonPrintOptions options;
      options.always_print_primitive_fields = true;
      options.preserve_proto_field_names = true;
      std::string text;
      if (auto s = google::protobuf::util::MessageToJsonString(report, &text,
                                                               options);
          !s.ok()) {
        return Fail(absl::InternalError(s.ToString()));
      }
      absl::StrAppend(&json, half == HalfSelection::kAll ? "" : ",\n", "\"",
                      SelectionName(half), "\": ", text);
    } else {
      std::printf("%-8s %7d scenarios  %7d successes  %6d failed  %.4f%%\n",
                  SelectionName(half).c_str(), report.scenarios(),
                  report.successes(), report.failed(),
                  100.0 * report.success_rate());
    }
  }
  if (a.json) std::printf("%s\n}\n", json.c_str());
  return 0;
}

}  // namespace

void AddImitateCommands(CLI::App& app) {
  {
    auto a = std::make_shared<ImitateArgs>();
    auto* cmd = app.add_subcommand(
        "imitate",
        "Train the agent's network by supervised learning on the exact "
        "planner's optimal actions (its trajectories, then DAgger rounds), "
        "on one half of the sealed split; writes a model `scoe certify` "
        "takes");
    a->layout.Add(cmd);
    cmd->add_option("--out", a->out, "Where to write the model (scoe.Model)")
        ->required();
    cmd->add_option("--preset", a->preset,
                    "Learner preset whose network is trained: paper, "
                    "standard or fast (default; all share one network)");
    cmd->add_option("--config", a->config,
                    "DqnConfig textproto whose network overrides the "
                    "preset's (its other fields are not used)");
    cmd->add_option("--half", a->half,
                    "Scenarios trained on: training (default: the half whose "
                    "split hash is even) or all");
    flags::AddNumber<uint64_t>(cmd, "--seed", &a->seed, 0,
                               std::numeric_limits<uint64_t>::max(),
                               "Seed (weights, scenario order, minibatches), "
                               "0..2^64-1 (default 1)");
    flags::AddNumber(cmd, "--scenarios", &a->scenarios, 1, 10000000,
                     "Scenarios whose optimal trajectories seed the data, "
                     "1..10000000 (default 20000)");
    flags::AddNumber<int64_t>(cmd, "--steps", &a->steps, 0, 10000000000,
                              "Gradient steps on them, 0..1e10 (default "
                              "20000)");
    flags::AddNumber(cmd, "--dagger-rounds", &a->dagger_rounds, 0, 1000,
                     "DAgger rounds, 0..1000 (default 4)");
    flags::AddNumber(cmd, "--dagger-scenarios", &a->dagger_scenarios, 1,
                     10000000,
                     "Fresh scenarios the policy is rolled out on per round, "
                     "1..10000000 (default 20000)");
    flags::AddNumber<int64_t>(cmd, "--dagger-steps", &a->dagger_steps, 0,
                              10000000000,
                              "Gradient steps per round, 0..1e10 (default "
                              "10000)");
    flags::AddNumber(cmd, "--batch", &a->batch, 1, 4096,
                     "Minibatch size, 1..4096 (default 64)");
    flags::AddNumber(cmd, "--learning-rate", &a->learning_rate, 1e-8, 1.0,
                     "Adam learning rate, 1e-8..1 (default 0.001)");
    flags::AddNumber(cmd, "--final-learning-rate", &a->final_learning_rate,
                     1e-8, 1.0,
                     "The last DAgger round's learning rate, 1e-8..1; the "
                     "rounds between decay geometrically (default: "
                     "--learning-rate throughout)");
    SetRunner(cmd, [a]() { return RunImitate(*a); });
  }
  {
    auto a = std::make_shared<CertifySplitArgs>();
    auto* cmd = app.add_subcommand(
        "certify-split",
        "Certify a model on every valid scenario and report the whole space, "
        "the training half and the sealed half of the split");
    a->agent.Add(cmd);
    cmd->add_flag("--json", a->json,
                  "One JSON object {all, training, sealed} of "
                  "scoe.CertifyReport instead of a table");
    flags::AddNumber(cmd, "--threads", &a->threads, 1, 1024,
                     "Worker threads, 1..1024 (default: all cores)");
    flags::AddNumber(cmd, "--batch", &a->batch, 1, 10000,
                     "Episodes stepped in lockstep per thread, 1..10000 "
                     "(default 500)");
    flags::AddNumber(cmd, "--worst", &a->worst, 0, 100000,
                     "Worst scenarios listed per report, 0..100000 "
                     "(default 10)");
    SetRunner(cmd, [a]() { return RunCertifySplit(*a); });
  }
}

}  // namespace scoe::cli
