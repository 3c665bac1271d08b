// The Hub's startup, shutdown, threads and job lifecycle (hub.h); its
// WorkerService side is in hub_workers.cc, its JobService side in
// hub_jobs.cc.
#include "server/hub.h"

#include <algorithm>
#include <utility>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/base/log.h"
#include "common/runner/results_dir.h"
#include "rpc/job_state.h"
#include "server/result_log.h"

namespace scoe {

absl::Status ValidateHubOptions(const HubOptions& options) {
  const double seconds = absl::ToDoubleSeconds(options.checkpoint_every);
  if (!(seconds >= 0 && seconds <= 86400)) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint_every (--checkpoint-seconds) is ", seconds,
                     " s: must be 0..86400"));
  }
  if (options.checkpoint_every_units < 0 ||
      options.checkpoint_every_units > 100000000) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint_every_units (--checkpoint-units) is ",
                     options.checkpoint_every_units, ": must be 0..100000000"));
  }
  return absl::OkStatus();
}

Hub::Hub(HubOptions options)
    : options_(std::move(options)),
      clock_(options_.clock != nullptr ? options_.clock : Clock::Real()),
      store_(options_.data_dir, options_.write_retry, clock_),
      leases_(options_.lease, clock_),
      scheduler_(clock_) {}

Hub::~Hub() {
  Shutdown();
  if (reaper_.joinable()) reaper_.join();
  if (poller_.joinable()) poller_.join();
  scheduler_.Join();
  store_.Join();
}

absl::Status Hub::Start() {
  if (auto s = ValidateHubOptions(options_); !s.ok()) return s;
  if (auto s = store_.Open(); !s.ok()) return s;
  {
    absl::MutexLock lock(&mu_);
    for (const std::string& id : store_.JobIds()) {
      int64_t n;
      if (id.size() > 1 && id[0] == 'j' && absl::SimpleAtoi(id.substr(1), &n)) {
        next_job_ = std::max(next_job_, n + 1);
      }
      if (auto s = LoadJob(id); !s.ok())
        Log("scoe-server", "job %s: cannot load: %s", id, s.ToString());
    }
    // Submission order; jobs from before it was recorded (order 0) first,
    // j2 before j10.
    // No other thread runs yet: the jobs' metas are read without their
    // locks.
    std::sort(job_order_.begin(), job_order_.end(),
              [this](const std::string& a, const std::string& b)
                  ABSL_NO_THREAD_SAFETY_ANALYSIS {
                    mu_.AssertHeld();
                    const int64_t oa = jobs_[a]->meta.order();
                    const int64_t ob = jobs_[b]->meta.order();
                    if (oa != ob) return oa < ob;
                    return a.size() != b.size() ? a.size() < b.size() : a < b;
                  });
    for (const std::string& id : job_order_) {
      next_order_ = std::max(next_order_, jobs_[id]->meta.order() + 1);
      jobs_in_order_.push_back(jobs_[id].get());
    }
    for (const std::string& path : store_.SweepPaths()) {
      SweepRecord rec;
      absl::Status s = store_.ReadSweep(path, &rec);
      if (s.ok()) s = scheduler_.AddLoaded(path, std::move(rec));
      if (!s.ok()) {
        Log("scoe-server", "sweep %s: cannot load: %s",
            path.substr(path.rfind('/') + 1), s.ToString());
      }
    }
    scheduler_.SortLoaded();
  }
  reaper_ = std::thread([this]() { ReapLoop(); });
  {
    absl::MutexLock lock(&work_mu_);
    poller_running_ = true;
  }
  poller_ = std::thread([this]() { PollLoop(); });
  store_.StartWriter();
  scheduler_.StartThread([this]() { return StartNext(); });
  return absl::OkStatus();
}

