// One persistent thread that runs a task on demand while the caller does other
// work: Start(f) hands f over, Wait() blocks until it has run. Used by the
// learner to run the target network's forward pass beside the online one.
// Start/Wait must alternate and come from one thread.
#ifndef SCOE_COMMON_LEARNER_BACKGROUND_TASK_H_
#define SCOE_COMMON_LEARNER_BACKGROUND_TASK_H_

#include <functional>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/synchronization/mutex.h"

namespace scoe {

class BackgroundTask {
 public:
  BackgroundTask() : thread_([this] { Loop(); }) {}
  ~BackgroundTask() {
    {
      absl::MutexLock lock(&mu_);
      stop_ = true;
    }
    thread_.join();
  }
  BackgroundTask(const BackgroundTask&) = delete;
  BackgroundTask& operator=(const BackgroundTask&) = delete;

  void Start(std::function<void()> task) {
    absl::MutexLock lock(&mu_);
    task_ = std::move(task);
    pending_ = true;
  }
  void Wait() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(
        +[](bool* pending) { return !*pending; }, &pending_));
  }

 private:
  void Loop() {
    while (true) {
      std::function<void()> task;
      {
        absl::MutexLock lock(&mu_);
        mu_.Await(absl::Condition(this, &BackgroundTask::HasWorkOrStop));
        if (stop_ && !pending_) return;
        task = std::move(task_);
      }
      task();
      absl::MutexLock lock(&mu_);
      pending_ = false;
    }
  }
  bool HasWorkOrStop() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return pending_ || stop_;
  }

  absl::Mutex mu_;
  std::function<void()> task_ ABSL_GUARDED_BY(mu_);
  bool pending_ ABSL_GUARDED_BY(mu_) = false;
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::thread thread_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_LEARNER_BACKGROUND_TASK_H_
