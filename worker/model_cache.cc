#include "worker/model_cache.h"

namespace scoe::worker {

ModelCache::ModelCache(ServerLink* server, int capacity)
    : server_(server), capacity_(static_cast<size_t>(capacity)) {}

absl::StatusOr<std::shared_ptr<const Model>> ModelCache::Get(
    const std::string& job, int64_t version) {
  const Key key(job, version);
  {
    absl::MutexLock lock(&mu_);
    if (auto it = models_.find(key); it != models_.end()) return it->second;
  }
  absl::StatusOr<Model> fetched = server_->GetModel(job, version);
  if (!fetched.ok()) return fetched.status();
  auto model = std::make_shared<const Model>(std::move(*fetched));
  absl::MutexLock lock(&mu_);
  if (models_.emplace(key, model).second) order_.push_back(key);
  while (order_.size() > capacity_) {
    models_.erase(order_.front());
    order_.pop_front();
  }
  return model;
}

}  // namespace scoe::worker
