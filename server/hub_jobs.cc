// The Hub's JobService side (hub.h): submitting, watching, listing,
// cancelling and fetching jobs; sweeps and the starter's step that starts
// their queued jobs.
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/file_io.h"
#include "common/base/log.h"
#include "common/experiment/sweep.h"
#include "rpc/job_state.h"
#include "server/hub.h"

namespace scoe {

namespace {

// spec.textproto is for people: a certify job's weights stay in its
// checkpoint (as its spec's certify_model).
JobSpec SpecForPeople(JobSpec spec) {
  if (spec.has_certify_model()) spec.mutable_certify_model()->clear_params();
  return spec;
}

}  // namespace

absl::StatusOr<v1::SubmitResponse> Hub::Submit(const v1::SubmitRequest& req) {
  // Creating a coordinator solves the test set: outside the lock.
  auto c = Coordinator::Create(req.spec());
  if (!c.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("invalid job spec: ", c.status().message()));
  }
  v1::SubmitResponse resp;
  auto job = std::make_unique<Job>();
  int64_t order;
  {
    absl::MutexLock lock(&mu_);
    job->id = absl::StrCat("j", next_job_++);
    order = next_order_++;
  }
  if (auto s = store_.MakeJobDir(job->id); !s.ok()) return s;
  Job& ref = *job;
  ref.metrics = metrics_.ForJob(ref.id, (*c)->spec().mode());
  {
    // Not published yet: its first checkpoint (the learner state copied and
    // serialised) is taken under its own lock alone.
    absl::MutexLock job_lock(&ref.mu);
    ref.coord = std::move(*c);
    ref.ran_here = true;
    ref.meta.set_job_id(ref.id);
    ref.meta.set_state(v1::JOB_STATE_RUNNING);
    ref.meta.set_submitted_unix(absl::ToUnixSeconds(clock_->Now()));
    ref.meta.set_order(order);
    ref.run_start = clock_->Now();
    store_.SaveSpec(ref.id, SpecForPeople(ref.coord->spec()));
    SaveCheckpoint(ref);
    resp.set_job_id(ref.id);
    *resp.mutable_spec() = ref.coord->spec();
    Log("scoe-server",
        "job %s: submitted (%s, seed %d, %d episodes, name '%s')", ref.id,
        ref.coord->spec().mode(), ref.coord->spec().seed(),
        ref.coord->spec().episodes(), ref.coord->spec().name());
  }
  {
    absl::MutexLock lock(&mu_);
    jobs_in_order_.push_back(&ref);
    job_order_.push_back(ref.id);
    jobs_[ref.id] = std::move(job);
  }
  {
    absl::MutexLock job_lock(&ref.mu);
    Pump(ref);
    Touch(ref);
  }
  // Durable before the client hears the id.
  if (absl::Status s = store_.WaitForWrites(store_.WriteTicket()); !s.ok()) {
    return absl::UnavailableError(absl::StrCat(
        "job ", resp.job_id(), " is accepted but not durable: ", s.message(),
        "; it runs once its files can be written (and is lost if the server "
        "stops before)"));
  }
  return resp;
}

