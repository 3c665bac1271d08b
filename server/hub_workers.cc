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
                   LeaseAnswer* answer) {
  v1::LeaseUnitResponse* resp = &answer->response();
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
    WorkUnit* unit;
    if (units == 0) {
      unit = resp->mutable_unit();
      resp->set_lease_id(lease_id);
    } else {
      v1::LeasedUnit* more = resp->add_more();
      unit = more->mutable_unit();
      more->set_lease_id(lease_id);
    }
    // Small without the learner state, which is lent, not copied.
    *unit = o.unit;
    if (o.learner != nullptr) answer->Lend(unit->mutable_train(), o.learner);
    it = job.queue.erase(it);
    scenarios += size;
    if (++units == max_units) break;
  }
  return units;
}

absl::StatusOr<Hub::LeaseRequest> Hub::CheckLease(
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
  LeaseRequest r;
  r.req = req;
  r.arrived = clock_->Now();
  r.give_up =
      r.arrived + absl::Milliseconds(std::min(req.wait_ms(), kMaxWaitMs));
  const std::optional<LeaseTable::WorkerInfo> me =
      leases_.Find(req.worker_id());
  if (!me) {
    return absl::NotFoundError(absl::StrCat(
        "worker '", req.worker_id(), "' is not registered (register again)"));
  }
  r.me = *me;
  r.max_units = me->role == v1::ROLE_EVALUATOR
                    ? std::clamp(req.max_units(), 1, kMaxUnitsPerLease)
                    : 1;
  return r;
}

bool Hub::LeasePass(const LeaseRequest& r, LeaseAnswer* answer,
                    std::vector<std::string>* refusals, bool* news) {
  const v1::LeaseUnitRequest& req = r.req;
  const LeaseTable::WorkerInfo& me = r.me;
  const v1::Role role = me.role;
  // Only an evaluator with a fingerprint, offered a job not pinned yet, is
  // judged by the connected learners' fingerprints.
  const bool reads_learners = role != v1::ROLE_LEARNER && !me.numerics.empty();
  const absl::Time now = clock_->Now();
  leases_.Seen(req.worker_id(), now);
  refusals->clear();
  std::vector<std::string> learners;
  bool learners_read = false;
  const std::vector<Job*> jobs = JobsInOrder();
  const size_t n = jobs.size();
  const size_t start = n == 0 ? 0 : round_robin_.load() % n;
  // Job index -> why `me` may not serve it (numerics).
  std::map<size_t, std::string> refused;
  // Leases from the job at `index` of `jobs`, whose lock is held.
  auto serve = [&](Job& job, size_t index) {
    job.mu.AssertHeld();
    // A stalled job's results could not be made durable: none of its
    // units until its writes go through again.
    if (job.meta.state() != v1::JOB_STATE_RUNNING || Stalled(job)) return false;
    const std::string& pinned = job.meta.numerics_fingerprint();
    if (reads_learners && pinned.empty() && !learners_read) {
      learners = leases_.ConnectedLearnerNumerics(now);
      learners_read = true;
    }
    NumericsAdmission admission = AdmitNumerics(
        job.id, pinned, me.numerics, role == v1::ROLE_LEARNER, learners);
    if (!admission.admit) {
      if (leases_.FirstRefusal(req.worker_id(), admission.refusal)) {
        Log("scoe-server", "worker %s (%s): %s", req.worker_id(), me.name,
            admission.refusal);
        if (news != nullptr) *news = true;
      }
      refused[index] = std::move(admission.refusal);
      return false;
    }
    if (LeaseFrom(job, req.worker_id(), role, r.max_units, req, answer) == 0)
      return false;
    if (admission.pin) {
      job.meta.set_numerics_fingerprint(me.numerics);
      Log("scoe-server",
          "job %s: pinned to numerics %s (its first unit went to %s %s, "
          "%s)",
          job.id, me.numerics,
          role == v1::ROLE_LEARNER ? "learner" : "evaluator", req.worker_id(),
          me.name);
      SaveMeta(job);
    }
    round_robin_.store((index + 1) % n);
    answer->response().set_lease_ms(absl::ToInt64Milliseconds(leases_.lease()));
    Touch(job);
    metrics_.lease_latency_seconds(role).Observe(
        absl::ToDoubleSeconds(clock_->Now() - r.arrived));
    return true;
  };
  // A job whose lock is held (a completion breeding its next generation, a
  // checkpoint, a job's end) is passed over first and waited for only if no
  // other job has work: a lease does not queue behind one busy job.
  std::vector<size_t> busy;
  for (size_t k = 0; k < n; ++k) {
    const size_t index = (start + k) % n;
    Job& job = *jobs[index];
    if (!job.mu.TryLock()) {
      busy.push_back(index);
      continue;
    }
    const bool leased = serve(job, index);
    job.mu.Unlock();
    if (leased) return true;
  }
  for (size_t index : busy) {
    Job& job = *jobs[index];
    absl::MutexLock job_lock(&job.mu);
    if (serve(job, index)) return true;
  }
  // In submission order.
  for (auto& [index, why] : refused) refusals->push_back(std::move(why));
  return false;
}

