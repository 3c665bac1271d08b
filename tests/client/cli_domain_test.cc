// End-to-end tests of the `scoe` domain commands: the real binary
// ($SCOE_BIN_DIR/client/scoe) run as a child process; stdout, stderr and the
// exit code of every command, including the error paths (exit 1 for a
// negative answer, 2 for malformed input).
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/domain/layout.h"
#include "common/domain/render.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/domain/smart_factory.h"
#include "common/domain/solver.h"
#include "tests/testing/cli_run.h"

namespace scoe {
namespace {

using cli_test::Binary;
using cli_test::Result;
using cli_test::RunScoe;
using cli_test::TempPath;
using cli_test::WriteFile;
using ::testing::HasSubstr;
using ::testing::StartsWith;

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines = absl::StrSplit(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  return lines;
}

constexpr char kScenario[] = "0,0;0,1;0,2;0,3";

TEST(CliDomainTest, BinaryExists) {
  ASSERT_EQ(access(Binary().c_str(), X_OK), 0) << Binary();
}

TEST(CliDomainTest, HelpOnEveryCommand) {
  for (std::vector<std::string> cmd : {std::vector<std::string>{},
                                       {"scenario"},
                                       {"scenario", "sample"},
                                       {"scenario", "check"},
                                       {"scenario", "count"},
                                       {"scenario", "id"},
                                       {"scenario", "get"},
                                       {"solve"},
                                       {"replay"},
                                       {"render"}}) {
    cmd.push_back("--help");
    const Result r = RunScoe(cmd);
    EXPECT_EQ(r.code, 0) << absl::StrJoin(cmd, " ");
    EXPECT_THAT(r.out, HasSubstr("Usage")) << absl::StrJoin(cmd, " ");
  }
  EXPECT_THAT(RunScoe({"solve", "--help"}).out, HasSubstr("--max-steps"));
  EXPECT_THAT(RunScoe({"replay", "--help"}).out, HasSubstr("--layout"));
}

TEST(CliDomainTest, UsageErrorsExit2) {
  EXPECT_EQ(RunScoe({}).code, 2);
  EXPECT_EQ(RunScoe({"scenario"}).code, 2);
  EXPECT_EQ(RunScoe({"solve"}).code, 2);  // --scenario is required
  EXPECT_EQ(RunScoe({"scenario", "sample", "--count", "3"}).code, 2);
  EXPECT_EQ(
      RunScoe({"scenario", "sample", "--seed", "-1", "--count", "3"}).code, 2);
  EXPECT_EQ(RunScoe({"scenario", "sample", "--seed", "1", "--count", "0"}).code,
            2);
  EXPECT_EQ(
      RunScoe({"solve", "--scenario", kScenario, "--max-steps", "0"}).code, 2);
  EXPECT_EQ(
      RunScoe({"solve", "--scenario", kScenario, "--max-steps", "x"}).code, 2);
  EXPECT_EQ(RunScoe({"nonsense"}).code, 2);
}

TEST(CliDomainTest, SampleIsValidCanonicalAndDeterministic) {
  const Result r =
      RunScoe({"scenario", "sample", "--seed", "7", "--count", "200"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const std::vector<std::string> lines = Lines(r.out);
  ASSERT_EQ(lines.size(), 200u);
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  for (const std::string& line : lines) {
    auto s = ParseScenario(l, line);
    ASSERT_TRUE(s.ok()) << line;
    EXPECT_TRUE(space.IsValid(*s)) << line;
    EXPECT_EQ(FormatScenario(l, s->Canonical()), line) << "not canonical";
  }
  EXPECT_EQ(
      RunScoe({"scenario", "sample", "--seed", "7", "--count", "200"}).out,
      r.out);
  EXPECT_NE(
      RunScoe({"scenario", "sample", "--seed", "8", "--count", "200"}).out,
      r.out);
  // A prefix of a longer run.
  EXPECT_THAT(
      RunScoe({"scenario", "sample", "--seed", "7", "--count", "300"}).out,
      StartsWith(r.out));
}

TEST(CliDomainTest, Check) {
  Result r = RunScoe({"scenario", "check", "--scenario", kScenario});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, "valid\n");
  struct Case {
    const char* scenario;
    const char* reason;
  };
  for (const Case& c :
       {Case{"0,0;3,4;0,2;0,3", "obstacle on workstation W2 at (3, 4)"},
        Case{"0,0;1,1;0,2;0,3", "obstacle on the agent's start (1, 1)"},
        Case{"0,0;4,4;0,2;4,4", "two obstacles on one cell (4, 4)"},
        Case{"0,4;0,6;1,5;6,7",
             "task cannot be finished: item I0's starting "
             "workstation W0 has no adjacent free cell "
             "reachable from the start"}}) {
    r = RunScoe({"scenario", "check", "--scenario", c.scenario});
    EXPECT_EQ(r.code, 1) << c.scenario;
    EXPECT_EQ(r.out, absl::StrCat("invalid: ", c.reason, "\n"));
  }
  // Genome order does not matter.
  EXPECT_EQ(RunScoe({"scenario", "check", "--scenario", "0,3;0,2;0,1;0,0"}).out,
            "valid\n");
}

TEST(CliDomainTest, MalformedScenarioExits2EverywhereAndNamesTheProblem) {
  for (const char* cmd : {"check", "id", "solve", "replay", "render"}) {
    std::vector<std::string> args;
    if (std::string(cmd) == "check" || std::string(cmd) == "id") {
      args.push_back("scenario");
    }
    args.push_back(cmd);
    for (const char* bad : {"1,2;3,4", "a,b;1,2;3,4;5,6", "9,9;1,2;3,4;5,6"}) {
      std::vector<std::string> a = args;
      a.insert(a.end(), {"--scenario", bad});
      if (std::string(cmd) == "replay") a.insert(a.end(), {"--actions", "N"});
      const Result r = RunScoe(a);
      EXPECT_EQ(r.code, 2) << cmd << " " << bad;
      EXPECT_THAT(r.err, HasSubstr(absl::StrCat("scenario \"", bad, "\"")));
      EXPECT_EQ(r.out, "");
    }
  }
}

TEST(CliDomainTest, Count) {
  const Result r = RunScoe({"scenario", "count"});
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, "229765\n");
}

TEST(CliDomainTest, ScenarioIdAndGet) {
  const FactoryLayout& l = DefaultLayout();
  auto index = ScenarioIndex::Build(l);
  ASSERT_TRUE(index.ok()) << index.status();
  // Both directions agree with the library, and with each other.
  Result r = RunScoe({"scenario", "id", "--scenario", kScenario});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const int64_t id = *index->IdOf(ParseScenario(l, kScenario)->Mask());
  EXPECT_EQ(r.out, absl::StrCat(id, "\n"));
  // Genome order does not matter.
  EXPECT_EQ(RunScoe({"scenario", "id", "--scenario", "0,3;0,2;0,1;0,0"}).out,
            r.out);
  r = RunScoe({"scenario", "get", "--id", absl::StrCat(id)});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out, absl::StrCat(kScenario, "\n"));
  // The ends of the range, and sampled scenarios there and back.
  EXPECT_EQ(RunScoe({"scenario", "get", "--id", "0"}).out,
            FormatScenario(l, ScenarioFromMask(index->masks().front())) + "\n");
  EXPECT_EQ(RunScoe({"scenario", "get", "--id=229764"}).out,
            FormatScenario(l, ScenarioFromMask(index->masks().back())) + "\n");
  const Result sample =
      RunScoe({"scenario", "sample", "--seed", "3", "--count", "5"});
  for (const std::string& line : Lines(sample.out)) {
    const Result i = RunScoe({"scenario", "id", "--scenario", line});
    ASSERT_EQ(i.code, 0) << line << ": " << i.err;
    std::string text = i.out;
    text.pop_back();
    EXPECT_EQ(RunScoe({"scenario", "get", "--id", text}).out, line + "\n");
  }

