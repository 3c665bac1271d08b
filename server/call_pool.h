// A fixed set of threads for the callback service's work that may block:
// a completion breeds the next generation, takes a checkpoint or ends its
// job (results written with fsync), milliseconds that must not hold one of
// gRPC's few callback threads, which every callback call (a lease, a model)
// needs. Tasks run in the order queued, several at once.
//
// Threading: Run may be called from any thread. The destructor runs what is
// queued, then joins the threads.
#ifndef SCOE_SERVER_CALL_POOL_H_
#define SCOE_SERVER_CALL_POOL_H_

#include <deque>
#include <functional>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace scoe {

class CallPool {
 public:
  explicit CallPool(int threads) {
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Loop(); });
  }
  ~CallPool() {
    {
      absl::MutexLock lock(&mu_);
      stop_ = true;
    }
    for (std::thread& t : threads_) t.join();
  }
  CallPool(const CallPool&) = delete;
  CallPool& operator=(const CallPool&) = delete;

  void Run(std::function<void()> task) {
    absl::MutexLock lock(&mu_);
    tasks_.push_back(std::move(task));
  }

 private:
  void Loop() {
    while (true) {
      std::function<void()> task;
      {
        absl::MutexLock lock(&mu_);
        mu_.Await(absl::Condition(this, &CallPool::Ready));
        if (tasks_.empty()) return;  // stopped, nothing left
        task = std::move(tasks_.front());
        tasks_.pop_front();
      }
      task();
    }
  }
  bool Ready() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return stop_ || !tasks_.empty();
  }

  absl::Mutex mu_;
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_CALL_POOL_H_
