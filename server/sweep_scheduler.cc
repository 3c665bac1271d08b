// See sweep_scheduler.h.
#include "server/sweep_scheduler.h"

#include <algorithm>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/time.h"

namespace scoe {

SweepScheduler::~SweepScheduler() {
  Shutdown();
  Join();
}

std::optional<size_t> SweepScheduler::NextToStart(const std::vector<Slot>& jobs,
                                                  int learners) {
  int running = 0;
  std::optional<size_t> next;
  for (size_t i = 0; i < jobs.size(); ++i) {
    if (jobs[i].state == v1::JOB_STATE_RUNNING || jobs[i].starting) {
      ++running;
    } else if (!next && jobs[i].state == v1::JOB_STATE_QUEUED) {
      next = i;
    }
  }
  const int limit = std::max(1, learners);
  return running < limit ? next : std::nullopt;
}

absl::Status SweepScheduler::AddLoaded(const std::string& path,
                                       SweepRecord rec) {
  absl::MutexLock lock(&mu_);
  if (rec.sweep_id().empty() || sweeps_.count(rec.sweep_id())) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' names sweep '", rec.sweep_id(), "' (empty or twice)"));
  }
  order_.push_back(rec.sweep_id());
  sweeps_[rec.sweep_id()] = std::move(rec);
  return absl::OkStatus();
}

void SweepScheduler::SortLoaded() {
  absl::MutexLock lock(&mu_);
  std::sort(order_.begin(), order_.end(),
            [this](const std::string& a, const std::string& b) {
              mu_.AssertHeld();
              const int64_t ta = sweeps_[a].submitted_unix();
              const int64_t tb = sweeps_[b].submitted_unix();
              return ta != tb ? ta < tb : a < b;
            });
}

SweepRecord SweepScheduler::Record(const ExpandedSweep& sweep,
                                   const SweepSpec& spec, int64_t now_unix,
                                   bool* known) {
  absl::MutexLock lock(&mu_);
  SweepRecord* rec;
  if (auto it = sweeps_.find(sweep.id); it != sweeps_.end()) {
    rec = &it->second;
    rec->set_resubmissions(rec->resubmissions() + 1);
    *known = true;
  } else {
    rec = &sweeps_[sweep.id];
    rec->set_sweep_id(sweep.id);
    *rec->mutable_spec() = spec;
    for (const std::string& f : sweep.fields) rec->add_fields(f);
    for (const SweepJob& sj : sweep.jobs) {
      SweepJobRecord* r = rec->add_jobs();
      for (const std::string& v : sj.values) r->add_values(v);
      r->set_label(sj.label);
      r->set_job_id(sj.id);
    }
    rec->set_submitted_unix(now_unix);
    order_.push_back(sweep.id);
    *known = false;
  }
  return *rec;
}

std::optional<SweepRecord> SweepScheduler::Find(const std::string& sweep_id) {
  absl::MutexLock lock(&mu_);
  auto it = sweeps_.find(sweep_id);
  if (it == sweeps_.end()) return std::nullopt;
  return it->second;
}

std::vector<SweepRecord> SweepScheduler::All() {
  absl::MutexLock lock(&mu_);
  std::vector<SweepRecord> all;
  all.reserve(order_.size());
  for (const std::string& id : order_) all.push_back(sweeps_.at(id));
  return all;
}

void SweepScheduler::StartThread(std::function<bool()> start_next) {
  starter_ = std::thread(
      [this, start_next = std::move(start_next)]() { StartLoop(start_next); });
}

void SweepScheduler::Wake() {
  absl::MutexLock lock(&mu_);
  woken_ = true;
  start_cv_.Signal();
}

void SweepScheduler::Shutdown() {
  absl::MutexLock lock(&mu_);
  shutdown_ = true;
  start_cv_.SignalAll();
}

void SweepScheduler::Join() {
  if (starter_.joinable()) starter_.join();
}

void SweepScheduler::StartLoop(const std::function<bool()>& start_next) {
  absl::MutexLock lock(&mu_);
  while (!shutdown_) {
    // A Wake from here on may concern a change start_next does not see:
    // it brings the loop round again instead of being lost.
    woken_ = false;
    mu_.Unlock();
    const bool started = start_next();
    mu_.Lock();
    if (started) continue;
    const absl::Time poll = clock_->Now() + absl::Milliseconds(200);
    while (!woken_ && !shutdown_ &&
           !clock_->WaitWithDeadline(&mu_, &start_cv_, poll)) {
    }
  }
}

}  // namespace scoe