void Hub::AnswerEmpty(const LeaseRequest& r,
                      const std::vector<std::string>& refusals,
                      LeaseAnswer* answer) {
  for (const std::string& why : refusals) answer->response().add_refusals(why);
  if (!refusals.empty()) metrics_.numerics_refusals(r.me.role).Increment();
}

absl::Status Hub::Lease(const v1::LeaseUnitRequest& req, LeaseAnswer* answer) {
  absl::StatusOr<LeaseRequest> r = CheckLease(req);
  if (!r.ok()) return r.status();
  std::vector<std::string> refusals;
  bool news = false;
  while (true) {
    // Read before the pass: a unit queued after it moves the epoch, and the
    // wait below then returns at once.
    int64_t epoch;
    {
      absl::MutexLock lock(&work_mu_);
      epoch = work_epoch_;
    }
    if (LeasePass(*r, answer, &refusals, &news)) return absl::OkStatus();
    // A refusal the worker has not been told yet is answered now.
    if (news || shutdown_ || clock_->Now() >= r->give_up) break;
    absl::MutexLock lock(&work_mu_);
    while (work_epoch_ == epoch && !shutdown_ && clock_->Now() < r->give_up) {
      clock_->WaitWithDeadline(&work_mu_, &work_cv_, r->give_up);
    }
  }
  AnswerEmpty(*r, refusals, answer);
  return absl::OkStatus();
}

int64_t Hub::StartLease(const v1::LeaseUnitRequest& req, LeaseAnswer* answer,
                        LeaseDone done) {
  absl::StatusOr<LeaseRequest> r = CheckLease(req);
  if (!r.ok()) {
    done(r.status());
    return 0;
  }
  int64_t epoch;
  {
    absl::MutexLock lock(&work_mu_);
    epoch = work_epoch_;
  }
  std::vector<std::string> refusals;
  bool news = false;
  if (LeasePass(*r, answer, &refusals, &news)) {
    done(absl::OkStatus());
    return 0;
  }
  {
    absl::MutexLock lock(&work_mu_);
    // A refusal this worker has not been told yet is answered now, not at
    // the end of its wait: the worker says why it is not served at once.
    if (!news && !shutdown_ && poller_running_ && clock_->Now() < r->give_up) {
      const int64_t ticket = next_ticket_++;
      waiters_.emplace(ticket, Waiter{ticket, *std::move(r), answer,
                                      std::move(done), epoch});
      // The poller may be waiting for a later deadline than this one's.
      work_cv_.SignalAll();
      return ticket;
    }
  }
  AnswerEmpty(*r, refusals, answer);
  done(absl::OkStatus());
  return 0;
}

void Hub::CancelLease(int64_t ticket) {
  LeaseDone done;
  {
    absl::MutexLock lock(&work_mu_);
    auto it = waiters_.find(ticket);
    if (it == waiters_.end()) return;  // answered, or being answered
    done = std::move(it->second.done);
    waiters_.erase(it);
  }
  done(absl::CancelledError("the call was cancelled while it waited"));
}