absl::Status Hub::LoadJob(const std::string& id) {
  auto job = std::make_unique<Job>();
  job->id = id;
  // Not published yet; locked for the functions that require it.
  absl::MutexLock job_lock(&job->mu);
  job->run_start = clock_->Now();
  if (auto s = store_.ReadMeta(id, &job->meta); !s.ok()) {
    // Listed as failed, naming the file, rather than missing; the damaged
    // file is left as it is for a person to look at.
    job->meta.Clear();
    job->meta.set_job_id(id);
    job->meta.set_state(v1::JOB_STATE_FAILED);
    job->meta.set_error(absl::StrCat("cannot load: ", s.message()));
    Log("scoe-server", "job %s: %s", id, job->meta.error());
  }
  if (job->meta.state() == v1::JOB_STATE_RUNNING) {
    JobCheckpoint cp;
    std::vector<std::string> damaged;
    absl::Status s = store_.LoadCheckpoint(id, &cp, &damaged);
    if (s.ok() && !damaged.empty()) {
      Log("scoe-server",
          "job %s: %s; resuming from the previous checkpoint "
          "(checkpoint.prev.pb)",
          id, absl::StrJoin(damaged, "; "));
    }
    absl::StatusOr<std::unique_ptr<Coordinator>> c =
        s.ok() ? Coordinator::Restore(cp)
               : absl::StatusOr<std::unique_ptr<Coordinator>>(s);
    if (c.ok()) {
      job->coord = std::move(*c);
      job->boundary_saved = job->coord->boundaries();
      if (absl::Status r = ReplayLog(*job, cp.log_seq()); !r.ok()) {
        DropWork(*job);
        job->issued.clear();
        job->coord.reset();
        c = r;
      }
    }
    if (!c.ok()) {
      job->meta.set_state(v1::JOB_STATE_FAILED);
      job->meta.set_error(
          absl::StrCat("cannot resume: ", c.status().ToString()));
      Log("scoe-server", "job %s: %s", id, job->meta.error());
      SaveMeta(*job);
    } else {
      job->learner_saved = cp.model_version();
      job->meta.set_restarts(job->meta.restarts() + 1);
      absl::MutexLock model_lock(&job->model_mu);
      job->model = job->coord->shared_model();
      job->ran_here = true;
      Log("scoe-server",
          "job %s: resumed from checkpoint and %d logged results (phase %s, "
          "episodes %d, model version %d, restart %d)",
          id, job->next_seq - 1 - cp.log_seq(),
          Coordinator::PhaseName(job->coord->phase()), job->coord->episodes(),
          job->coord->model_version(), job->meta.restarts());
    }
  }
  Job& ref = *job;
  ref.metrics = metrics_.ForJob(id, ref.coord ? ref.coord->spec().mode()
                                    : ref.meta.has_spec()
                                        ? ref.meta.spec().mode()
                                        : ref.meta.final_status().mode());
  if (ref.coord) {
    ref.episodes_counted = ref.coord->episodes();
    ref.evals_counted = ref.coord->time().evaluations();
  }
  jobs_[id] = std::move(job);
  job_order_.push_back(id);
  if (ref.coord) {
    SaveMeta(ref);
    Pump(ref);
  }
  return absl::OkStatus();
}