absl::StatusOr<v1::JobStatus> Hub::Get(const std::string& job_id) {
  auto found = LookUp(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  absl::MutexLock job_lock(&job.mu);
  return StatusOf(job, clock_->Now());
}

absl::StatusOr<v1::JobStatus> Hub::WaitForChange(const std::string& job_id,
                                                 int64_t* seq,
                                                 absl::Duration timeout) {
  const absl::Time deadline = clock_->Now() + timeout;
  auto found = LookUp(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  absl::MutexLock job_lock(&job.mu);
  while (job.seq <= *seq && !shutdown_ && clock_->Now() < deadline) {
    clock_->WaitWithDeadline(&job.mu, &job.changed, deadline);
  }
  *seq = job.seq;
  return StatusOf(job, clock_->Now());
}

v1::ListResponse Hub::List() {
  v1::ListResponse resp;
  for (Job* job : JobsInOrder()) {
    absl::MutexLock job_lock(&job->mu);
    *resp.add_jobs() = StatusOf(*job, clock_->Now());
  }
  return resp;
}

absl::StatusOr<v1::JobStatus> Hub::Cancel(const std::string& job_id) {
  auto found = LookUp(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  absl::MutexLock job_lock(&job.mu);
  if (job.meta.state() == v1::JOB_STATE_RUNNING ||
      job.meta.state() == v1::JOB_STATE_QUEUED) {
    Finish(job, v1::JOB_STATE_CANCELLED, "cancelled by request");
  }
  return StatusOf(job, clock_->Now());
}

absl::StatusOr<v1::FetchResultsResponse> Hub::FetchResults(
    const std::string& job_id) {
  {
    auto found = LookUp(job_id);
    if (!found.ok()) return found.status();
    Job& job = **found;
    absl::MutexLock job_lock(&job.mu);
    if (job.meta.state() != v1::JOB_STATE_SUCCEEDED) {
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", job.id, " is ", rpc::JobStateName(job.meta.state()),
          ": results exist once it has succeeded"));
    }
  }
  // Results are written once, before the job is marked succeeded: no lock
  // needed.
  return store_.ReadResults(job_id);
}

namespace {

// What the Lab shows beyond the curve: the fitness, the model version, the
// curriculum's buffer and the latest certification. Called with the job's
// lock held;
// these are small (the buffer holds at most a few thousand levels).
void CopyLabExtras(const Coordinator& c, JobCheckpoint* cp) {
  cp->set_model_version(c.model_version());
  cp->set_episodes(c.episodes());
  cp->mutable_fitness()->Add(c.fitness().begin(), c.fitness().end());
  *cp->mutable_curriculum_state()->mutable_buffer() =
      c.curriculum_state().buffer();
  if (c.last_certify().scenarios() > 0) {
    *cp->mutable_last_certify() = c.last_certify();
  }
}

}  // namespace

absl::StatusOr<JobCheckpoint> Hub::Progress(const std::string& job_id) {
  JobCheckpoint cp;
  int64_t ticket = 0;
  {
    auto found = LookUp(job_id);
    if (!found.ok()) return found.status();
    Job& job = **found;
    absl::MutexLock job_lock(&job.mu);
    if (job.coord) {
      const Coordinator& c = *job.coord;
      *cp.mutable_spec() = c.spec();
      cp.mutable_curve()->Add(c.curve().begin(), c.curve().end());
      cp.mutable_hardest()->Add(c.hardest().begin(), c.hardest().end());
      cp.mutable_rounds()->Add(c.rounds().begin(), c.rounds().end());
      cp.mutable_population()->Add(c.population().begin(),
                                   c.population().end());
      CopyLabExtras(c, &cp);
      return cp;
    }
    // The spec of a sweep job (JobMeta.spec); empty for others.
    *cp.mutable_spec() = job.meta.spec();
    if (job.meta.state() == v1::JOB_STATE_QUEUED || job.starting) return cp;
    ticket = store_.WriteTicket();
  }
  // The final checkpoint was queued before the job was marked finished, and
  // the writer may not have written it yet.
  // A stalled final checkpoint: the one before it is what the disk has.
  store_.WaitForWrites(ticket).IgnoreError();
  JobCheckpoint disk;
  // A job that ended before its first checkpoint has nothing more to show.
  if (!store_.ReadCheckpointOnly(job_id, &disk).ok()) return cp;
  *cp.mutable_spec() = disk.spec();
  *cp.mutable_curve() = disk.curve();
  *cp.mutable_hardest() = disk.hardest();
  *cp.mutable_rounds() = disk.rounds();
  *cp.mutable_population() = disk.population();
  *cp.mutable_fitness() = disk.fitness();
  cp.set_model_version(disk.model_version());
  cp.set_episodes(disk.episodes());
  *cp.mutable_curriculum_state()->mutable_buffer() =
      disk.curriculum_state().buffer();
  *cp.mutable_last_certify() = disk.last_certify();
  return cp;
}

absl::StatusOr<std::shared_ptr<const Model>> Hub::CurrentModel(
    const std::string& job_id) {
  auto found = LookUp(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  {
    absl::MutexLock job_lock(&job.mu);
    {
      absl::MutexLock model_lock(&job.model_mu);
      if (job.model != nullptr) return job.model;
    }
    if (job.meta.state() != v1::JOB_STATE_SUCCEEDED) {
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", job.id, " is ", rpc::JobStateName(job.meta.state()),
          " and has no model yet"));
    }
  }
  // A succeeded job of an earlier server run: its results directory's model
  // (written once, before the job was marked succeeded), read outside the
  // job's lock.
  const std::string path = store_.ResultsDir(job_id) + "/model.pb";
  auto bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  auto model = std::make_shared<Model>();
  if (!model->ParseFromString(*bytes)) {
    return absl::DataLossError(absl::StrCat(path, ": not a Model"));
  }
  absl::MutexLock model_lock(&job.model_mu);
  if (job.model == nullptr) job.model = model;
  return job.model;
}

