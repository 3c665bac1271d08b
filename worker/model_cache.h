// The models an evaluator has fetched (GetModel), by job and model version:
// the last few, so that a lease of several units of one version fetches it
// once, and versions of other jobs do not collide.
//
// Threading: thread-safe (the worker's leaser prefetches while its runner
// reads). Two threads that miss the same key at once both fetch it.
#ifndef SCOE_WORKER_MODEL_CACHE_H_
#define SCOE_WORKER_MODEL_CACHE_H_

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "proto/dqn.pb.h"
#include "worker/server_link.h"

namespace scoe::worker {

class ModelCache {
 public:
  // Fetches through `server` (which must outlive the cache) and keeps the
  // `capacity` most recently fetched models (default 4).
  explicit ModelCache(ServerLink* server, int capacity = 4);
  ModelCache(const ModelCache&) = delete;
  ModelCache& operator=(const ModelCache&) = delete;

  // The model, from the cache or the server.
  absl::StatusOr<std::shared_ptr<const Model>> Get(const std::string& job,
                                                   int64_t version);

 private:
  using Key = std::pair<std::string, int64_t>;
  ServerLink* const server_;
  const size_t capacity_;
  absl::Mutex mu_;
  std::map<Key, std::shared_ptr<const Model>> models_ ABSL_GUARDED_BY(mu_);
  std::deque<Key> order_ ABSL_GUARDED_BY(mu_);  // oldest first
};

}  // namespace scoe::worker

#endif  // SCOE_WORKER_MODEL_CACHE_H_