  // An invalid scenario has no id: exit 1, as `scenario check`.
  r = RunScoe({"scenario", "id", "--scenario", "0,0;1,1;0,2;0,3"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err,
            "scoe: invalid: scenario \"0,0;0,2;0,3;1,1\" has no id: obstacle "
            "on the agent's start (1, 1)\n");
  r = RunScoe({"scenario", "id", "--scenario", "0,4;0,6;1,5;6,7"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("task cannot be finished"));
  // Out of the layout's range: exit 2 naming the id and the range.
  r = RunScoe({"scenario", "get", "--id", "229765"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err,
            "scoe: scenario id 229765 is out of range: the layout's ids are "
            "0..229764 (229765 valid scenarios)\n");
  // Out of the flag's own range, or not a number, or missing.
  for (const char* bad : {"-1", "1.5", "ten", "9223372036854775808"}) {
    r = RunScoe({"scenario", "get", "--id", bad});
    EXPECT_EQ(r.code, 2) << bad;
    EXPECT_THAT(r.err, HasSubstr("--id: ")) << r.err;
    EXPECT_THAT(r.err, HasSubstr(bad)) << r.err;
    EXPECT_THAT(r.err, HasSubstr("allowed 0 to 9223372036854775807")) << r.err;
  }
  EXPECT_EQ(RunScoe({"scenario", "get"}).code, 2);
  EXPECT_EQ(RunScoe({"scenario", "id"}).code, 2);
}

constexpr char kTinyLayout[] =
    "rows: 2 cols: 5 start { x: 0 y: 2 } num_obstacles: 1\n"
    "workstations { type: \"A\" cell { x: 0 y: 0 } }\n"
    "workstations { type: \"B\" cell { x: 0 y: 4 } }\n"
    "items { start_workstation: 0 sequence: \"B\" }\n";

TEST(CliDomainTest, LayoutFile) {
  const std::string path = TempPath("tiny.textproto");
  WriteFile(path, kTinyLayout);
  // 7 free cells; none cuts the task off (A is also served from (1, 0)).
  EXPECT_EQ(RunScoe({"scenario", "count", "--layout", path}).out, "7\n");
  EXPECT_EQ(RunScoe({"solve", "--layout", path, "--scenario", "1,2"}).out,
            "{\"score\": 197, \"moves\": 3, \"plan\": \"W,P,E,E,D\"}\n");
  EXPECT_EQ(
      RunScoe({"scenario", "check", "--layout", path, "--scenario", "0,2"})
          .code,
      1);
  const Result sample = RunScoe(
      {"scenario", "sample", "--layout", path, "--seed", "1", "--count", "5"});
  EXPECT_EQ(sample.code, 0);
  EXPECT_EQ(Lines(sample.out).size(), 5u);
  // Ids number the layout's own space, cell by cell here (one obstacle):
  // (0, 1), (0, 3), (1, 0), (1, 1), ..., (1, 4).
  EXPECT_EQ(
      RunScoe({"scenario", "id", "--layout", path, "--scenario", "1,0"}).out,
      "2\n");
  EXPECT_EQ(RunScoe({"scenario", "get", "--layout", path, "--id", "6"}).out,
            "1,4\n");
  const Result r = RunScoe({"scenario", "get", "--layout", path, "--id", "7"});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("the layout's ids are 0..6"));
  unlink(path.c_str());
}

TEST(CliDomainTest, MissingOrMalformedLayoutExits2) {
  const std::string missing = TempPath("does_not_exist.textproto");
  for (std::vector<std::string> cmd :
       {std::vector<std::string>{"scenario", "count"},
        {"scenario", "sample", "--seed", "1", "--count", "1"},
        {"scenario", "check", "--scenario", kScenario},
        {"scenario", "id", "--scenario", kScenario},
        {"scenario", "get", "--id", "0"},
        {"solve", "--scenario", kScenario},
        {"replay", "--scenario", kScenario, "--actions", "N"},
        {"render", "--scenario", kScenario}}) {
    std::vector<std::string> a = cmd;
    a.insert(a.end(), {"--layout", missing});
    Result r = RunScoe(a);
    EXPECT_EQ(r.code, 2) << absl::StrJoin(cmd, " ");
    EXPECT_THAT(r.err, HasSubstr(missing));
  }
  const std::string bad = TempPath("bad.textproto");
  WriteFile(bad, "rows: 7\ncols: seven\n");
  Result r = RunScoe({"scenario", "count", "--layout", bad});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(bad));
  EXPECT_THAT(r.err, HasSubstr("line 2"));
  WriteFile(bad,
            absl::StrCat(kTinyLayout,
                         "items { start_workstation: 5 sequence: \"A\" }"));
  r = RunScoe({"solve", "--layout", bad, "--scenario", "1,2"});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("items[1].start_workstation"));
  unlink(bad.c_str());
}

TEST(CliDomainTest, SolveMatchesTheLibrary) {
  const FactoryLayout& l = DefaultLayout();
  Solver solver(l);
  for (const char* text : {kScenario, "1,0;3,3;4,6;5,4", "2,6;4,4;5,1;6,6"}) {
    auto sol = solver.Solve(*ParseScenario(l, text));
    ASSERT_TRUE(sol.ok());
    const Result r = RunScoe({"solve", "--scenario", text});
    EXPECT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.out, absl::StrFormat(
                         "{\"score\": %d, \"moves\": %d, \"plan\": \"%s\"}\n",
                         sol->score, sol->moves, FormatPlan(sol->plan)));
  }
  EXPECT_EQ(
      RunScoe({"solve", "--scenario", kScenario}).out,
      "{\"score\": 1770, \"moves\": 30, \"plan\": "
      "\"S,S,P,E,S,S,D,P,N,N,E,D,P,W,W,D,P,E,S,S,D,P,N,N,E,D,S,S,W,P,E,E,E,"
      "E,D,P,N,N,W,D,P,N,N,D,P,S,W,D\"}\n");
}