void Hub::PollLoop() {
  while (true) {
    std::vector<Waiter> due;
    {
      absl::MutexLock lock(&work_mu_);
      while (true) {
        const absl::Time now = clock_->Now();
        absl::Time next = absl::InfiniteFuture();
        for (auto it = waiters_.begin(); it != waiters_.end();) {
          Waiter& w = it->second;
          if (shutdown_ || w.epoch != work_epoch_ || now >= w.r.give_up) {
            due.push_back(std::move(w));
            it = waiters_.erase(it);
          } else {
            next = std::min(next, w.r.give_up);
            ++it;
          }
        }
        if (!due.empty()) break;
        if (shutdown_) {
          poller_running_ = false;
          return;
        }
        clock_->WaitWithDeadline(&work_mu_, &work_cv_, next);
      }
    }
    std::vector<std::string> refusals;
    // (role, numerics) -> the epoch at which a pass for such a worker found
    // nothing. Whether a pass finds a unit depends on the worker only
    // through these (and every change that could make it find one moves the
    // epoch), so the other waiters of that kind wait on without a pass of
    // their own: one queued unit does not cost a pass per idle evaluator.
    std::map<std::pair<v1::Role, std::string>, int64_t> dry;
    for (Waiter& w : due) {
      int64_t epoch;
      {
        absl::MutexLock lock(&work_mu_);
        epoch = work_epoch_;
      }
      const auto kind = std::make_pair(w.r.me.role, w.r.me.numerics);
      auto d = dry.find(kind);
      const bool skip = d != dry.end() && d->second == epoch;
      if (!skip) {
        bool news = false;
        if (LeasePass(w.r, w.answer, &refusals, &news)) {
          w.done(absl::OkStatus());
          continue;
        }
        if (news) {  // told at once, not at the end of its wait
          AnswerEmpty(w.r, refusals, w.answer);
          w.done(absl::OkStatus());
          continue;
        }
        dry[kind] = epoch;
      }
      {
        absl::MutexLock lock(&work_mu_);
        if (!shutdown_ && clock_->Now() < w.r.give_up) {
          // A unit queued during the pass moved the epoch: the next round
          // passes again at once.
          w.epoch = epoch;
          const int64_t ticket = w.ticket;
          waiters_.emplace(ticket, std::move(w));
          continue;
        }
      }
      // Its wait is over. One that skipped passes once itself, for the
      // refusals it is told (or a unit queued meanwhile).
      if (skip && LeasePass(w.r, w.answer, &refusals)) {
        w.done(absl::OkStatus());
        continue;
      }
      AnswerEmpty(w.r, refusals, w.answer);
      w.done(absl::OkStatus());
    }
  }
}