std::vector<LeaseTable::WorkerView> Hub::Workers() {
  return leases_.Workers(clock_->Now());
}

// ---- sweeps ----

bool Hub::StartNext() {
  Job* next_job = nullptr;
  JobSpec spec;
  {
    absl::MutexLock lock(&mu_);
    if (shutdown_) return false;
    std::vector<SweepScheduler::Slot> slots;
    slots.reserve(jobs_in_order_.size());
    for (Job* j : jobs_in_order_) {
      absl::MutexLock job_lock(&j->mu);
      slots.push_back({j->meta.state(), j->starting});
    }
    const std::optional<size_t> next = SweepScheduler::NextToStart(
        slots, leases_.Connected(v1::ROLE_LEARNER, clock_->Now()));
    if (!next) return false;
    // Jobs are never removed: the pointer stays valid.
    next_job = jobs_in_order_[*next];
    absl::MutexLock job_lock(&next_job->mu);
    next_job->starting = true;
    spec = next_job->meta.spec();
  }
  Job& job = *next_job;
  auto c = Coordinator::Create(spec);
  {
    absl::MutexLock job_lock(&job.mu);
    job.starting = false;
    if (job.meta.state() != v1::JOB_STATE_QUEUED) return true;  // cancelled
    if (!c.ok()) {
      Finish(job, v1::JOB_STATE_FAILED,
             absl::StrCat("cannot start: ", c.status().message()));
      return true;
    }
    job.coord = std::move(*c);
    job.ran_here = true;
    job.boundary_saved = -1;
    job.learner_saved = -1;
    job.learner_on_disk = -1;
    // job.next_seq goes on from an earlier run's: a result of that run
    // still queued when ForgetRun removed its log lands in a segment older
    // than this run's first checkpoint, which removes it.
    job.episodes_counted = 0;
    job.evals_counted = 0;
    job.meta.set_state(v1::JOB_STATE_RUNNING);
    job.run_start = clock_->Now();
    store_.SaveSpec(job.id, job.coord->spec());
    SaveCheckpoint(job);
  }
  int running = 0;
  for (Job* j : JobsInOrder()) {
    absl::MutexLock job_lock(&j->mu);
    running += j->meta.state() == v1::JOB_STATE_RUNNING;
  }
  Log("scoe-server",
      "job %s: started from the queue (%s, seed %d, %d episodes, name "
      "'%s'); %d running, %d learners connected",
      job.id, spec.mode(), spec.seed(), spec.episodes(), spec.name(), running,
      leases_.Connected(v1::ROLE_LEARNER, clock_->Now()));
  absl::MutexLock job_lock(&job.mu);
  Pump(job);
  Touch(job);
  return true;
}

void Hub::Requeue(Job& job, const JobSpec& spec) {
  DropWork(job);
  job.coord.reset();
  {
    absl::MutexLock model_lock(&job.model_mu);
    job.model.reset();
  }
  job.issued.clear();
  job.meta.set_state(v1::JOB_STATE_QUEUED);
  job.meta.clear_error();
  job.meta.clear_final_status();
  job.meta.set_wall_seconds(0);
  job.meta.set_restarts(0);
  *job.meta.mutable_spec() = spec;
  // The earlier run's checkpoint and learner files would only mislead.
  store_.ForgetRun(job.id);
  SaveMeta(job);
  Log("scoe-server", "job %s: queued again", job.id);
  Touch(job);
}