absl::Status Hub::ReplayLog(Job& job, int64_t log_seq) {
  const std::string dir = store_.JobDir(job.id);
  absl::StatusOr<std::vector<LoggedResult>> log = ReadResultLog(dir);
  if (!log.ok()) return log.status();
  auto first = std::find_if(log->begin(), log->end(), [log_seq](const auto& r) {
    return r.seq > log_seq;
  });
  job.next_seq = log_seq + 1;
  if (first != log->end() && first->seq != log_seq + 1) {
    // The checkpoint is older than the log's start (checkpoint.pb was
    // damaged and checkpoint.prev.pb read instead): the records after it
    // are gone, so the ones left cannot be replayed. Their units are issued
    // again and give the same results.
    Log("scoe-server",
        "job %s: result log starts at record %d, after checkpoint's %d: "
        "records %d..%d are not replayed (their units are issued again)",
        job.id, log->front().seq, log_seq, first->seq, log->back().seq);
    store_.RemoveResultLog(job.id);
    store_.StartResultLog(job.id, job.next_seq);
    job.checkpoint_at = clock_->Now();
    return absl::OkStatus();
  }
  for (auto it = first; it != log->end(); ++it) {
    Issue(job);
    const int64_t unit = it->result.unit_id();
    const int64_t learner_version = it->learner_version;
    if (learner_version > 0) {
      // A training result logged without its learner state: it is in the
      // learner file the record names.
      if (absl::Status s =
              store_.LoadLearner(job.id, learner_version,
                                 it->result.mutable_train()->mutable_learner());
          !s.ok()) {
        return absl::DataLossError(absl::StrCat(
            "result log '", it->file, "' byte ", it->offset, ": record ",
            it->seq, " names learner version ", learner_version,
            ", which cannot be read: ", s.message()));
      }
    }
    if (absl::Status s = job.coord->Complete(std::move(it->result)); !s.ok()) {
      return absl::DataLossError(absl::StrCat(
          "result log '", it->file, "' byte ", it->offset, ": record ", it->seq,
          " cannot be replayed: ", s.message()));
    }
    if (learner_version > 0) {
      if (job.coord->model_version() != learner_version) {
        return absl::DataLossError(absl::StrCat(
            "result log '", it->file, "' byte ", it->offset, ": record ",
            it->seq, " names learner version ", learner_version,
            " but replaying it made version ", job.coord->model_version()));
      }
      job.learner_on_disk = learner_version;
    }
    job.out.erase(unit);
    job.queue.erase(std::remove(job.queue.begin(), job.queue.end(), unit),
                    job.queue.end());
    job.next_seq = it->seq + 1;
  }
  job.logged_since_checkpoint = job.next_seq - 1 - log_seq;
  job.checkpoint_at = clock_->Now();
  store_.StartResultLog(job.id, job.next_seq);
  return absl::OkStatus();
}

void Hub::Shutdown() {
  shutdown_ = true;
  {
    absl::MutexLock lock(&work_mu_);
    work_cv_.SignalAll();
    reap_cv_.SignalAll();
  }
  for (Job* job : JobsInOrder()) {
    absl::MutexLock lock(&job->mu);
    job->changed.SignalAll();
  }
  scheduler_.Shutdown();
  store_.Shutdown();  // the writer drains what is queued, then exits
}

Job* Hub::FindJob(const std::string& id) {
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : it->second.get();
}

absl::StatusOr<Job*> Hub::FindJobOrError(const std::string& id) {
  if (id.empty()) return absl::InvalidArgumentError("job_id is empty");
  Job* j = FindJob(id);
  if (j == nullptr)
    return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  return j;
}

absl::StatusOr<Job*> Hub::LookUp(const std::string& id) {
  absl::MutexLock lock(&mu_);
  return FindJobOrError(id);
}

std::vector<Job*> Hub::JobsInOrder() {
  absl::MutexLock lock(&mu_);
  return jobs_in_order_;
}

void Hub::Touch(Job& job) {
  ++job.seq;
  job.changed.SignalAll();
  UpdateJobMetrics(job);
}

void Hub::NotifyWork() {
  absl::MutexLock lock(&work_mu_);
  ++work_epoch_;
  work_cv_.SignalAll();
}

void Hub::UpdateServerMetrics() {
  const absl::Time now = clock_->Now();
  const int64_t coalesced = store_.Coalesced();
  metrics_.writes_coalesced().Increment(static_cast<double>(coalesced) -
                                        metrics_.writes_coalesced().Value());
  for (auto [counter, total] :
       {std::pair(&metrics_.result_log_appends(), store_.LogAppends()),
        std::pair(&metrics_.result_log_records(), store_.LogRecords())}) {
    counter->Increment(static_cast<double>(total) - counter->Value());
  }
  // Queue gauges here, not on every change: counting costs O(units
  // outstanding), and a snapshot of units of 1 has thousands.
  std::map<v1::JobState, int> by_state;
  for (Job* job : JobsInOrder()) {
    absl::MutexLock lock(&job->mu);
    UpdateQueueGauges(*job);
    by_state[job->meta.state()]++;
  }
  metrics_.connected_workers(v1::ROLE_LEARNER)
      .Set(leases_.Connected(v1::ROLE_LEARNER, now));
  metrics_.connected_workers(v1::ROLE_EVALUATOR)
      .Set(leases_.Connected(v1::ROLE_EVALUATOR, now));
  for (v1::JobState s :
       {v1::JOB_STATE_RUNNING, v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_FAILED,
        v1::JOB_STATE_CANCELLED, v1::JOB_STATE_QUEUED}) {
    metrics_.jobs(s).Set(by_state[s]);
  }
}

