// The Hub's WorkerService side (hub.h): registration, leasing units from the
// jobs' queues (through the numerics admission rule), extensions,
// completions, models, and expired leases going back into their queues.
#include <algorithm>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/log.h"
#include "server/hub.h"
#include "server/numerics_admission.h"

namespace scoe {
namespace {

bool RoleMatches(v1::Role role, const WorkUnit& u) {
  return role == v1::ROLE_LEARNER ? u.has_train() : u.has_eval();
}

constexpr int kMaxWaitMs = 30000;
// Cap of LeaseUnitRequest.max_units.
constexpr int kMaxUnitsPerLease = 64;

}  // namespace

absl::StatusOr<v1::RegisterResponse> Hub::Register(
    const v1::RegisterRequest& req, const std::string& peer) {
  // The lease table alone: registering waits for no job.
  absl::StatusOr<std::string> id = leases_.Register(req, peer);
  if (!id.ok()) return id.status();
  if (req.role() == v1::ROLE_LEARNER) {
    scheduler_.Wake();
    // A new learner's fingerprint can admit waiting evaluators to jobs not
    // pinned yet.
    NotifyWork();
  }
  v1::RegisterResponse resp;
  resp.set_worker_id(*id);
  resp.set_lease_ms(absl::ToInt64Milliseconds(leases_.lease()));
  return resp;
}

int Hub::LeaseFrom(Job& job, const std::string& worker_id, v1::Role role,
                   int max_units, const v1::LeaseUnitRequest& req,
                   v1::LeaseUnitResponse* resp) {
  int units = 0;
  int64_t scenarios = 0;
  for (auto it = job.queue.begin(); it != job.queue.end();) {
    Job::Outstanding& o = job.out[*it];
    if (!RoleMatches(role, o.unit)) {
      ++it;
      continue;
    }
    const int size = o.unit.has_eval() ? o.unit.eval().scenarios_size() : 1;
    if (units > 0 && req.max_scenarios() > 0 &&
        scenarios + size > req.max_scenarios()) {
      break;
    }
    const int64_t lease_id = leases_.Issue(job.id, *it, worker_id);
    o.lease_id = lease_id;
    ++job.leased;
    job.metrics.leases_issued[ServerMetrics::RoleIndex(role)]->Increment();
    if (units == 0) {
      *resp->mutable_unit() = o.unit;
      resp->set_lease_id(lease_id);
    } else {
      v1::LeasedUnit* more = resp->add_more();
      *more->mutable_unit() = o.unit;
      more->set_lease_id(lease_id);
    }
    it = job.queue.erase(it);
    scenarios += size;
    if (++units == max_units) break;
  }
  return units;
}

absl::StatusOr<v1::LeaseUnitResponse> Hub::LeaseUnit(
    const v1::LeaseUnitRequest& req) {
  if (req.wait_ms() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("wait_ms is ", req.wait_ms(), " (0..30000)"));
  }
  if (req.max_units() < 0 || req.max_scenarios() < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_units is ", req.max_units(), " and max_scenarios is ",
                     req.max_scenarios(), " (both must be >= 0)"));
  }
  const absl::Time arrived = clock_->Now();
  const absl::Time give_up =
      arrived + absl::Milliseconds(std::min(req.wait_ms(), kMaxWaitMs));
  const std::optional<LeaseTable::WorkerInfo> me =
      leases_.Find(req.worker_id());
  if (!me) {
    return absl::NotFoundError(absl::StrCat(
        "worker '", req.worker_id(), "' is not registered (register again)"));
  }
  const v1::Role role = me->role;
  const int max_units = role == v1::ROLE_EVALUATOR
                            ? std::clamp(req.max_units(), 1, kMaxUnitsPerLease)
                            : 1;
  // Only an evaluator with a fingerprint, offered a job not pinned yet, is
  // judged by the connected learners' fingerprints.
  const bool reads_learners = role != v1::ROLE_LEARNER && !me->numerics.empty();
  v1::LeaseUnitResponse resp;
  // Job id -> why `me` may not serve it (numerics), from the latest pass.
  std::map<std::string, std::string> refused;
  std::vector<Job*> jobs;
  while (true) {
    // Read before the pass: a unit queued after it moves the epoch, and the
    // wait below then returns at once.
    int64_t epoch;
    {
      absl::MutexLock lock(&work_mu_);
      epoch = work_epoch_;
    }
    const absl::Time now = clock_->Now();
    leases_.Seen(req.worker_id(), now);
    refused.clear();
    std::vector<std::string> learners;
    bool learners_read = false;
    jobs = JobsInOrder();
    const size_t n = jobs.size();
    const size_t start = n == 0 ? 0 : round_robin_.load() % n;
    for (size_t k = 0; k < n; ++k) {
      Job& job = *jobs[(start + k) % n];
      absl::MutexLock job_lock(&job.mu);
      // A stalled job's results could not be made durable: none of its
      // units until its writes go through again.
      if (job.meta.state() != v1::JOB_STATE_RUNNING || Stalled(job)) continue;
      const std::string& pinned = job.meta.numerics_fingerprint();
      if (reads_learners && pinned.empty() && !learners_read) {
        learners = leases_.ConnectedLearnerNumerics(now);
        learners_read = true;
      }
      NumericsAdmission admission = AdmitNumerics(
          job.id, pinned, me->numerics, role == v1::ROLE_LEARNER, learners);
      if (!admission.admit) {
        if (leases_.FirstRefusal(req.worker_id(), admission.refusal)) {
          Log("scoe-server", "worker %s (%s): %s", req.worker_id(), me->name,
              admission.refusal);
        }
        refused[job.id] = std::move(admission.refusal);
        continue;
      }
      if (LeaseFrom(job, req.worker_id(), role, max_units, req, &resp) > 0) {
        if (admission.pin) {
          job.meta.set_numerics_fingerprint(me->numerics);
          Log("scoe-server",
              "job %s: pinned to numerics %s (its first unit went to %s %s, "
              "%s)",
              job.id, me->numerics,
              role == v1::ROLE_LEARNER ? "learner" : "evaluator",
              req.worker_id(), me->name);
          SaveMeta(job);
        }
        round_robin_.store((start + k + 1) % n);
        resp.set_lease_ms(absl::ToInt64Milliseconds(leases_.lease()));
        Touch(job);
        metrics_.lease_latency_seconds(role).Observe(
            absl::ToDoubleSeconds(clock_->Now() - arrived));
        return resp;
      }
    }
    if (shutdown_ || clock_->Now() >= give_up) break;
    absl::MutexLock lock(&work_mu_);
    while (work_epoch_ == epoch && !shutdown_ && clock_->Now() < give_up) {
      clock_->WaitWithDeadline(&work_mu_, &work_cv_, give_up);
    }
  }
  for (Job* job : jobs) {
    if (auto it = refused.find(job->id); it != refused.end())
      resp.add_refusals(it->second);
  }
  if (resp.refusals_size() > 0) metrics_.numerics_refusals(role).Increment();
  return resp;
}

