// Fuzzes scoe.OptimaCache files (`scoe certify`'s per-layout cache of exact
// optima) the way certify reads them: ParseFromArray, then OptimaFromCache
// for the small layout of the certification tests (48 valid scenarios).
// Invariants: a refusal is DataLoss with a message; an accepted cache has one
// optimum per valid scenario, each "no plan" or within the range a plan's
// score can take. (The digests catch damage, not deliberate edits, so an
// accepted cache need not hold the true optima.)
#include <cstddef>
#include <cstdint>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/eval/certify.h"
#include "common/eval/optima_cache.h"
#include "proto/certify.pb.h"
#include "tests/fuzz/fuzz_check.h"
#include "tests/testing/small_layout.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  static const FactoryLayout* layout =
      new FactoryLayout(*ParseLayout(kSmallLayout, "small"));
  static const std::vector<uint64_t>* masks =
      new std::vector<uint64_t>(ScenarioSpace(*layout).EnumerateMasks());
  OptimaCache cache;
  if (!cache.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto optima = OptimaFromCache(cache, *layout, *masks, "fuzz cache");
  if (!optima.ok()) {
    fuzz::ExpectRefusal(optima.status(), {absl::StatusCode::kDataLoss});
    return 0;
  }
  FUZZ_CHECK(optima->size() == masks->size());
  const int best = layout->total_valid_actions * layout->reward_valid;
  for (int o : *optima) {
    FUZZ_CHECK(
        o == kNoPlan ||
        (o <= best && o >= best + layout->max_steps * layout->reward_move));
  }
  return 0;
}
