#include "common/eval/shared_space.h"

#include <algorithm>
#include <thread>

#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "common/eval/optima_cache.h"

namespace scoe {
namespace {

struct Registry {
  absl::Mutex mu;
  // One per (layout, cache dir): the path the optima cache uses names both.
  absl::flat_hash_map<std::string, std::shared_ptr<const WholeSpace>> spaces
      ABSL_GUARDED_BY(mu);
};

}  // namespace

absl::StatusOr<std::shared_ptr<const WholeSpace>> SharedWholeSpace(
    const FactoryLayout& layout, const std::string& cache_dir) {
  static Registry* const registry = new Registry;  // never destroyed
  const std::string key = OptimaCachePath(cache_dir, layout);
  // Held while loading: two jobs of one layout must not solve it twice, and
  // the load uses every core anyway.
  absl::MutexLock lock(&registry->mu);
  auto it = registry->spaces.find(key);
  if (it != registry->spaces.end()) return it->second;
  auto whole = LoadWholeSpace(
      layout, cache_dir,
      std::max(1, static_cast<int>(std::thread::hardware_concurrency())));
  if (!whole.ok()) return whole.status();
  auto shared = std::make_shared<const WholeSpace>(std::move(*whole));
  registry->spaces.emplace(key, shared);
  return shared;
}

}  // namespace scoe
