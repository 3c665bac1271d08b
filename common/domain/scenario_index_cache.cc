// See scenario_index_cache.h.
#include "common/domain/scenario_index_cache.h"

#include <algorithm>
#include <deque>
#include <optional>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "common/base/text_proto.h"

namespace scoe {
namespace {

// One layout's index, built at most once (under `mu`, so that the cache's
// mutex is not held for the enumeration).
struct Entry {
  explicit Entry(const FactoryLayout& l) : layout(l) {}
  const FactoryLayout layout;  // what `index` points to
  absl::Mutex mu;
  // Set once built.
  std::optional<ScenarioIndex> index ABSL_GUARDED_BY(mu);
};

class Cache {
 public:
  std::shared_ptr<Entry> Find(const FactoryLayout& layout) {
    std::string key = DeterministicBytes(layout.source);
    absl::MutexLock lock(&mu_);
    std::shared_ptr<Entry>& e = entries_[key];
    recent_.erase(std::remove(recent_.begin(), recent_.end(), key),
                  recent_.end());
    recent_.push_back(key);
    if (e == nullptr) e = std::make_shared<Entry>(layout);
    std::shared_ptr<Entry> found = e;
    while (recent_.size() > static_cast<size_t>(kSharedScenarioIndexes)) {
      entries_.erase(recent_.front());
      recent_.pop_front();
    }
    return found;
  }
  // Forgets `e`, a layout whose index cannot be built (so that it is not
  // kept).
  void Drop(const std::shared_ptr<Entry>& e) {
    const std::string key = DeterministicBytes(e->layout.source);
    absl::MutexLock lock(&mu_);
    auto it = entries_.find(key);
    if (it == entries_.end() || it->second != e) return;
    entries_.erase(it);
    recent_.erase(std::remove(recent_.begin(), recent_.end(), key),
                  recent_.end());
  }

 private:
  absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<Entry>> entries_
      ABSL_GUARDED_BY(mu_);
  // Keys, least recently asked for first.
  std::deque<std::string> recent_ ABSL_GUARDED_BY(mu_);
};

Cache& TheCache() {
  static Cache* const cache = new Cache();
  return *cache;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const ScenarioIndex>> SharedScenarioIndex(
    const FactoryLayout& layout) {
  std::shared_ptr<Entry> e = TheCache().Find(layout);
  absl::MutexLock lock(&e->mu);
  if (!e->index.has_value()) {
    absl::StatusOr<ScenarioIndex> built = ScenarioIndex::Build(e->layout);
    if (!built.ok()) {
      TheCache().Drop(e);
      return built.status();
    }
    e->index.emplace(std::move(*built));
  }
  // Shares the entry's ownership: the index and the layout it points to live
  // while the caller holds it.
  return std::shared_ptr<const ScenarioIndex>(e, &*e->index);
}

}  // namespace scoe
