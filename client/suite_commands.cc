// `scoe suite run`: any model (a scoe.Model or an ONNX file) against a scenario
// suite (a job's suite.textproto), with a pass/fail verdict per scenario and a
// JUnit report.
#include <cstdio>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/cli_common.h"
#include "common/base/text_proto.h"
#include "common/evolution/suite.h"

namespace scoe::cli {
namespace {

struct SuiteArgs {
  std::string suite;
  ModelOptions agent;
  std::string junit;
};

int RunSuiteCommand(const SuiteArgs& a) {
  TestSuite suite;
  if (auto s = ReadTextProto(a.suite, &suite); !s.ok()) return Fail(s);
  // An ONNX agent plays on the suite's layout.
  auto layout = LayoutFromProto(suite.layout());
  if (!layout.ok()) {
    return Fail(absl::InvalidArgumentError(absl::StrCat(
        "suite '", a.suite, "': its layout: ", layout.status().message())));
  }
  auto model = a.agent.Load(&*layout);
  if (!model.ok()) return Fail(model.status());
  if (!a.agent.onnx_path.empty()) *model->mutable_layout() = suite.layout();
  auto results = RunSuite(suite, *model);
  if (!results.ok()) return Fail(results.status());
  int passed = 0;
  for (const SuiteCaseResult& r : *results) {
    passed += r.outcome.success;
    std::printf("%-4s %-24s score %6d  optimum %5d  steps %3d\n",
                r.outcome.success ? "pass" : "FAIL", r.scenario.c_str(),
                r.outcome.score, r.optimum, r.outcome.steps);
  }
  std::printf("%d of %zu passed\n", passed, results->size());
  if (!a.junit.empty()) {
    if (auto s = WriteFileAtomic(a.junit, JUnitReport(suite, *results));
        !s.ok()) {
      return Fail(s);
    }
  }
  return passed == static_cast<int>(results->size()) ? 0 : kExitNo;
}

}  // namespace

void AddSuiteCommands(CLI::App& app) {
  CLI::App* suite =
      app.add_subcommand("suite", "Run a model against a scenario test suite");
  suite->require_subcommand(1);
  auto a = std::make_shared<SuiteArgs>();
  auto* cmd = suite->add_subcommand("run",
                                    "Play every scenario of a suite greedily; "
                                    "exit 0 if all pass, 1 otherwise");
  cmd->add_option("--suite", a->suite,
                  "suite.textproto (from scoe run/results)")
      ->required();
  a->agent.Add(cmd);
  cmd->add_option("--junit", a->junit, "Also write a JUnit XML report here");
  SetRunner(cmd, [a]() { return RunSuiteCommand(*a); });
}

}  // namespace scoe::cli
