// Fuzzes ParseHardestCsv (`scoe certify --hardest`, a results directory's
// hardest.csv) on the default layout. Invariants: a refusal is
// InvalidArgument with a message naming the file; an accepted file has at
// least one row, every row a valid scenario of the layout, and writing the
// rows back with FormatHardestCsv (what `scoe run` writes, ids included)
// parses to the same scenarios, with and without the ids checked.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index.h"
#include "common/results/results_files.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  static const FactoryLayout& layout = DefaultLayout();
  static const ScenarioSpace* space = new ScenarioSpace(layout);
  static const ScenarioIndex* index =
      new ScenarioIndex(*ScenarioIndex::Build(layout));
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  auto rows = ParseHardestCsv(layout, text, "fuzz.csv");
  if (!rows.ok()) {
    fuzz::ExpectRefusal(rows.status(), {absl::StatusCode::kInvalidArgument});
    FUZZ_CHECK(absl::StrContains(rows.status().message(), "fuzz.csv"));
    return 0;
  }
  FUZZ_CHECK(!rows->empty());
  std::vector<HardestRow> written;
  for (uint64_t m : *rows) {
    FUZZ_CHECK((m & ~layout.AllCells()) == 0);
    FUZZ_CHECK(__builtin_popcountll(m) == layout.num_obstacles);
    FUZZ_CHECK(space->IsValid(ScenarioFromMask(m)));
    auto id = index->IdOf(m);
    FUZZ_CHECK(id.ok());
    written.push_back({m, -1, false, *id});
  }
  const std::string again = FormatHardestCsv(layout, written);
  auto reparsed = ParseHardestCsv(layout, again, "again.csv");
  FUZZ_CHECK(reparsed.ok() && *reparsed == *rows);
  auto checked = ParseHardestCsv(layout, again, "again.csv", index);
  FUZZ_CHECK(checked.ok() && *checked == *rows);
  return 0;
}
