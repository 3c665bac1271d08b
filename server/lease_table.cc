// See lease_table.h.
#include "server/lease_table.h"

#include <unistd.h>

#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/base/log.h"

namespace scoe {

LeaseTable::LeaseTable(absl::Duration lease, Clock* clock)
    : lease_(lease),
      clock_(clock),
      // The system time, not the clock's: an id that differs between server
      // processes, even two in one test on one fake clock.
      incarnation_(absl::StrCat(absl::Hex(
          static_cast<uint32_t>(absl::ToUnixNanos(absl::Now()) ^
                                (static_cast<int64_t>(getpid()) << 20))))) {}

absl::StatusOr<std::string> LeaseTable::Register(const v1::RegisterRequest& req,
                                                 const std::string& peer) {
  if (req.role() != v1::ROLE_LEARNER && req.role() != v1::ROLE_EVALUATOR) {
    return absl::InvalidArgumentError(
        "role must be ROLE_LEARNER or ROLE_EVALUATOR");
  }
  if (req.name().size() > 256) {
    return absl::InvalidArgumentError(
        absl::StrCat("name is ", req.name().size(), " bytes (at most 256)"));
  }
  if (req.numerics_fingerprint().size() > 256) {
    return absl::InvalidArgumentError(absl::StrCat(
        "numerics_fingerprint is ", req.numerics_fingerprint().size(),
        " bytes (at most 256)"));
  }
  absl::MutexLock lock(&mu_);
  const std::string id = absl::StrCat("w", next_worker_++, "-", incarnation_);
  Worker& w = workers_[id];
  w.info.role = req.role();
  w.info.name = req.name();
  w.info.numerics = req.numerics_fingerprint();
  w.last_seen = clock_->Now();
  Log("scoe-server", "worker %s registered: %s %s from %s, %s", id,
      req.role() == v1::ROLE_LEARNER ? "learner" : "evaluator", req.name(),
      peer,
      w.info.numerics.empty() ? "no numerics fingerprint (an old worker)"
                              : absl::StrCat("numerics ", w.info.numerics));
  return id;
}

std::optional<LeaseTable::WorkerInfo> LeaseTable::Find(
    const std::string& worker_id) {
  absl::MutexLock lock(&mu_);
  auto it = workers_.find(worker_id);
  if (it == workers_.end()) return std::nullopt;
  return it->second.info;
}

void LeaseTable::Seen(const std::string& worker_id, absl::Time now) {
  absl::MutexLock lock(&mu_);
  if (auto it = workers_.find(worker_id); it != workers_.end())
    it->second.last_seen = now;
}

bool LeaseTable::FirstRefusal(const std::string& worker_id,
                              const std::string& why) {
  absl::MutexLock lock(&mu_);
  auto it = workers_.find(worker_id);
  return it != workers_.end() && it->second.refusals_logged.insert(why).second;
}

bool LeaseTable::IsConnected(const Worker& w, absl::Time now) const {
  return now - w.last_seen <= lease_ + absl::Seconds(10);
}

int LeaseTable::Connected(v1::Role role, absl::Time now) {
  absl::MutexLock lock(&mu_);
  int n = 0;
  for (const auto& [id, w] : workers_)
    n += w.info.role == role && IsConnected(w, now);
  return n;
}

std::vector<std::string> LeaseTable::ConnectedLearnerNumerics(absl::Time now) {
  absl::MutexLock lock(&mu_);
  std::vector<std::string> numerics;
  for (const auto& [id, w] : workers_) {
    if (w.info.role == v1::ROLE_LEARNER && IsConnected(w, now))
      numerics.push_back(w.info.numerics);
  }
  return numerics;
}

std::vector<LeaseTable::WorkerView> LeaseTable::Workers(absl::Time now) {
  absl::MutexLock lock(&mu_);
  std::vector<WorkerView> out;
  std::map<std::string, int> held;
  for (const auto& [id, l] : leases_) ++held[l.worker_id];
  for (const auto& [id, w] : workers_) {
    out.push_back({id, w.info, now - w.last_seen, IsConnected(w, now),
                   held.count(id) ? held[id] : 0});
  }
  return out;
}

int64_t LeaseTable::Issue(const std::string& job_id, int64_t unit_id,
                          const std::string& worker_id) {
  absl::MutexLock lock(&mu_);
  const int64_t lease_id = next_lease_++;
  leases_[lease_id] = Lease{job_id, unit_id, worker_id, clock_->Now() + lease_};
  return lease_id;
}

absl::Status LeaseTable::Extend(const std::string& worker_id,
                                int64_t lease_id) {
  absl::MutexLock lock(&mu_);
  if (auto w = workers_.find(worker_id); w != workers_.end()) {
    w->second.last_seen = clock_->Now();
  }
  auto it = leases_.find(lease_id);
  if (it == leases_.end()) {
    if (lease_id > 0 && lease_id < next_lease_) {
      return absl::FailedPreconditionError(
          absl::StrCat("lease ", lease_id, " has expired or its unit is done"));
    }
    return absl::NotFoundError(
        absl::StrCat("lease ", lease_id, " was never issued"));
  }
  it->second.deadline = clock_->Now() + lease_;
  return absl::OkStatus();
}

void LeaseTable::Release(int64_t lease_id) {
  absl::MutexLock lock(&mu_);
  leases_.erase(lease_id);
}

void LeaseTable::DropJob(const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  for (auto it = leases_.begin(); it != leases_.end();) {
    if (it->second.job_id == job_id) {
      it = leases_.erase(it);
    } else {
      ++it;
    }
  }
}

std::vector<std::pair<int64_t, LeaseTable::Lease>> LeaseTable::TakeExpired(
    absl::Time now) {
  absl::MutexLock lock(&mu_);
  std::vector<std::pair<int64_t, Lease>> expired;
  for (auto it = leases_.begin(); it != leases_.end();) {
    if (it->second.deadline > now) {
      ++it;
      continue;
    }
    expired.emplace_back(it->first, std::move(it->second));
    it = leases_.erase(it);
  }
  return expired;
}

}  // namespace scoe
