// Local domain commands: scenario sample/check/count/id/get, solve, replay
// (of actions or of a model's greedy episode), render.
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/cli_common.h"
#include "common/domain/render.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"
#include "common/eval/episode_trace.h"
#include "common/learner/dqn.h"
#include "flags/cli_flags.h"

namespace scoe::cli {
namespace {

struct ScenarioArgs {
  LayoutOptions layout;
  std::string scenario;
};

// Loads the layout and parses --scenario; on failure prints and sets `code`.
bool Prepare(const ScenarioArgs& a, FactoryLayout* layout, Scenario* s,
             int* code) {
  auto l = a.layout.Load();
  if (!l.ok()) {
    *code = Fail(l.status());
    return false;
  }
  *layout = *l;
  auto parsed = ParseScenario(*layout, a.scenario);
  if (!parsed.ok()) {
    *code = Fail(parsed.status());
    return false;
  }
  *s = *parsed;
  return true;
}

// Adds `name` under `parent` with --layout and a required --scenario; the
// command runs `body` on the parsed layout and scenario.
void AddScenarioCommand(
    CLI::App* parent, const std::string& name, const std::string& help,
    std::function<int(const FactoryLayout&, const Scenario&)> body) {
  auto* cmd = parent->add_subcommand(name, help);
  auto a = std::make_shared<ScenarioArgs>();
  a->layout.Add(cmd, false);
  cmd->add_option("--scenario", a->scenario, "\"x,y;x,y;x,y;x,y\"")->required();
  SetRunner(cmd, [a, body]() {
    FactoryLayout layout;
    Scenario s;
    int code;
    if (!Prepare(*a, &layout, &s, &code)) return code;
    return body(layout, s);
  });
}

}  // namespace

void AddDomainCommands(CLI::App& app) {
  CLI::App* scenario = app.add_subcommand(
      "scenario", "Sample, check, count and number scenarios");
  scenario->require_subcommand(1);

  {
    auto* cmd = scenario->add_subcommand(
        "sample", "Print valid scenarios, one per line, canonical form");
    struct SampleArgs {
      LayoutOptions layout;
      std::optional<uint64_t> seed;  // required
      std::optional<int64_t> count;  // required
    };
    auto opts = std::make_shared<SampleArgs>();
    opts->layout.Add(cmd, false);
    flags::AddNumber<uint64_t>(cmd, "--seed", &opts->seed, 0,
                               std::numeric_limits<uint64_t>::max(),
                               "Random seed, 0..2^64-1")
        ->required();
    flags::AddNumber<int64_t>(cmd, "--count", &opts->count, 1, 10000000,
                              "How many, 1..10000000")
        ->required();
    SetRunner(cmd, [opts]() {
      auto layout = opts->layout.Load();
      if (!layout.ok()) return Fail(layout.status());
      const int64_t count = *opts->count;
      ScenarioSpace space(*layout);
      Rng rng = Rng::Derive(*opts->seed, "scenario-sample");
      std::string out;
      for (int64_t i = 0; i < count; ++i) {
        absl::StrAppend(&out, FormatScenario(*layout, space.Sample(rng)), "\n");
        if (out.size() > (1 << 16)) {
          std::fputs(out.c_str(), stdout);
          out.clear();
        }
      }
      std::fputs(out.c_str(), stdout);
      return 0;
    });
  }
  AddScenarioCommand(scenario, "check",
                     "Print 'valid' (exit 0) or 'invalid: <reason>' (exit 1)",
                     [](const FactoryLayout& layout, const Scenario& s) {
                       const absl::Status st = ScenarioSpace(layout).Check(s);
                       if (st.ok()) {
                         std::printf("valid\n");
                         return 0;
                       }
                       std::printf("invalid: %s\n",
                                   std::string(st.message()).c_str());
                       return kExitNo;
                     });
  {
    auto* cmd = scenario->add_subcommand(
        "count", "Print the number of valid scenarios of the layout");
    auto opts = std::make_shared<LayoutOptions>();
    opts->Add(cmd, false);
    SetRunner(cmd, [opts]() {
      auto layout = opts->Load();
      if (!layout.ok()) return Fail(layout.status());
      std::printf("%lld\n",
                  static_cast<long long>(ScenarioSpace(*layout).CountValid()));
      return 0;
    });
  }
  AddScenarioCommand(
      scenario, "id",
      "Print a valid scenario's id, its index in the layout's canonical "
      "enumeration (an invalid scenario: exit 1)",
      [](const FactoryLayout& layout, const Scenario& s) {
        // Parsed, so its cells lie on the grid: an invalid scenario is a
        // "no" (exit 1, as `scenario check`), not a usage error.
        if (const absl::Status st = ScenarioSpace(layout).Check(s); !st.ok()) {
          std::fprintf(stderr, "scoe: invalid: scenario \"%s\" has no id: %s\n",
                       FormatScenario(layout, s.Canonical()).c_str(),
                       std::string(st.message()).c_str());
          return kExitNo;
        }
        auto index = ScenarioIndex::Build(layout);
        if (!index.ok()) return Fail(index.status());
        auto id = index->IdOf(s);
        if (!id.ok()) return Fail(id.status());
        std::printf("%lld\n", static_cast<long long>(*id));
        return 0;
      });
  {
    auto* cmd = scenario->add_subcommand(
        "get",
        "Print the scenario with an id (see `scenario id`), canonical form");
    struct GetArgs {
      LayoutOptions layout;
      std::optional<int64_t> id;  // required
    };
    auto opts = std::make_shared<GetArgs>();
    opts->layout.Add(cmd, false);
    flags::AddNumber<int64_t>(
        cmd, "--id", &opts->id, 0, std::numeric_limits<int64_t>::max(),
        "Scenario id, 0..2^63-1; the layout's count bounds it further "
        "(0..229764 for the default layout)")
        ->required();
    SetRunner(cmd, [opts]() {
      auto layout = opts->layout.Load();
      if (!layout.ok()) return Fail(layout.status());
      auto index = ScenarioIndex::Build(*layout);
      if (!index.ok()) return Fail(index.status());
      auto mask = index->MaskOf(*opts->id);
      if (!mask.ok()) return Fail(mask.status());
      std::printf("%s\n",
                  FormatScenario(*layout, ScenarioFromMask(*mask)).c_str());
      return 0;
    });
  }
  {
    auto* cmd = app.add_subcommand(
        "solve", "Optimal score, moves and plan of a scenario, as JSON");
    auto a = std::make_shared<ScenarioArgs>();
    a->layout.Add(cmd);
    cmd->add_option("--scenario", a->scenario, "\"x,y;x,y;x,y;x,y\"")
        ->required();
    SetRunner(cmd, [a]() {
      FactoryLayout layout;
      Scenario s;
      int code;
      if (!Prepare(*a, &layout, &s, &code)) return code;
      Solver solver(layout);
      auto sol = solver.Solve(s);
      if (!sol.ok()) {
        std::fprintf(stderr, "scoe: %s: %s\n",
                     absl::IsInvalidArgument(sol.status()) ? "invalid scenario"
                                                           : "unsolvable",
                     std::string(sol.status().message()).c_str());
        return kExitNo;
      }
      std::printf("{\"score\": %d, \"moves\": %d, \"plan\": \"%s\"}\n",
                  sol->score, sol->moves, FormatPlan(sol->plan).c_str());
      return 0;
    });
  }
  {
    auto* cmd = app.add_subcommand(
        "replay",
        "Step a scenario through a list of actions, or through a model's "
        "greedy episode, one JSON object per step");
    auto a = std::make_shared<ScenarioArgs>();
    auto actions_text = std::make_shared<std::string>();
    auto agent = std::make_shared<ModelOptions>();
    a->layout.Add(cmd);
    cmd->add_option("--scenario", a->scenario, "\"x,y;x,y;x,y;x,y\"")
        ->required();
    auto* actions_opt = cmd->add_option("--actions", *actions_text,
                                        "Comma-separated N,E,S,W,P,D");
    agent->Add(cmd, /*required=*/false);
    SetRunner(cmd, [a, actions_text, agent, actions_opt]() {
      if (actions_opt->count() == 0 && !agent->given()) {
        return Fail(absl::InvalidArgumentError(
            "replay needs --actions, --model or --onnx"));
      }
      if (actions_opt->count() > 0 && agent->given()) {
        return Fail(absl::InvalidArgumentError(
            "replay takes --actions or a model (--model, --onnx), not both"));
      }
      // A model plays on its own layout unless --layout names one (an ONNX
      // file without a stored layout: the shipped one).
      std::optional<Model> model;
      ScenarioArgs args = *a;
      if (agent->given() && args.layout.layout_path.empty()) {
        auto loaded = agent->Load();
        if (!loaded.ok()) return Fail(loaded.status());
        model = std::move(*loaded);
      }
      FactoryLayout layout;
      Scenario s;
      int code;
      if (model.has_value()) {
        auto own = LayoutFromProto(model->layout());
        if (!own.ok()) {
          return Fail(absl::InvalidArgumentError(
              absl::StrCat("model '", agent->path(),
                           "': its layout: ", own.status().message())));
        }
        layout = std::move(*own);
        if (args.layout.max_steps.has_value()) {
          if (auto st = SetMaxSteps(*args.layout.max_steps, &layout); !st.ok())
            return Fail(st);
        }
        auto parsed = ParseScenario(layout, args.scenario);
        if (!parsed.ok()) return Fail(parsed.status());
        s = *parsed;
      } else if (!Prepare(args, &layout, &s, &code)) {
        return code;
      }
      if (auto st = ScenarioSpace(layout).Check(s); !st.ok()) {
        std::fprintf(stderr, "scoe: invalid scenario: %s\n",
                     std::string(st.message()).c_str());
        return kExitNo;
      }
      std::vector<int> actions;
      std::optional<EpisodeTrace> greedy;
      if (agent->given()) {
        // The model's greedy episode as the evaluator plays it (loop cut
        // included); its actions are then stepped and printed as a list.
        if (!model.has_value()) {
          auto loaded = agent->Load(&layout);
          if (!loaded.ok()) return Fail(loaded.status());
          model = std::move(*loaded);
        }
        auto net = NetworkFromModel(*model, layout);
        if (!net.ok()) {
          return Fail(absl::InvalidArgumentError(absl::StrCat(
              "model '", agent->path(), "': ", net.status().message())));
        }
        greedy = TraceGreedy(*net, layout, s.Mask());
        actions = greedy->actions;
      } else {
        auto parsed = ParsePlan(*actions_text);
        if (!parsed.ok()) return Fail(parsed.status());
        actions = std::move(*parsed);
      }
      const Factory factory(layout, s);
      FactoryState state = factory.Initial();
      int score = 0;
      bool done = false, success = false;
      for (size_t i = 0; i < actions.size(); ++i) {
        if (done) {
          std::fflush(stdout);
          return Fail(absl::InvalidArgumentError(absl::StrCat(
              "action ", i + 1, " (",
              std::string(1, kActionLetters[actions[i]]),
              ") comes after the episode ended at step ", state.t)));
        }
        const StepResult r = factory.Step(state, actions[i]);
        score += static_cast<int>(r.reward);
        done = r.done;
        success = r.success;
        std::printf(
            "{\"t\": %d, \"action\": \"%c\", \"reward\": %d, \"agent\": [%d, "
            "%d], "
            "\"carrying\": %d, \"done\": %s}\n",
            state.t, kActionLetters[actions[i]], static_cast<int>(r.reward),
            layout.CellX(state.agent), layout.CellY(state.agent), state.carried,
            done ? "true" : "false");
      }
      if (greedy.has_value() && greedy->looped) {
        // The evaluator finishes a loop in closed form: the score of
        // repeating it up to max_steps.
        std::printf(
            "{\"score\": %d, \"success\": %s, \"steps\": %d, \"looped\": "
            "true, \"loop_start\": %d}\n",
            greedy->score, greedy->success ? "true" : "false", greedy->steps,
            greedy->loop_start);
        return 0;
      }
      std::printf("{\"score\": %d, \"success\": %s, \"steps\": %d}\n", score,
                  success ? "true" : "false", state.t);
      return 0;
    });
  }
  {
    auto* cmd = app.add_subcommand(
        "render", "ASCII (or SVG) picture of a scenario's grid");
    auto a = std::make_shared<ScenarioArgs>();
    auto svg = std::make_shared<bool>(false);
    a->layout.Add(cmd, false);
    cmd->add_option("--scenario", a->scenario, "\"x,y;x,y;x,y;x,y\"")
        ->required();
    cmd->add_flag("--svg", *svg, "Print the grid as SVG (the Lab's drawing)");
    SetRunner(cmd, [a, svg]() {
      FactoryLayout layout;
      Scenario s;
      int code;
      if (!Prepare(*a, &layout, &s, &code)) return code;
      const Factory factory(layout, s);
      const FactoryState initial = factory.Initial();
      std::fputs((*svg ? RenderSvg(factory, initial) : Render(factory, initial))
                     .c_str(),
                 stdout);
      if (auto st = ScenarioSpace(layout).Check(s); !st.ok()) {
        // After an SVG picture, on stderr: stdout stays one SVG document.
        std::fprintf(*svg ? stderr : stdout, "invalid: %s\n",
                     std::string(st.message()).c_str());
        return kExitNo;
      }
      return 0;
    });
  }
}

}  // namespace scoe::cli
