// Fuzzes suite textprotos through RunSuite, as `scoe suite run` does, against
// a small fixed model of the default layout. Invariants: a refusal is
// InvalidArgument with a message; an accepted suite gets one result per
// case, no episode beats the exact optimum or runs past max_steps, and the
// JUnit report has one testcase per case.
#include <cstddef>
#include <cstdint>
#include <string>

#include "absl/strings/string_view.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/evolution/suite.h"
#include "common/learner/dqn.h"
#include "tests/fuzz/fuzz_check.h"

namespace {

// A learner's initial weights with a narrow network: cheap episodes.
const scoe::Model& SmallModel() {
  static const scoe::Model* const model = [] {
    scoe::DqnConfig c;
    c.mutable_network()->set_filters(4);
    c.mutable_network()->set_dense_units(8);
    auto l = scoe::DqnLearner::Create(c, scoe::DefaultLayout(), 7);
    FUZZ_CHECK(l.ok());
    return new scoe::Model((*l)->ExportModel());
  }();
  return *model;
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t p = text.find(what); p != std::string::npos;
       p = text.find(what, p + 1)) {
    ++n;
  }
  return n;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  const Model& model = SmallModel();
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  TestSuite suite;
  if (absl::Status s = ParseTextProto(text, "fuzz", &suite); !s.ok()) {
    fuzz::ExpectRefusal(s, {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  auto results = RunSuite(suite, model);
  if (!results.ok()) {
    fuzz::ExpectRefusal(results.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(static_cast<int>(results->size()) == suite.cases_size());
  const int max_steps = DefaultLayout().max_steps;
  for (const SuiteCaseResult& r : *results) {
    FUZZ_CHECK(r.outcome.score <= r.optimum);
    FUZZ_CHECK(r.outcome.steps >= 0 && r.outcome.steps <= max_steps);
  }
  const std::string junit = JUnitReport(suite, *results);
  FUZZ_CHECK(Count(junit, "<testcase ") == suite.cases_size());
  return 0;
}