absl::StatusOr<v1::ExtendLeaseResponse> Hub::ExtendLease(
    const v1::ExtendLeaseRequest& req) {
  // The lease table alone: an extension does not wait for the jobs' lock.
  if (auto s = leases_.Extend(req.worker_id(), req.lease_id()); !s.ok())
    return s;
  v1::ExtendLeaseResponse resp;
  resp.set_lease_ms(absl::ToInt64Milliseconds(leases_.lease()));
  return resp;
}

absl::StatusOr<v1::CompleteUnitResponse> Hub::CompleteUnit(
    const v1::CompleteUnitRequest& req) {
  const UnitResult& r = req.result();
  if (!r.has_train() && !r.has_eval()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unit ", r.unit_id(), ": the result has neither train nor eval"));
  }
  const absl::Time arrived = clock_->Now();
  const v1::Role role = r.has_train() ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR;
  leases_.Seen(req.worker_id(), clock_->Now());
  auto found = LookUp(r.job_id());
  if (!found.ok()) return found.status();
  Job& job = **found;
  // This job's lock only: completions of other jobs go on meanwhile.
  absl::MutexLock job_lock(&job.mu);
  v1::CompleteUnitResponse resp;
  auto it = job.out.find(r.unit_id());
  if (it == job.out.end() || job.meta.state() != v1::JOB_STATE_RUNNING) {
    if (job.meta.state() != v1::JOB_STATE_RUNNING ||
        job.issued.contains(r.unit_id())) {
      ++job.duplicates;
      if (job.metrics.duplicates) job.metrics.duplicates->Increment();
      resp.set_accepted(false);
      return resp;
    }
    metrics_.unknown_unit_completions().Increment();
    return absl::NotFoundError(absl::StrCat("job ", job.id, ": unit ",
                                            r.unit_id(), " was never issued"));
  }
  if (absl::Status s = job.coord->Complete(r); !s.ok()) {
    job.metrics.rejected->Increment();
    Log("scoe-server", "job %s: rejected result of unit %d from %s: %s", job.id,
        r.unit_id(), req.worker_id(), s.ToString());
    return s;
  }
  if (it->second.lease_id != 0) {
    leases_.Release(it->second.lease_id);
  } else {
    job.queue.erase(
        std::remove(job.queue.begin(), job.queue.end(), r.unit_id()),
        job.queue.end());
  }
  job.out.erase(it);
  ++job.completed;
  job.metrics.units_completed[ServerMetrics::RoleIndex(role)]->Increment();
  if (req.run_seconds() >= 0)
    metrics_.unit_run_seconds(role).Observe(req.run_seconds());
  resp.set_accepted(true);
  Pump(job);
  Touch(job);
  metrics_.complete_latency_seconds(role).Observe(
      absl::ToDoubleSeconds(clock_->Now() - arrived));
  return resp;
}