absl::StatusOr<v1::SubmitSweepResponse> Hub::SubmitSweep(
    const v1::SubmitSweepRequest& req) {
  // Resolving every job's spec: outside the lock.
  auto sweep = ExpandSweep(req.sweep());
  if (!sweep.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("invalid sweep: ", sweep.status().message()));
  }
  v1::SubmitSweepResponse resp;
  int64_t ticket;
  {
    absl::MutexLock lock(&mu_);
    // A job id names one computation: check them all before changing
    // anything.
    for (const SweepJob& sj : sweep->jobs) {
      Job* j = FindJob(sj.id);
      if (j == nullptr) continue;
      absl::MutexLock job_lock(&j->mu);
      const JobSpec& have = j->coord ? j->coord->spec() : j->meta.spec();
      if (JobIdentityBytes(have) != JobIdentityBytes(sj.spec)) {
        return absl::InternalError(
            absl::StrCat("job ", sj.id, " (", sj.label,
                         ") exists with a different spec: a hash collision"));
      }
    }
    resp.set_sweep_id(sweep->id);
    for (const SweepJob& sj : sweep->jobs) {
      if (Job* j = FindJob(sj.id); j != nullptr) {
        absl::MutexLock job_lock(&j->mu);
        const v1::JobState st = j->meta.state();
        if (st == v1::JOB_STATE_FAILED || st == v1::JOB_STATE_CANCELLED) {
          Requeue(*j, sj.spec);
          resp.set_requeued(resp.requeued() + 1);
        } else {
          resp.set_kept(resp.kept() + 1);
        }
        continue;
      }
      auto job = std::make_unique<Job>();
      job->id = sj.id;
      if (auto s = store_.MakeJobDir(job->id); !s.ok()) return s;
      job->metrics = metrics_.ForJob(job->id, sj.spec.mode());
      Job& ref = *job;
      {
        absl::MutexLock job_lock(&ref.mu);
        ref.meta.set_job_id(ref.id);
        ref.meta.set_state(v1::JOB_STATE_QUEUED);
        ref.meta.set_submitted_unix(absl::ToUnixSeconds(clock_->Now()));
        ref.meta.set_order(next_order_++);
        *ref.meta.mutable_spec() = sj.spec;
        SaveMeta(ref);
        Touch(ref);
      }
      job_order_.push_back(ref.id);
      jobs_in_order_.push_back(&ref);
      jobs_[ref.id] = std::move(job);
      resp.set_created(resp.created() + 1);
    }
    bool known = false;
    const SweepRecord rec = scheduler_.Record(
        *sweep, req.sweep(), absl::ToUnixSeconds(clock_->Now()), &known);
    resp.set_known(known);
    // After the jobs' metas: a sweep record never names a job not on disk.
    store_.SaveSweep(rec);
    Log("scoe-server",
        "sweep %s: %s (%d jobs: %d created, %d kept, %d queued again)",
        sweep->id, resp.known() ? "submitted again" : "submitted",
        sweep->jobs.size(), resp.created(), resp.kept(), resp.requeued());
    scheduler_.Wake();
    ticket = store_.WriteTicket();
  }
  if (absl::Status s = store_.WaitForWrites(ticket); !s.ok()) {
    return absl::UnavailableError(
        absl::StrCat("sweep ", resp.sweep_id(),
                     " is accepted but not durable: ", s.message(),
                     "; its writes are retried (and lost if the server "
                     "stops before they succeed)"));
  }
  return resp;
}

v1::SweepStatus Hub::SweepStatusOf(const SweepRecord& rec) const {
  v1::SweepStatus st;
  *st.mutable_sweep() = rec;
  for (const SweepJobRecord& r : rec.jobs()) {
    v1::JobStatus* j = st.add_jobs();
    auto it = jobs_.find(r.job_id());
    if (it != jobs_.end()) {
      absl::MutexLock job_lock(&it->second->mu);
      *j = StatusOf(*it->second, clock_->Now());
    } else {
      j->set_job_id(r.job_id());
      j->set_error("not in the data directory");
    }
  }
  return st;
}

absl::StatusOr<v1::SweepStatus> Hub::GetSweep(const std::string& sweep_id) {
  if (sweep_id.empty()) return absl::InvalidArgumentError("sweep_id is empty");
  absl::MutexLock lock(&mu_);
  const std::optional<SweepRecord> rec = scheduler_.Find(sweep_id);
  if (!rec) {
    return absl::NotFoundError(
        absl::StrCat("sweep '", sweep_id, "' not found"));
  }
  return SweepStatusOf(*rec);
}

v1::ListSweepsResponse Hub::ListSweeps() {
  absl::MutexLock lock(&mu_);
  v1::ListSweepsResponse resp;
  for (const SweepRecord& rec : scheduler_.All())
    *resp.add_sweeps() = SweepStatusOf(rec);
  return resp;
}

}  // namespace scoe