absl::Status Hub::WaitForWrites() {
  return store_.WaitForWrites(store_.WriteTicket());
}

void Hub::SaveMeta(Job& job) {
  v1::JobMeta m = job.meta;
  if (m.state() == v1::JOB_STATE_RUNNING) {
    m.set_wall_seconds(m.wall_seconds() +
                       absl::ToDoubleSeconds(clock_->Now() - job.run_start));
  }
  store_.SaveMeta(job.id, m);
}

void Hub::SaveCheckpoint(Job& job) {
  JobCheckpoint cp;
  // Never with the learner state: the store writes the coordinator's shared
  // one (serialised by its writer, off this lock), and only when its version
  // is not on disk yet (most phase boundaries, a generation or a snapshot,
  // do not train).
  job.coord->Save(&cp, /*with_learner=*/false);
  std::shared_ptr<const LearnerState> learner;
  const bool on_disk = job.coord->model_version() == job.learner_on_disk;
  if (job.coord->model_version() != job.learner_saved && !on_disk)
    learner = job.coord->shared_learner();
  // Every result logged so far is in it: it is taken right after a
  // completion (or at the job's start), under the lock that numbers them.
  cp.set_log_seq(job.next_seq - 1);
  job.learner_saved =
      store_.SaveCheckpoint(job.id, std::move(cp), job.learner_saved,
                            std::move(learner), job.next_seq, on_disk);
  job.boundary_saved = job.coord->boundaries();
  job.logged_since_checkpoint = 0;
  job.checkpoint_at = clock_->Now();
  SaveMeta(job);
}

void Hub::Pump(Job& job) {
  if (!job.coord || job.meta.state() != v1::JOB_STATE_RUNNING) return;
  Coordinator& c = *job.coord;
  {
    // Shared with the coordinator, not copied: a new version is a new
    // object.
    absl::MutexLock model_lock(&job.model_mu);
    job.model = c.shared_model();
  }
  // A checkpoint records the state at the start of the current phase, so
  // one is worth taking only at a new phase boundary; the results between
  // two are in the log.
  if (c.boundaries() != job.boundary_saved &&
      (c.done() ||
       job.logged_since_checkpoint >= options_.checkpoint_every_units ||
       clock_->Now() - job.checkpoint_at >= options_.checkpoint_every)) {
    SaveCheckpoint(job);
  }
  if (c.done()) {
    EndJob(job);
    return;
  }
  Issue(job);
  if (job.out.empty()) {
    Finish(job, v1::JOB_STATE_FAILED,
           c.status().ok() ? "coordinator has no work but is not done"
                           : std::string(c.status().message()));
  }
}

void Hub::Issue(Job& job) {
  std::vector<SharedUnit> units = job.coord->TakeSharedUnits();
  for (SharedUnit& u : units) {
    u.unit.set_job_id(job.id);  // the coordinator does not know its id
    const int64_t id = u.unit.unit_id();
    job.issued.insert(id);
    job.queue.push_back(id);
    job.out[id] = Job::Outstanding{std::move(u.unit), std::move(u.learner), 0};
  }
  if (!units.empty()) NotifyWork();
}

