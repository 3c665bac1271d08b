// Fuzzes CheckUnitResult (common/evolution/unit_check.h), the checks every
// completed unit passes before a job takes it, on the default layout. The
// input is a unit and a result: a 4-byte little-endian length, that many
// bytes of a WorkUnit, then a UnitResult. Invariants: a refusal is
// InvalidArgument naming the unit; an accepted result matches its unit's
// kind and sizes, and every outcome is possible in the layout.
#include <cstddef>
#include <cstdint>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "common/evolution/fitness.h"
#include "common/evolution/unit_check.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  static const FactoryLayout& layout = DefaultLayout();
  if (size < 4) return 0;
  const size_t n = size_t{data[0]} | size_t{data[1]} << 8 |
                   size_t{data[2]} << 16 | size_t{data[3]} << 24;
  if (n > size - 4) return 0;
  WorkUnit unit;
  UnitResult result;
  if (!unit.ParseFromArray(data + 4, static_cast<int>(n)) ||
      !result.ParseFromArray(data + 4 + n, static_cast<int>(size - 4 - n))) {
    return 0;
  }
  const absl::Status s = CheckUnitResult(unit, result, layout);
  if (!s.ok()) {
    fuzz::ExpectRefusal(s, {absl::StatusCode::kInvalidArgument});
    FUZZ_CHECK(absl::StrContains(s.message(),
                                 absl::StrCat("unit ", result.unit_id())));
    return 0;
  }
  if (unit.has_eval()) {
    FUZZ_CHECK(result.has_eval());
    const EvalResult& e = result.eval();
    FUZZ_CHECK(e.outcomes_size() == unit.eval().scenarios_size());
    const ScoreBounds b = ScoreBoundsOf(layout);
    for (const EpisodeSummary& o : e.outcomes()) {
      FUZZ_CHECK(o.steps() >= 1 && o.steps() <= layout.max_steps);
      FUZZ_CHECK(o.score() >= b.lo && o.score() <= b.hi);
      FUZZ_CHECK(o.success() || o.steps() == layout.max_steps);
    }
    for (int k : e.rollout_successes())
      FUZZ_CHECK(k >= 0 && k <= unit.eval().rollouts());
  } else {
    FUZZ_CHECK(result.has_train());
    const TrainResult& t = result.train();
    FUZZ_CHECK(t.episodes_size() == unit.train().scenarios_size());
    FUZZ_CHECK(t.learner().online_size() ==
               unit.train().learner().online_size());
  }
  return 0;
}
