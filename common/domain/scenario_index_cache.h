// The scenario index (scenario_index.h) of a layout, built once per process
// and shared: enumerating a layout's space costs tens of milliseconds, and a
// job's end, a certification and the Lab each need the same index.
//
// Threading: SharedScenarioIndex may be called from any thread. The first
// call for a layout builds its index while later callers for that layout wait
// (callers for other layouts do not); the index is immutable and may be read
// from any number of threads at once.
#ifndef SCOE_COMMON_DOMAIN_SCENARIO_INDEX_CACHE_H_
#define SCOE_COMMON_DOMAIN_SCENARIO_INDEX_CACHE_H_

#include <memory>

#include "absl/status/statusor.h"
#include "common/domain/layout.h"
#include "common/domain/scenario_index.h"

namespace scoe {

// The index of `layout`, keyed by its content (its resolved `source`
// message): equal layouts share one index, which holds its own copy of the
// layout (the caller's need not outlive it). The cache keeps the indexes of
// the kSharedScenarioIndexes layouts asked for most recently; an older one
// lives on while a caller holds it. The error of ScenarioIndex::Build for a
// space too large to number (not cached).
absl::StatusOr<std::shared_ptr<const ScenarioIndex>> SharedScenarioIndex(
    const FactoryLayout& layout);

// How many layouts' indexes the cache keeps (the default layout's is about
// 6 MB; the largest numbered space, 20 million scenarios, about 500 MB).
inline constexpr int kSharedScenarioIndexes = 4;

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_SCENARIO_INDEX_CACHE_H_