TEST(CliDomainTest, SolveNegativeAnswersExit1) {
  Result r = RunScoe({"solve", "--scenario", "0,0;3,4;0,2;0,3"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_THAT(r.err, HasSubstr("invalid scenario: obstacle on workstation W2"));
  // The plan needs 48 actions.
  r = RunScoe({"solve", "--scenario", kScenario, "--max-steps", "47"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("48 actions, more than max_steps 47"));
  EXPECT_EQ(
      RunScoe({"solve", "--scenario", kScenario, "--max-steps", "48"}).code, 0);
}

TEST(CliDomainTest, ReplayOfTheOptimalPlan) {
  const FactoryLayout& l = DefaultLayout();
  const Scenario s = *ParseScenario(l, kScenario);
  auto sol = Solver(l).Solve(s);
  ASSERT_TRUE(sol.ok());
  const Result r = RunScoe(
      {"replay", "--scenario", kScenario, "--actions", FormatPlan(sol->plan)});
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> lines = Lines(r.out);
  ASSERT_EQ(lines.size(), sol->plan.size() + 1);
  const Factory f(l, s);
  FactoryState st = f.Initial();
  for (size_t k = 0; k < sol->plan.size(); ++k) {
    const StepResult step = f.Step(st, sol->plan[k]);
    EXPECT_EQ(lines[k],
              absl::StrFormat(
                  "{\"t\": %d, \"action\": \"%c\", \"reward\": %d, "
                  "\"agent\": [%d, %d], \"carrying\": %d, \"done\": %s}",
                  k + 1, kActionLetters[sol->plan[k]],
                  static_cast<int>(step.reward), l.CellX(st.agent),
                  l.CellY(st.agent), st.carried, step.done ? "true" : "false"));
  }
  EXPECT_EQ(lines.back(),
            absl::StrFormat("{\"score\": %d, \"success\": true, \"steps\": %d}",
                            sol->score, sol->plan.size()));
}

TEST(CliDomainTest, ReplayLines) {
  const Result r =
      RunScoe({"replay", "--scenario", kScenario, "--actions", "N,S,P,E"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(
      r.out,
      "{\"t\": 1, \"action\": \"N\", \"reward\": -100, \"agent\": [1, 1], "
      "\"carrying\": -1, \"done\": false}\n"
      "{\"t\": 2, \"action\": \"S\", \"reward\": -1, \"agent\": [2, 1], "
      "\"carrying\": -1, \"done\": false}\n"
      "{\"t\": 3, \"action\": \"P\", \"reward\": -50, \"agent\": [2, 1], "
      "\"carrying\": -1, \"done\": false}\n"
      "{\"t\": 4, \"action\": \"E\", \"reward\": -1, \"agent\": [2, 2], "
      "\"carrying\": -1, \"done\": false}\n"
      "{\"score\": -152, \"success\": false, \"steps\": 4}\n");
  // No actions: just the summary.
  EXPECT_EQ(RunScoe({"replay", "--scenario", kScenario, "--actions", ""}).out,
            "{\"score\": 0, \"success\": false, \"steps\": 0}\n");
}

TEST(CliDomainTest, ReplayErrors) {
  Result r = RunScoe({"replay", "--scenario", kScenario, "--actions", "N,Q,S"});
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("unknown action \"Q\""));
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(RunScoe({"replay", "--scenario", kScenario, "--actions", "n"}).code,
            2);
  EXPECT_EQ(
      RunScoe({"replay", "--scenario", kScenario, "--actions", "N,,S"}).code,
      2);
  // Actions after the end (max_steps 2): the steps up to the end, then exit 2.
  r = RunScoe({"replay", "--scenario", kScenario, "--max-steps", "2",
               "--actions", "S,S,S"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(Lines(r.out).size(), 2u);
  EXPECT_THAT(Lines(r.out)[1], HasSubstr("\"done\": true"));
  EXPECT_THAT(
      r.err, HasSubstr("action 3 (S) comes after the episode ended at step 2"));
  // After success, too.
  const FactoryLayout& l = DefaultLayout();
  auto sol = Solver(l).Solve(*ParseScenario(l, kScenario));
  r = RunScoe({"replay", "--scenario", kScenario, "--actions",
               FormatPlan(sol->plan) + ",N"});
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(Lines(r.out).size(), sol->plan.size());
  // An invalid scenario is a negative answer.
  r = RunScoe({"replay", "--scenario", "0,0;3,4;0,2;0,3", "--actions", "N"});
  EXPECT_EQ(r.code, 1);
  EXPECT_THAT(r.err, HasSubstr("invalid scenario"));
}

TEST(CliDomainTest, RenderSvg) {
  const FactoryLayout& l = DefaultLayout();
  Result r = RunScoe({"render", "--svg", "--scenario", "2,6;4,4;5,1;6,6"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Factory f(l, *ParseScenario(l, "2,6;4,4;5,1;6,6"));
  EXPECT_EQ(r.out, RenderSvg(f, f.Initial()));
  // An invalid scenario: the picture on stdout, the verdict on stderr.
  r = RunScoe({"render", "--svg", "--scenario", "1,1;0,1;0,2;0,3"});
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out.rfind("<svg", 0), 0u);
  EXPECT_THAT(r.err, HasSubstr("invalid:"));
}

TEST(CliDomainTest, Render) {
  const FactoryLayout& l = DefaultLayout();
  const Result r = RunScoe({"render", "--scenario", "2,6;4,4;5,1;6,6"});
  ASSERT_EQ(r.code, 0) << r.err;
  const Factory f(l, *ParseScenario(l, "2,6;4,4;5,1;6,6"));
  EXPECT_EQ(r.out, Render(f, f.Initial()));
  EXPECT_EQ(r.out,
            "   y 0 1 2 3 4 5 6 7\n"
            " x\n"
            " 0   . . . . . A . .\n"
            " 1   . @ . . . . . .\n"
            " 2   . . . . . . # .\n"
            " 3   B . . . C . . .\n"
            " 4   . . . . # . . .\n"
            " 5   . # . . . . . B\n"
            " 6   . . A . . . # .\n"
            "W0 A (0, 5): I0[C]\n"
            "W1 B (3, 0): I1[A,C]\n"
            "W2 C (3, 4): I2[B,A,C]\n"
            "W3 A (6, 2): I3[B]\n"
            "W4 B (5, 7): I4[C,A]\n"
            "agent (1, 1) carrying nothing, step 0 of 150\n");
  const Result bad = RunScoe({"render", "--scenario", "0,0;3,4;0,2;0,3"});
  EXPECT_EQ(bad.code, 1);
  EXPECT_THAT(bad.out, HasSubstr("invalid: obstacle on workstation W2"));
}

}  // namespace
}  // namespace scoe
