// Fuzzes ParseLayout (layout textprotos). Invariants: a refusal is
// InvalidArgument with a message; an accepted layout is consistent (grid of
// at most 64 cells, start and workstations on it and apart, items pointing at
// workstations, every step's type present), re-validates to itself from its
// `source`, and has a valid scenario: sampling one terminates and the sample
// passes the validity check.
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "google/protobuf/util/message_differencer.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  const absl::string_view text(reinterpret_cast<const char*>(data), size);
  auto l = ParseLayout(text, "fuzz");
  if (!l.ok()) {
    fuzz::ExpectRefusal(l.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  FUZZ_CHECK(l->rows >= 1 && l->cols >= 1);
  FUZZ_CHECK(l->num_cells == l->rows * l->cols && l->num_cells <= kMaxCells);
  FUZZ_CHECK(l->start >= 0 && l->start < l->num_cells);
  FUZZ_CHECK(l->ws_at[l->start] < 0);
  FUZZ_CHECK(l->num_workstations >= 1 &&
             l->num_workstations <= kMaxWorkstations);
  for (int w = 0; w < l->num_workstations; ++w) {
    FUZZ_CHECK(l->ws_cell[w] >= 0 && l->ws_cell[w] < l->num_cells);
    FUZZ_CHECK(l->ws_at[l->ws_cell[w]] == w);
  }
  FUZZ_CHECK(l->num_items >= 1 && l->num_items <= kMaxItems);
  for (int i = 0; i < l->num_items; ++i) {
    FUZZ_CHECK(l->item_start[i] >= 0 && l->item_start[i] < l->num_workstations);
    FUZZ_CHECK(l->item_length[i] >= 1 && l->item_length[i] <= kMaxSequence);
  }
  FUZZ_CHECK(l->max_steps >= 1 && l->max_steps <= 10000);
  FUZZ_CHECK(l->num_obstacles >= 0 && l->num_obstacles <= kMaxObstacles);

  auto again = LayoutFromProto(l->source);
  FUZZ_CHECK(again.ok());
  FUZZ_CHECK(google::protobuf::util::MessageDifferencer::Equals(again->source,
                                                                l->source));

  const ScenarioSpace space(*l);
  FUZZ_CHECK(space.Finishable(0));
  Rng rng(static_cast<uint64_t>(size));
  const Scenario s = space.Sample(rng);
  FUZZ_CHECK(space.Check(s).ok());
  return 0;
}
