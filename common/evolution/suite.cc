#include "common/evolution/suite.h"

#include <memory>
#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/domain/scenario_index_cache.h"
#include "common/eval/evaluation.h"
#include "common/learner/dqn.h"
#include "google/protobuf/util/message_differencer.h"

namespace scoe {
namespace {

std::string XmlEscape(absl::string_view in) {
  std::string out;
  for (char c : in) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

absl::StatusOr<TestSuite> SuiteFromJob(const Coordinator& job,
                                       const ScenarioIndex* index) {
  TestSuite suite;
  suite.set_format_version(kSuiteFormatVersion);
  suite.set_name(absl::StrFormat(
      "%s seed %d, %d episodes, hardest of the final population",
      job.spec().mode(), job.spec().seed(), job.episodes()));
  *suite.mutable_layout() = job.layout().source;
  std::vector<uint64_t> masks;
  for (const ScoredScenario& h : job.hardest()) masks.push_back(h.scenario());
  auto optimum = OptimalScores(job.layout(), masks);
  if (!optimum.ok()) return optimum.status();
  std::shared_ptr<const ScenarioIndex> shared;
  if (index == nullptr && !masks.empty()) {
    if (auto i = SharedScenarioIndex(job.layout()); i.ok()) {
      shared = *std::move(i);
      index = shared.get();
    }
  }
  for (size_t i = 0; i < masks.size(); ++i) {
    SuiteCase* c = suite.add_cases();
    c->set_scenario(FormatScenario(job.layout(), ScenarioFromMask(masks[i])));
    c->set_fitness(job.hardest()[i].score());
    c->set_optimum((*optimum)[i]);
    if (index != nullptr) {
      auto id = index->IdOf(masks[i]);
      if (!id.ok()) return id.status();
      c->set_id(static_cast<int32_t>(*id));
    }
  }
  return suite;
}

absl::StatusOr<std::vector<SuiteCaseResult>> RunSuite(const TestSuite& suite,
                                                      const Model& model) {
  if (suite.format_version() != kSuiteFormatVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("suite format_version ", suite.format_version(),
                     " (this build reads ", kSuiteFormatVersion, ")"));
  }
  if (!google::protobuf::util::MessageDifferencer::Equivalent(suite.layout(),
                                                              model.layout())) {
    return absl::InvalidArgumentError(
        "the suite's layout differs from the model's: the agent was trained on "
        "another domain");
  }
  auto layout = LayoutFromProto(suite.layout());
  if (!layout.ok()) return layout.status();
  auto net = NetworkFromModel(model, *layout);
  if (!net.ok()) return net.status();
  ScenarioSpace space(*layout);
  // Ids, when a case gives one, are checked against the layout's numbering
  // (the process's shared index, asked for only then).
  std::shared_ptr<const ScenarioIndex> index;
  std::vector<uint64_t> masks;
  for (int i = 0; i < suite.cases_size(); ++i) {
    auto s = ParseScenario(*layout, suite.cases(i).scenario());
    if (!s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("cases[", i, "]: ", s.status().message()));
    }
    if (auto st = space.Check(*s); !st.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("cases[", i, "]: ", st.message()));
    }
    if (suite.cases(i).has_id()) {
      if (index == nullptr) {
        auto built = SharedScenarioIndex(*layout);
        if (!built.ok()) {
          return absl::InvalidArgumentError(
              absl::StrCat("cases[", i, "].id: ", built.status().message()));
        }
        index = *std::move(built);
      }
      auto id = index->IdOf(*s);
      if (!id.ok()) return id.status();
      if (*id != suite.cases(i).id()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "cases[", i, "].id: ", suite.cases(i).id(),
            " is not the id of scenario \"", suite.cases(i).scenario(), "\" (",
            *id, " in the suite's layout; ids are 0..", index->count() - 1,
            ")"));
      }
    }
    masks.push_back(s->Mask());
  }
  LockstepEvaluator eval(*layout, 500);
  std::vector<EpisodeOutcome> outcomes;
  eval.Evaluate(*net, masks, &outcomes);
  std::vector<SuiteCaseResult> out;
  for (int i = 0; i < suite.cases_size(); ++i) {
    out.push_back(
        {suite.cases(i).scenario(), outcomes[i], suite.cases(i).optimum()});
  }
  return out;
}

std::string JUnitReport(const TestSuite& suite,
                        const std::vector<SuiteCaseResult>& results) {
  int failures = 0;
  for (const auto& r : results) failures += !r.outcome.success;
  std::string xml = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  absl::StrAppendFormat(&xml, "<testsuites tests=\"%d\" failures=\"%d\">\n",
                        results.size(), failures);
  absl::StrAppendFormat(
      &xml, "  <testsuite name=\"%s\" tests=\"%d\" failures=\"%d\">\n",
      XmlEscape(suite.name()), results.size(), failures);
  for (const auto& r : results) {
    absl::StrAppendFormat(&xml,
                          "    <testcase classname=\"scoe.suite\" name=\"%s\">",
                          r.scenario);
    if (!r.outcome.success) {
      absl::StrAppendFormat(
          &xml,
          "\n      <failure message=\"not finished within %d steps; "
          "score %d (optimum %d)\"/>\n    ",
          r.outcome.steps, r.outcome.score, r.optimum);
    }
    xml += "</testcase>\n";
  }
  xml += "  </testsuite>\n</testsuites>\n";
  return xml;
}

}  // namespace scoe