absl::StatusOr<v1::LeaseUnitResponse> Hub::LeaseUnit(
    const v1::LeaseUnitRequest& req) {
  LeaseAnswer answer;
  if (absl::Status s = Lease(req, &answer); !s.ok()) return s;
  return answer.Copy();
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

namespace {

// Waits for a CompleteDone's answer (the synchronous CompleteUnit).
class CompleteWaiter {
 public:
  Hub::CompleteDone Done() {
    return [this](absl::StatusOr<v1::CompleteUnitResponse> r) {
      absl::MutexLock lock(&mu_);
      result_ = std::move(r);
      answered_ = true;
    };
  }
  absl::StatusOr<v1::CompleteUnitResponse> Wait() {
    absl::MutexLock lock(&mu_);
    mu_.Await(absl::Condition(&answered_));
    return std::move(result_);
  }

 private:
  absl::Mutex mu_;
  bool answered_ ABSL_GUARDED_BY(mu_) = false;
  absl::StatusOr<v1::CompleteUnitResponse> result_ ABSL_GUARDED_BY(mu_);
};

}  // namespace

absl::StatusOr<v1::CompleteUnitResponse> Hub::CompleteUnit(
    const v1::CompleteUnitRequest& req) {
  CompleteWaiter waiter;
  CompleteUnitImpl(req, nullptr, waiter.Done());
  return waiter.Wait();
}

absl::StatusOr<v1::CompleteUnitResponse> Hub::CompleteUnit(
    v1::CompleteUnitRequest&& req) {
  CompleteWaiter waiter;
  CompleteUnitImpl(req, req.mutable_result(), waiter.Done());
  return waiter.Wait();
}

void Hub::StartComplete(v1::CompleteUnitRequest&& req, CompleteDone done) {
  CompleteUnitImpl(req, req.mutable_result(), std::move(done));
}

void Hub::CompleteUnitImpl(const v1::CompleteUnitRequest& req,
                           UnitResult* taking, CompleteDone done) {
  const UnitResult& r = req.result();
  if (!r.has_train() && !r.has_eval()) {
    done(absl::InvalidArgumentError(absl::StrCat(
        "unit ", r.unit_id(), ": the result has neither train nor eval")));
    return;
  }
  const absl::Time arrived = clock_->Now();
  const v1::Role role = r.has_train() ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR;
  leases_.Seen(req.worker_id(), clock_->Now());
  auto found = LookUp(r.job_id());
  if (!found.ok()) {
    done(found.status());
    return;
  }
  Job& job = **found;
  // The result log's record, serialised before the job's lock and framed by
  // the store's writer. A training result's learner state (megabytes) is
  // left out of it: once accepted, it is written once, as the learner file
  // of the version it makes (which the record names), and the checkpoints
  // after it do not write it again.
  const bool learner_apart =
      taking != nullptr && taking->has_train() && taking->train().has_learner();
  std::string record;
  if (learner_apart) {
    LearnerState* state = taking->mutable_train()->release_learner();
    record = r.SerializeAsString();
    taking->mutable_train()->set_allocated_learner(state);
  } else {
    record = r.SerializeAsString();
  }
  absl::StatusOr<v1::CompleteUnitResponse> now_answer;
  {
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
        now_answer = resp;
      } else {
        metrics_.unknown_unit_completions().Increment();
        now_answer = absl::NotFoundError(absl::StrCat(
            "job ", job.id, ": unit ", r.unit_id(), " was never issued"));
      }
    } else if (absl::Status s = taking != nullptr
                                    ? job.coord->Complete(std::move(*taking))
                                    : job.coord->Complete(r);
               !s.ok()) {
      job.metrics.rejected->Increment();
      Log("scoe-server", "job %s: rejected result of unit %d from %s: %s",
          job.id, r.unit_id(), req.worker_id(), s.ToString());
      now_answer = s;
    } else {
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
      // Logged before Pump: a checkpoint it queues comes after the record
      // and includes it.
      const int64_t seq = job.next_seq++;
      ++job.logged_since_checkpoint;
      int64_t learner_version = 0;
      if (learner_apart) {
        learner_version = job.coord->model_version();
        store_.SaveLearner(job.id, learner_version,
                           job.coord->shared_learner());
        job.learner_on_disk = learner_version;
      }
      store_.AppendResult(
          job.id, seq, std::move(record), learner_version,
          [done, resp, job_id = job.id, unit = r.unit_id()](absl::Status s) {
            if (s.ok()) {
              done(resp);
              return;
            }
            done(absl::UnavailableError(absl::StrCat(
                "job ", job_id, ": unit ", unit, ": ", s.message(),
                " (it is retried; a later completion of the unit is a "
                "duplicate)")));
          });
      Pump(job);
      Touch(job);
      metrics_.complete_latency_seconds(role).Observe(
          absl::ToDoubleSeconds(clock_->Now() - arrived));
      return;
    }
  }
  done(std::move(now_answer));
}

absl::StatusOr<std::shared_ptr<const Model>> Hub::ModelAt(
    const v1::GetModelRequest& req) {
  auto found = LookUp(req.job_id());
  if (!found.ok()) return found.status();
  Job& job = **found;
  absl::MutexLock model_lock(&job.model_mu);
  if (job.model == nullptr || job.model->version() != req.version()) {
    return absl::FailedPreconditionError(
        absl::StrCat("job ", job.id, ": model version ", req.version(),
                     " is not the current one (",
                     job.model ? job.model->version() : -1, ")"));
  }
  metrics_.model_fetches().Increment();
  return job.model;
}

absl::StatusOr<v1::GetModelResponse> Hub::GetModel(
    const v1::GetModelRequest& req) {
  absl::StatusOr<std::shared_ptr<const Model>> model = ModelAt(req);
  if (!model.ok()) return model.status();
  // Copied outside the job's lock.
  v1::GetModelResponse resp;
  *resp.mutable_model() = **model;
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
