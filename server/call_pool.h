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
      ready_.SignalAll();
    }
    for (std::thread& t : threads_) t.join();
  }
  CallPool(const CallPool&) = delete;
  CallPool& operator=(const CallPool&) = delete;

  void Run(std::function<void()> task) {
    absl::MutexLock lock(&mu_);
    tasks_.push_back(std::move(task));
    // One thread per task: a condition every idle thread waits on would
    // wake them all.
    ready_.Signal();
  }

 private:
  void Loop() {
    while (true) {
      std::function<void()> task;
      {
        absl::MutexLock lock(&mu_);
        while (!stop_ && tasks_.empty()) ready_.Wait(&mu_);
        if (tasks_.empty()) return;  // stopped, nothing left
        task = std::move(tasks_.front());
        tasks_.pop_front();
      }
      task();
    }
  }

  absl::Mutex mu_;
  absl::CondVar ready_;  // a task was queued, or stop
  std::deque<std::function<void()>> tasks_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_CALL_POOL_H_