absl::StatusOr<v1::GetModelResponse> Hub::GetModel(
    const v1::GetModelRequest& req) {
  std::shared_ptr<const Model> model;
  {
    auto found = LookUp(req.job_id());
    if (!found.ok()) return found.status();
    Job& job = **found;
    absl::MutexLock job_lock(&job.mu);
    if (job.model == nullptr || job.model->version() != req.version()) {
      return absl::FailedPreconditionError(
          absl::StrCat("job ", job.id, ": model version ", req.version(),
                       " is not the current one (",
                       job.model ? job.model->version() : -1, ")"));
    }
    model = job.model;
    metrics_.model_fetches().Increment();
  }
  v1::GetModelResponse resp;
  *resp.mutable_model() = *model;
  return resp;
}

void Hub::ExpireLeases(absl::Time now) {
  const auto expired = leases_.TakeExpired(now);
  for (const auto& [lease_id, l] : expired) {
    Job* job;
    {
      absl::MutexLock lock(&mu_);
      job = FindJob(l.job_id);
    }
    if (job != nullptr) {
      absl::MutexLock job_lock(&job->mu);
      auto o = job->out.find(l.unit_id);
      if (o != job->out.end() && o->second.lease_id == lease_id) {
        o->second.lease_id = 0;
        job->queue.push_front(l.unit_id);
        ++job->expired;
        job->metrics.leases_expired[o->second.unit.has_train() ? 0 : 1]
            ->Increment();
        Touch(*job);
      }
    }
    Log("scoe-server",
        "lease %d expired: job %s unit %d (worker %s); unit queued again",
        lease_id, l.job_id, l.unit_id, l.worker_id);
  }
  if (!expired.empty()) NotifyWork();
}

}  // namespace scoe