void Hub::EndJob(Job& job) {
  // One thread writes; a Pump that comes meanwhile (a retry, a late
  // completion) leaves the job's end to it.
  if (job.results_writing) return;
  job.results_writing = true;
  // A finished coordinator no longer changes: its results are written from
  // it without the job's lock, so that the job's status, the Lab and the
  // writer are not held up by the results directory (a Cancel meanwhile
  // drops job.coord; this reference keeps it alive).
  const std::shared_ptr<const Coordinator> coord = job.coord;
  const std::string dir = store_.ResultsDir(job.id);
  job.mu.Unlock();
  const absl::Status s = WriteResults(*coord, dir);
  job.mu.Lock();
  job.results_writing = false;
  if (job.coord != coord || job.meta.state() != v1::JOB_STATE_RUNNING) {
    return;  // cancelled while its results were written
  }
  const absl::Time now = clock_->Now();
  if (!s.ok()) {
    // Disk full or an I/O error: the job waits, done, and the reaper tries
    // again (the same bytes: the coordinator no longer changes).
    if (!job.results_pending) {
      job.stall.set_file(dir);
      job.stall.set_since_unix(absl::ToUnixSeconds(now));
      Log("scoe-server",
          "job %s: write failed: %s: results not written, retrying in %s",
          job.id, s.ToString(),
          absl::FormatDuration(options_.write_retry.DelayAfter(1)));
    }
    job.results_pending = true;
    job.stall.set_error(std::string(s.message()));
    job.stall.set_attempts(job.stall.attempts() + 1);
    job.results_retry =
        now + options_.write_retry.DelayAfter(job.stall.attempts());
    return;
  }
  if (job.results_pending) {
    Log("scoe-server", "job %s: results written after %d failed attempts",
        job.id, job.stall.attempts());
    job.results_pending = false;
    job.stall.Clear();
  }
  Finish(job, v1::JOB_STATE_SUCCEEDED, "");
}

void Hub::DropWork(Job& job) {
  leases_.DropJob(job.id);
  job.queue.clear();
  job.out.clear();
}

void Hub::Finish(Job& job, v1::JobState state, const std::string& error) {
  const bool was_running = job.meta.state() == v1::JOB_STATE_RUNNING;
  DropWork(job);
  job.meta.set_state(state);
  job.meta.set_error(error);
  if (was_running) {
    job.meta.set_wall_seconds(
        job.meta.wall_seconds() +
        absl::ToDoubleSeconds(clock_->Now() - job.run_start));
  }
  *job.meta.mutable_final_status() = StatusOf(job, clock_->Now());
  SaveMeta(job);
  Log("scoe-server", "job %s: %s%s%s (%.1f s wall)", job.id,
      rpc::JobStateName(state), error.empty() ? "" : ": ", error,
      job.meta.wall_seconds());
  Touch(job);
  // A finished job is served from its meta and its results directory; its
  // coordinator (learner state, replay buffer, test set) is freed, so a long
  // sweep does not hold every finished job in memory.
  job.coord.reset();
  scheduler_.Wake();
}

void Hub::SyncStalls(absl::Time now) {
  const std::map<std::string, JobStore::Stall> stalls = store_.Stalls();
  bool cleared = false;
  for (Job* job : JobsInOrder()) {
    absl::MutexLock job_lock(&job->mu);
    if (job->results_pending && !job->coord) {  // cancelled meanwhile
      job->results_pending = false;
      job->stall.Clear();
      Touch(*job);
      continue;
    }
    if (job->results_pending) {
      if (now >= job->results_retry) {
        Pump(*job);
        Touch(*job);
      }
      continue;
    }
    auto it = stalls.find(job->id);
    if (it == stalls.end()) {
      if (Stalled(*job)) {
        job->stall.Clear();
        Touch(*job);
        cleared = true;
      }
      continue;
    }
    const JobStore::Stall& st = it->second;
    if (job->stall.attempts() == st.attempts && job->stall.file() == st.file)
      continue;
    job->stall.set_file(st.file);
    job->stall.set_error(st.error);
    job->stall.set_since_unix(absl::ToUnixSeconds(st.since));
    job->stall.set_attempts(st.attempts);
    Touch(*job);
  }
  if (cleared) NotifyWork();  // their units may be leased again
}

void Hub::ReapLoop() {
  absl::Time last_server_metrics = absl::InfinitePast();
  while (true) {
    {
      absl::MutexLock lock(&work_mu_);
      if (!shutdown_) {
        clock_->WaitWithDeadline(&work_mu_, &reap_cv_,
                                 clock_->Now() + absl::Milliseconds(100));
      }
      if (shutdown_) return;
    }
    const absl::Time now = clock_->Now();
    ExpireLeases(now);
    if (now - last_server_metrics >= absl::Milliseconds(100)) {
      SyncStalls(now);  // O(jobs): at most every 100 ms too
      UpdateServerMetrics();
      last_server_metrics = now;
    }
  }
}

}  // namespace scoe
