// scoe-server's state: jobs, queue, leases, model store, data directory.
#include "server/hub.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "common/base/file_io.h"
#include "common/base/log.h"
#include "common/base/text_proto.h"
#include "common/experiment/sweep.h"
#include "common/runner/results_dir.h"
#include "rpc/job_state.h"
#include "rpc/transport.h"

namespace scoe {
namespace {

std::string LearnerPath(const std::string& dir, int64_t version) {
  return absl::StrCat(dir, "/learner-", version, ".pb");
}

bool RoleMatches(v1::Role role, const WorkUnit& u) {
  return role == v1::ROLE_LEARNER ? u.has_train() : u.has_eval();
}

constexpr int kMaxWaitMs = 30000;
// Cap of LeaseUnitRequest.max_units.
constexpr int kMaxUnitsPerLease = 64;

}  // namespace

Hub::Hub(HubOptions options)
    : options_(std::move(options)),
      started_(absl::Now()),
      incarnation_(absl::StrCat(absl::Hex(
          static_cast<uint32_t>(absl::ToUnixNanos(absl::Now()) ^
                                (static_cast<int64_t>(getpid()) << 20))))) {}

Hub::~Hub() {
  Shutdown();
  if (reaper_.joinable()) reaper_.join();
  if (starter_.joinable()) starter_.join();
  if (writer_.joinable()) writer_.join();
}

absl::Status Hub::Start() {
  if (options_.data_dir.empty())
    return absl::InvalidArgumentError("--data-dir is required");
  if (auto s = MakeDirs(options_.data_dir); !s.ok()) return s;
  if (auto s = MakeDirs(options_.data_dir + "/jobs"); !s.ok()) return s;
  if (auto s = MakeDirs(options_.data_dir + "/sweeps"); !s.ok()) return s;
  {
    absl::MutexLock lock(&mu_);
    for (const std::string& id : ListDir(options_.data_dir + "/jobs")) {
      int64_t n;
      if (id.size() > 1 && id[0] == 'j' && absl::SimpleAtoi(id.substr(1), &n)) {
        next_job_ = std::max(next_job_, n + 1);
      }
      if (auto s = LoadJob(id); !s.ok())
        Log("scoe-server", "job %s: cannot load: %s", id, s.ToString());
    }
    // Submission order; jobs from before it was recorded (order 0) first,
    // j2 before j10.
    std::sort(job_order_.begin(), job_order_.end(),
              [this](const std::string& a, const std::string& b) {
                mu_.AssertHeld();
                const int64_t oa = jobs_[a]->meta.order();
                const int64_t ob = jobs_[b]->meta.order();
                if (oa != ob) return oa < ob;
                return a.size() != b.size() ? a.size() < b.size() : a < b;
              });
    for (const std::string& id : job_order_) {
      next_order_ = std::max(next_order_, jobs_[id]->meta.order() + 1);
    }
    for (const std::string& name : ListDir(options_.data_dir + "/sweeps")) {
      if (name.size() < 4 || name.substr(name.size() - 3) != ".pb") continue;
      const std::string path = options_.data_dir + "/sweeps/" + name;
      if (auto s = LoadSweep(path); !s.ok())
        Log("scoe-server", "sweep %s: cannot load: %s", name, s.ToString());
    }
    std::sort(sweep_order_.begin(), sweep_order_.end(),
              [this](const std::string& a, const std::string& b) {
                mu_.AssertHeld();
                const int64_t ta = sweeps_[a].submitted_unix();
                const int64_t tb = sweeps_[b].submitted_unix();
                return ta != tb ? ta < tb : a < b;
              });
  }
  reaper_ = std::thread([this]() { ReapLoop(); });
  writer_ = std::thread([this]() { WriteLoop(); });
  starter_ = std::thread([this]() { StartLoop(); });
  return absl::OkStatus();
}

absl::Status Hub::LoadSweep(const std::string& path) {
  SweepRecord rec;
  if (auto s = ReadBinaryProto(path, &rec); !s.ok()) return s;
  if (rec.sweep_id().empty() || sweeps_.count(rec.sweep_id())) {
    return absl::DataLossError(absl::StrCat(
        "'", path, "' names sweep '", rec.sweep_id(), "' (empty or twice)"));
  }
  sweep_order_.push_back(rec.sweep_id());
  sweeps_[rec.sweep_id()] = std::move(rec);
  return absl::OkStatus();
}

absl::Status Hub::LoadJob(const std::string& id) {
  auto job = std::make_unique<Job>();
  job->id = id;
  job->dir = absl::StrCat(options_.data_dir, "/jobs/", id);
  if (auto s = ReadBinaryProto(job->dir + "/meta.pb", &job->meta); !s.ok())
    return s;
  job->run_start = absl::Now();
  if (job->meta.state() == v1::JOB_STATE_RUNNING) {
    JobCheckpoint cp;
    absl::Status s = ReadBinaryProto(job->dir + "/checkpoint.pb", &cp);
    if (s.ok())
      s = ReadBinaryProto(LearnerPath(job->dir, cp.model_version()),
                          cp.mutable_learner());
    absl::StatusOr<std::unique_ptr<Coordinator>> c =
        s.ok() ? Coordinator::Restore(cp)
               : absl::StatusOr<std::unique_ptr<Coordinator>>(s);
    if (!c.ok()) {
      job->meta.set_state(v1::JOB_STATE_FAILED);
      job->meta.set_error(
          absl::StrCat("cannot resume: ", c.status().ToString()));
      Log("scoe-server", "job %s: %s", id, job->meta.error());
      SaveMeta(*job).IgnoreError();
    } else {
      job->coord = std::move(*c);
      job->boundary_saved = job->coord->boundaries();
      job->learner_saved = cp.model_version();
      job->meta.set_restarts(job->meta.restarts() + 1);
      job->model = std::make_shared<const Model>(job->coord->model());
      job->ran_here = true;
      Log("scoe-server",
          "job %s: resumed from checkpoint (phase %s, episodes %d, model "
          "version %d, "
          "restart %d)",
          id, Coordinator::PhaseName(job->coord->phase()),
          job->coord->episodes(), job->coord->model_version(),
          job->meta.restarts());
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
    SaveMeta(ref).IgnoreError();
    Pump(ref);
  }
  return absl::OkStatus();
}

void Hub::Shutdown() {
  absl::MutexLock lock(&mu_);
  shutdown_ = true;
  work_cv_.SignalAll();
  progress_cv_.SignalAll();
  start_cv_.SignalAll();
  write_cv_.SignalAll();  // the writer drains what is queued, then exits
}

Hub::Job* Hub::FindJob(const std::string& id) {
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : it->second.get();
}

absl::StatusOr<Hub::Job*> Hub::FindJobOrError(const std::string& id) {
  if (id.empty()) return absl::InvalidArgumentError("job_id is empty");
  Job* j = FindJob(id);
  if (j == nullptr)
    return absl::NotFoundError(absl::StrCat("job '", id, "' not found"));
  return j;
}

void Hub::Touch(Job& job) {
  ++job.seq;
  progress_cv_.SignalAll();
  UpdateJobMetrics(job);
}

void Hub::UpdateJobMetrics(Job& job) {
  if (job.metrics.episodes == nullptr || !job.coord) return;
  const TimeBreakdown& t = job.coord->time();
  // Counters only go up: what was done before this server run is not
  // counted again.
  if (job.coord->episodes() > job.episodes_counted) {
    job.metrics.episodes->Increment(job.coord->episodes() -
                                    job.episodes_counted);
    job.episodes_counted = job.coord->episodes();
  }
  if (t.evaluations() > job.evals_counted) {
    job.metrics.evaluations->Increment(t.evaluations() - job.evals_counted);
    job.evals_counted = t.evaluations();
  }
  job.metrics.cache_hit_ratio->Set(
      t.cache_hits() / std::max(1.0, 1.0 * t.cache_hits() + t.evaluations()));
}

int Hub::ConnectedWorkers(v1::Role role, absl::Time now) const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.role == role && Connected(w, now);
  return n;
}

void Hub::UpdateServerMetrics() {
  const absl::Time now = absl::Now();
  // Queue gauges here, not on every change: counting costs O(units
  // outstanding), and a snapshot of units of 1 has thousands.
  for (const auto& [id, job] : jobs_) {
    std::array<int, 2> queued{}, leased{};
    for (const auto& [uid, o] : job->out) {
      (o.lease_id != 0 ? leased : queued)[o.unit.has_train() ? 0 : 1]++;
    }
    for (int r = 0; r < 2; ++r) {
      job->metrics.queue_depth[r]->Set(queued[r]);
      job->metrics.units_leased[r]->Set(leased[r]);
    }
  }
  metrics_.connected_workers(v1::ROLE_LEARNER)
      .Set(ConnectedWorkers(v1::ROLE_LEARNER, now));
  metrics_.connected_workers(v1::ROLE_EVALUATOR)
      .Set(ConnectedWorkers(v1::ROLE_EVALUATOR, now));
  std::map<v1::JobState, int> by_state;
  for (const auto& [id, j] : jobs_) by_state[j->meta.state()]++;
  for (v1::JobState s :
       {v1::JOB_STATE_RUNNING, v1::JOB_STATE_SUCCEEDED, v1::JOB_STATE_FAILED,
        v1::JOB_STATE_CANCELLED, v1::JOB_STATE_QUEUED}) {
    metrics_.jobs(s).Set(by_state[s]);
  }
}

void Hub::QueueWrite(std::string path, std::string data,
                     std::string unlink_after) {
  writes_.push_back(
      Write{std::move(path), std::move(data), std::move(unlink_after)});
  ++writes_queued_;
  write_cv_.SignalAll();
}

void Hub::WriteLoop() {
  absl::MutexLock lock(&mu_);
  while (true) {
    while (writes_.empty() && !shutdown_) write_cv_.Wait(&mu_);
    if (writes_.empty()) return;  // shut down and drained
    Write w = std::move(writes_.front());
    writes_.pop_front();
    mu_.Unlock();
    absl::Status s = WriteFileAtomic(w.path, w.data);
    if (!s.ok()) Log("scoe-server", "write failed: %s", s.ToString());
    if (s.ok() && !w.unlink_after.empty()) ::unlink(w.unlink_after.c_str());
    mu_.Lock();
    ++writes_done_;
    write_cv_.SignalAll();
  }
}

void Hub::WaitForWrites() {
  const int64_t ticket = writes_queued_;
  while (writes_done_ < ticket && reaper_.joinable()) write_cv_.Wait(&mu_);
}

absl::Status Hub::SaveMeta(Job& job) {
  v1::JobMeta m = job.meta;
  if (m.state() == v1::JOB_STATE_RUNNING) {
    m.set_wall_seconds(m.wall_seconds() +
                       absl::ToDoubleSeconds(absl::Now() - job.run_start));
  }
  QueueWrite(job.dir + "/meta.pb", m.SerializeAsString());
  return absl::OkStatus();
}

absl::Status Hub::SaveCheckpoint(Job& job) {
  JobCheckpoint cp;
  job.coord->Save(&cp);
  // The learner state is ~3.3 MB: write it only when its version changes.
  const bool new_learner = cp.model_version() != job.learner_saved;
  if (new_learner) {
    QueueWrite(LearnerPath(job.dir, cp.model_version()),
               cp.learner().SerializeAsString());
  }
  cp.clear_learner();
  // The old learner file goes once the checkpoint naming the new one is down.
  QueueWrite(job.dir + "/checkpoint.pb", cp.SerializeAsString(),
             new_learner && job.learner_saved >= 0
                 ? LearnerPath(job.dir, job.learner_saved)
                 : "");
  job.learner_saved = cp.model_version();
  job.boundary_saved = job.coord->boundaries();
  return SaveMeta(job);
}

void Hub::Pump(Job& job) {
  if (!job.coord || job.meta.state() != v1::JOB_STATE_RUNNING) return;
  Coordinator& c = *job.coord;
  if (job.model == nullptr || job.model->version() != c.model_version()) {
    job.model = std::make_shared<const Model>(c.model());
  }
  if (c.boundaries() != job.boundary_saved) {
    if (auto s = SaveCheckpoint(job); !s.ok()) {
      Log("scoe-server", "job %s: checkpoint failed: %s", job.id, s.ToString());
    }
  }
  if (c.done()) {
    const std::string results = job.dir + "/results";
    absl::Status s = WriteResults(c, results);
    if (!s.ok()) {
      Finish(job, v1::JOB_STATE_FAILED,
             absl::StrCat("writing results: ", s.ToString()));
    } else {
      Finish(job, v1::JOB_STATE_SUCCEEDED, "");
    }
    return;
  }
  std::vector<WorkUnit> units = c.TakeUnits();
  for (WorkUnit& u : units) {
    u.set_job_id(job.id);  // the coordinator does not know its id
    const int64_t id = u.unit_id();
    job.issued.insert(id);
    job.queue.push_back(id);
    job.out[id] = Outstanding{std::move(u), 0};
  }
  if (!units.empty()) work_cv_.SignalAll();
  if (job.out.empty()) {
    Finish(job, v1::JOB_STATE_FAILED,
           c.status().ok() ? "coordinator has no work but is not done"
                           : std::string(c.status().message()));
  }
}

void Hub::DropWork(Job& job) {
  for (auto it = leases_.begin(); it != leases_.end();) {
    if (it->second.job_id == job.id) {
      it = leases_.erase(it);
    } else {
      ++it;
    }
  }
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
        absl::ToDoubleSeconds(absl::Now() - job.run_start));
  }
  *job.meta.mutable_final_status() = StatusOf(job);
  if (auto s = SaveMeta(job); !s.ok())
    Log("scoe-server", "job %s: cannot save meta: %s", job.id, s.ToString());
  Log("scoe-server", "job %s: %s%s%s (%.1f s wall)", job.id,
      rpc::JobStateName(state), error.empty() ? "" : ": ", error,
      job.meta.wall_seconds());
  Touch(job);
  // A finished job is served from its meta and its results directory; its
  // coordinator (learner state, replay buffer, test set) is freed, so a long
  // sweep does not hold every finished job in memory.
  job.coord.reset();
  start_cv_.Signal();
}

v1::JobStatus Hub::StatusFromMeta(const Job& job) const {
  const bool queued = job.meta.state() == v1::JOB_STATE_QUEUED;
  if (!queued && !job.meta.final_status().job_id().empty()) {
    v1::JobStatus st = job.meta.final_status();
    if (job.ran_here) {
      st.set_units_completed(job.completed);
      st.set_duplicate_completions(job.duplicates);
      st.set_leases_expired(job.expired);
    }
    return st;
  }
  const JobSpec& spec = job.meta.spec();
  v1::JobStatus st;
  st.set_job_id(job.id);
  st.set_name(spec.name());
  st.set_mode(spec.mode());
  st.set_seed(spec.seed());
  st.set_state(job.meta.state());
  st.set_error(job.meta.error());
  st.set_phase(queued ? "queued" : "");
  st.set_total_episodes(spec.episodes());
  st.set_wall_seconds(job.meta.wall_seconds());
  st.set_submitted_unix(job.meta.submitted_unix());
  st.set_restarts(job.meta.restarts());
  return st;
}

v1::JobStatus Hub::StatusOf(const Job& job) const {
  if (!job.coord) return StatusFromMeta(job);
  const Coordinator& c = *job.coord;
  v1::JobStatus st;
  st.set_job_id(job.id);
  st.set_name(c.spec().name());
  st.set_mode(c.spec().mode());
  st.set_seed(c.spec().seed());
  st.set_state(job.meta.state());
  st.set_error(job.meta.error());
  st.set_phase(Coordinator::PhaseName(c.phase()));
  st.set_episodes(c.episodes());
  st.set_total_episodes(c.spec().episodes());
  st.set_generation(c.generation());
  st.set_model_version(c.model_version());
  if (!c.curve().empty()) *st.mutable_last_test() = c.curve().back();
  st.set_units_queued(static_cast<int>(job.queue.size()));
  int leased = 0;
  for (const auto& [id, o] : job.out) leased += o.lease_id != 0;
  st.set_units_leased(leased);
  st.set_units_completed(job.completed);
  st.set_duplicate_completions(job.duplicates);
  st.set_leases_expired(job.expired);
  double wall = job.meta.wall_seconds();
  if (job.meta.state() == v1::JOB_STATE_RUNNING) {
    wall += absl::ToDoubleSeconds(absl::Now() - job.run_start);
  }
  st.set_wall_seconds(wall);
  st.set_submitted_unix(job.meta.submitted_unix());
  *st.mutable_time() = c.time();
  st.set_restarts(job.meta.restarts());
  st.set_numerics_fingerprint(job.meta.numerics_fingerprint());
  return st;
}

// ---- workers ----

absl::StatusOr<v1::RegisterResponse> Hub::Register(
    const v1::RegisterRequest& req, const std::string& peer) {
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
  w.role = req.role();
  w.name = req.name();
  w.numerics = req.numerics_fingerprint();
  w.last_seen = absl::Now();
  if (req.role() == v1::ROLE_LEARNER) start_cv_.Signal();
  Log("scoe-server", "worker %s registered: %s %s from %s, %s", id,
      req.role() == v1::ROLE_LEARNER ? "learner" : "evaluator", req.name(),
      peer,
      w.numerics.empty() ? "no numerics fingerprint (an old worker)"
                         : absl::StrCat("numerics ", w.numerics));
  // A new learner's fingerprint can admit waiting evaluators to jobs not
  // pinned yet.
  if (w.role == v1::ROLE_LEARNER) work_cv_.SignalAll();
  v1::RegisterResponse resp;
  resp.set_worker_id(id);
  resp.set_lease_ms(absl::ToInt64Milliseconds(options_.lease));
  return resp;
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
  const absl::Time arrived = absl::Now();
  const absl::Time give_up =
      arrived + absl::Milliseconds(std::min(req.wait_ms(), kMaxWaitMs));
  absl::MutexLock lock(&mu_);
  auto w = workers_.find(req.worker_id());
  if (w == workers_.end()) {
    return absl::NotFoundError(absl::StrCat(
        "worker '", req.worker_id(), "' is not registered (register again)"));
  }
  const v1::Role role = w->second.role;
  const int max_units = role == v1::ROLE_EVALUATOR
                            ? std::clamp(req.max_units(), 1, kMaxUnitsPerLease)
                            : 1;
  Worker& me = w->second;
  v1::LeaseUnitResponse resp;
  // Job id -> why `me` may not serve it (numerics), from the latest pass.
  std::map<std::string, std::string> refused;
  while (true) {
    const absl::Time now = absl::Now();
    me.last_seen = now;
    refused.clear();
    const size_t n = job_order_.size();
    for (size_t k = 0; k < n; ++k) {
      Job& job = *jobs_[job_order_[(round_robin_ + k) % n]];
      if (job.meta.state() != v1::JOB_STATE_RUNNING) continue;
      if (std::string why = NumericsRefusal(job, me, now); !why.empty()) {
        if (me.refusals_logged.insert(why).second) {
          Log("scoe-server", "worker %s (%s): %s", req.worker_id(), me.name,
              why);
        }
        refused[job.id] = std::move(why);
        continue;
      }
      int units = 0;
      int64_t scenarios = 0;
      for (auto it = job.queue.begin(); it != job.queue.end();) {
        Outstanding& o = job.out[*it];
        if (!RoleMatches(role, o.unit)) {
          ++it;
          continue;
        }
        const int size = o.unit.has_eval() ? o.unit.eval().scenarios_size() : 1;
        if (units > 0 && req.max_scenarios() > 0 &&
            scenarios + size > req.max_scenarios()) {
          break;
        }
        const int64_t lease_id = next_lease_++;
        o.lease_id = lease_id;
        leases_[lease_id] =
            Lease{job.id, *it, req.worker_id(), absl::Now() + options_.lease};
        ++job.leased;
        job.metrics.leases_issued[ServerMetrics::RoleIndex(role)]->Increment();
        if (units == 0) {
          *resp.mutable_unit() = o.unit;
          resp.set_lease_id(lease_id);
        } else {
          v1::LeasedUnit* more = resp.add_more();
          *more->mutable_unit() = o.unit;
          more->set_lease_id(lease_id);
        }
        it = job.queue.erase(it);
        scenarios += size;
        if (++units == max_units) break;
      }
      if (units > 0) {
        if (job.meta.numerics_fingerprint().empty() && !me.numerics.empty()) {
          job.meta.set_numerics_fingerprint(me.numerics);
          Log("scoe-server",
              "job %s: pinned to numerics %s (its first unit went to %s %s, "
              "%s)",
              job.id, me.numerics,
              role == v1::ROLE_LEARNER ? "learner" : "evaluator",
              req.worker_id(), me.name);
          if (auto s = SaveMeta(job); !s.ok())
            Log("scoe-server", "job %s: cannot save meta: %s", job.id,
                s.ToString());
        }
        round_robin_ = (round_robin_ + k + 1) % n;
        resp.set_lease_ms(absl::ToInt64Milliseconds(options_.lease));
        Touch(job);
        metrics_.lease_latency_seconds(role).Observe(
            absl::ToDoubleSeconds(absl::Now() - arrived));
        return resp;
      }
    }
    if (shutdown_ || absl::Now() >= give_up) break;
    work_cv_.WaitWithDeadline(&mu_, give_up);
  }
  for (const std::string& id : job_order_) {
    if (auto it = refused.find(id); it != refused.end())
      resp.add_refusals(it->second);
  }
  return resp;
}

bool Hub::Connected(const Worker& w, absl::Time now) const {
  return now - w.last_seen <= options_.lease + absl::Seconds(10);
}

std::string Hub::NumericsRefusal(const Job& job, const Worker& w,
                                 absl::Time now) const {
  const std::string& pin = job.meta.numerics_fingerprint();
  if (!pin.empty()) {
    if (w.numerics == pin) return "";
    return absl::StrCat(
        "job ", job.id, " is pinned to numerics ", pin, "; this worker ",
        w.numerics.empty()
            ? "sent no numerics fingerprint (it predates them): upgrade it"
            : absl::StrCat("has ", w.numerics));
  }
  // An old worker serves jobs no fingerprinted worker has touched, as before
  // fingerprints, and never pins one; a learner can always pin.
  if (w.numerics.empty() || w.role == v1::ROLE_LEARNER) return "";
  bool any_learner = false;
  for (const auto& [id, other] : workers_) {
    if (other.role != v1::ROLE_LEARNER || !Connected(other, now)) continue;
    if (other.numerics == w.numerics) return "";
    any_learner = true;
  }
  if (!any_learner) return "";
  return absl::StrCat("job ", job.id,
                      " is not pinned to a numerics fingerprint yet and no "
                      "connected learner has this worker's (",
                      w.numerics, "): a job takes its learner's numerics");
}

absl::StatusOr<v1::ExtendLeaseResponse> Hub::ExtendLease(
    const v1::ExtendLeaseRequest& req) {
  absl::MutexLock lock(&mu_);
  if (auto w = workers_.find(req.worker_id()); w != workers_.end()) {
    w->second.last_seen = absl::Now();
  }
  auto it = leases_.find(req.lease_id());
  if (it == leases_.end()) {
    if (req.lease_id() > 0 && req.lease_id() < next_lease_) {
      return absl::FailedPreconditionError(absl::StrCat(
          "lease ", req.lease_id(), " has expired or its unit is done"));
    }
    return absl::NotFoundError(
        absl::StrCat("lease ", req.lease_id(), " was never issued"));
  }
  it->second.deadline = absl::Now() + options_.lease;
  v1::ExtendLeaseResponse resp;
  resp.set_lease_ms(absl::ToInt64Milliseconds(options_.lease));
  return resp;
}

absl::StatusOr<v1::CompleteUnitResponse> Hub::CompleteUnit(
    const v1::CompleteUnitRequest& req) {
  const UnitResult& r = req.result();
  if (!r.has_train() && !r.has_eval()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unit ", r.unit_id(), ": the result has neither train nor eval"));
  }
  const absl::Time arrived = absl::Now();
  const v1::Role role = r.has_train() ? v1::ROLE_LEARNER : v1::ROLE_EVALUATOR;
  absl::MutexLock lock(&mu_);
  if (auto w = workers_.find(req.worker_id()); w != workers_.end()) {
    w->second.last_seen = absl::Now();
  }
  auto found = FindJobOrError(r.job_id());
  if (!found.ok()) return found.status();
  Job& job = **found;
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
    leases_.erase(it->second.lease_id);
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
      absl::ToDoubleSeconds(absl::Now() - arrived));
  return resp;
}

absl::StatusOr<v1::GetModelResponse> Hub::GetModel(
    const v1::GetModelRequest& req) {
  std::shared_ptr<const Model> model;
  {
    absl::MutexLock lock(&mu_);
    auto found = FindJobOrError(req.job_id());
    if (!found.ok()) return found.status();
    Job& job = **found;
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

void Hub::ReapLoop() {
  absl::MutexLock lock(&mu_);
  absl::Time last_server_metrics = absl::InfinitePast();
  while (!shutdown_) {
    progress_cv_.WaitWithTimeout(&mu_, absl::Milliseconds(100));
    const absl::Time now = absl::Now();
    ExpireLeases(now);
    if (now - last_server_metrics >= absl::Milliseconds(100)) {
      UpdateServerMetrics();
      last_server_metrics = now;
    }
  }
}

void Hub::ExpireLeases(absl::Time now) {
  bool any = false;
  for (auto it = leases_.begin(); it != leases_.end();) {
    if (it->second.deadline > now) {
      ++it;
      continue;
    }
    const Lease& l = it->second;
    Job* job = FindJob(l.job_id);
    if (job != nullptr) {
      auto o = job->out.find(l.unit_id);
      if (o != job->out.end() && o->second.lease_id == it->first) {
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
        it->first, l.job_id, l.unit_id, l.worker_id);
    it = leases_.erase(it);
    any = true;
  }
  if (any) work_cv_.SignalAll();
}

// ---- jobs ----

absl::StatusOr<v1::SubmitResponse> Hub::Submit(const v1::SubmitRequest& req) {
  // Creating a coordinator solves the test set: outside the lock.
  auto c = Coordinator::Create(req.spec());
  if (!c.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("invalid job spec: ", c.status().message()));
  }
  absl::MutexLock lock(&mu_);
  auto job = std::make_unique<Job>();
  job->id = absl::StrCat("j", next_job_++);
  job->dir = absl::StrCat(options_.data_dir, "/jobs/", job->id);
  if (auto s = MakeDirs(job->dir); !s.ok()) return s;
  job->coord = std::move(*c);
  job->ran_here = true;
  job->meta.set_job_id(job->id);
  job->meta.set_state(v1::JOB_STATE_RUNNING);
  job->meta.set_submitted_unix(absl::ToUnixSeconds(absl::Now()));
  job->meta.set_order(next_order_++);
  job->run_start = absl::Now();
  QueueWrite(job->dir + "/spec.textproto", ToTextProto(job->coord->spec()));
  if (auto s = SaveCheckpoint(*job); !s.ok()) return s;
  v1::SubmitResponse resp;
  resp.set_job_id(job->id);
  *resp.mutable_spec() = job->coord->spec();
  Log("scoe-server", "job %s: submitted (%s, seed %d, %d episodes, name '%s')",
      job->id, job->coord->spec().mode(), job->coord->spec().seed(),
      job->coord->spec().episodes(), job->coord->spec().name());
  Job& ref = *job;
  ref.metrics = metrics_.ForJob(ref.id, ref.coord->spec().mode());
  jobs_[job->id] = std::move(job);
  job_order_.push_back(ref.id);
  Pump(ref);
  Touch(ref);
  // Durable before the client hears the id; mu_ is released while waiting.
  WaitForWrites();
  return resp;
}

absl::StatusOr<v1::JobStatus> Hub::Get(const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  auto found = FindJobOrError(job_id);
  if (!found.ok()) return found.status();
  return StatusOf(**found);
}

absl::StatusOr<v1::JobStatus> Hub::WaitForChange(const std::string& job_id,
                                                 int64_t* seq,
                                                 absl::Duration timeout) {
  const absl::Time deadline = absl::Now() + timeout;
  absl::MutexLock lock(&mu_);
  auto found = FindJobOrError(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  while (job.seq <= *seq && !shutdown_ && absl::Now() < deadline) {
    progress_cv_.WaitWithDeadline(&mu_, deadline);
  }
  *seq = job.seq;
  return StatusOf(job);
}

v1::ListResponse Hub::List() {
  absl::MutexLock lock(&mu_);
  v1::ListResponse resp;
  for (const std::string& id : job_order_)
    *resp.add_jobs() = StatusOf(*jobs_[id]);
  return resp;
}

absl::StatusOr<v1::JobStatus> Hub::Cancel(const std::string& job_id) {
  absl::MutexLock lock(&mu_);
  auto found = FindJobOrError(job_id);
  if (!found.ok()) return found.status();
  Job& job = **found;
  if (job.meta.state() == v1::JOB_STATE_RUNNING ||
      job.meta.state() == v1::JOB_STATE_QUEUED) {
    Finish(job, v1::JOB_STATE_CANCELLED, "cancelled by request");
  }
  return StatusOf(job);
}

absl::StatusOr<v1::FetchResultsResponse> Hub::FetchResults(
    const std::string& job_id) {
  std::string dir;
  {
    absl::MutexLock lock(&mu_);
    auto found = FindJobOrError(job_id);
    if (!found.ok()) return found.status();
    Job& job = **found;
    if (job.meta.state() != v1::JOB_STATE_SUCCEEDED) {
      return absl::FailedPreconditionError(absl::StrCat(
          "job ", job.id, " is ", rpc::JobStateName(job.meta.state()),
          ": results exist once it has succeeded"));
    }
    dir = job.dir + "/results";
  }
  // Results are written once, before the job is marked succeeded: no lock
  // needed.
  v1::FetchResultsResponse resp;
  for (const std::string& name : ListDir(dir)) {
    if (name.size() > 4 && name.substr(name.size() - 4) == ".tmp") continue;
    auto content = ReadFile(dir + "/" + name);
    if (!content.ok()) return content.status();
    v1::ResultFile* f = resp.add_files();
    f->set_name(name);
    f->set_content(std::move(*content));
  }
  return resp;
}

// ---- sweeps ----

Hub::Job* Hub::NextToStart(absl::Time now) {
  int running = 0;
  Job* next = nullptr;
  for (const std::string& id : job_order_) {
    Job& j = *jobs_[id];
    if (j.meta.state() == v1::JOB_STATE_RUNNING || j.starting) {
      ++running;
    } else if (next == nullptr && j.meta.state() == v1::JOB_STATE_QUEUED) {
      next = &j;
    }
  }
  const int limit = std::max(1, ConnectedWorkers(v1::ROLE_LEARNER, now));
  return running < limit ? next : nullptr;
}

void Hub::StartLoop() {
  absl::MutexLock lock(&mu_);
  while (!shutdown_) {
    Job* next = NextToStart(absl::Now());
    if (next == nullptr) {
      // Also woken by SubmitSweep, Finish and a learner's Register; the
      // timeout notices learners that went quiet.
      start_cv_.WaitWithTimeout(&mu_, absl::Milliseconds(200));
      continue;
    }
    Job& job = *next;  // jobs are never removed: the reference stays valid
    job.starting = true;
    const JobSpec spec = job.meta.spec();
    mu_.Unlock();
    auto c = Coordinator::Create(spec);
    mu_.Lock();
    job.starting = false;
    if (job.meta.state() != v1::JOB_STATE_QUEUED) continue;  // cancelled
    if (!c.ok()) {
      Finish(job, v1::JOB_STATE_FAILED,
             absl::StrCat("cannot start: ", c.status().message()));
      continue;
    }
    job.coord = std::move(*c);
    job.ran_here = true;
    job.boundary_saved = -1;
    job.learner_saved = -1;
    job.episodes_counted = 0;
    job.evals_counted = 0;
    job.meta.set_state(v1::JOB_STATE_RUNNING);
    job.run_start = absl::Now();
    QueueWrite(job.dir + "/spec.textproto", ToTextProto(job.coord->spec()));
    if (auto s = SaveCheckpoint(job); !s.ok()) {
      Log("scoe-server", "job %s: checkpoint failed: %s", job.id, s.ToString());
    }
    int running = 0;
    for (const auto& [id, j] : jobs_)
      running += j->meta.state() == v1::JOB_STATE_RUNNING;
    Log("scoe-server",
        "job %s: started from the queue (%s, seed %d, %d episodes, name "
        "'%s'); %d running, %d learners connected",
        job.id, spec.mode(), spec.seed(), spec.episodes(), spec.name(), running,
        ConnectedWorkers(v1::ROLE_LEARNER, absl::Now()));
    Pump(job);
    Touch(job);
  }
}

void Hub::Requeue(Job& job, const JobSpec& spec) {
  DropWork(job);
  job.coord.reset();
  job.model.reset();
  job.issued.clear();
  job.meta.set_state(v1::JOB_STATE_QUEUED);
  job.meta.clear_error();
  job.meta.clear_final_status();
  job.meta.set_wall_seconds(0);
  job.meta.set_restarts(0);
  *job.meta.mutable_spec() = spec;
  // The earlier run's checkpoint and learner files would only mislead.
  for (const std::string& name : ListDir(job.dir)) {
    if (name == "checkpoint.pb" || name.rfind("learner-", 0) == 0) {
      ::unlink((job.dir + "/" + name).c_str());
    }
  }
  SaveMeta(job).IgnoreError();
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
  absl::MutexLock lock(&mu_);
  // A job id names one computation: check them all before changing anything.
  for (const SweepJob& sj : sweep->jobs) {
    const Job* j = FindJob(sj.id);
    if (j == nullptr) continue;
    const JobSpec& have = j->coord ? j->coord->spec() : j->meta.spec();
    if (JobIdentityBytes(have) != JobIdentityBytes(sj.spec)) {
      return absl::InternalError(
          absl::StrCat("job ", sj.id, " (", sj.label,
                       ") exists with a different spec: a hash collision"));
    }
  }
  v1::SubmitSweepResponse resp;
  resp.set_sweep_id(sweep->id);
  for (const SweepJob& sj : sweep->jobs) {
    if (Job* j = FindJob(sj.id); j != nullptr) {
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
    job->dir = absl::StrCat(options_.data_dir, "/jobs/", job->id);
    if (auto s = MakeDirs(job->dir); !s.ok()) return s;
    job->meta.set_job_id(job->id);
    job->meta.set_state(v1::JOB_STATE_QUEUED);
    job->meta.set_submitted_unix(absl::ToUnixSeconds(absl::Now()));
    job->meta.set_order(next_order_++);
    *job->meta.mutable_spec() = sj.spec;
    SaveMeta(*job).IgnoreError();
    job->metrics = metrics_.ForJob(job->id, sj.spec.mode());
    job_order_.push_back(job->id);
    Job& ref = *job;
    jobs_[job->id] = std::move(job);
    Touch(ref);
    resp.set_created(resp.created() + 1);
  }
  SweepRecord* rec;
  if (auto it = sweeps_.find(sweep->id); it != sweeps_.end()) {
    rec = &it->second;
    rec->set_resubmissions(rec->resubmissions() + 1);
    resp.set_known(true);
  } else {
    rec = &sweeps_[sweep->id];
    rec->set_sweep_id(sweep->id);
    *rec->mutable_spec() = req.sweep();
    for (const std::string& f : sweep->fields) rec->add_fields(f);
    for (const SweepJob& sj : sweep->jobs) {
      SweepJobRecord* r = rec->add_jobs();
      for (const std::string& v : sj.values) r->add_values(v);
      r->set_label(sj.label);
      r->set_job_id(sj.id);
    }
    rec->set_submitted_unix(absl::ToUnixSeconds(absl::Now()));
    sweep_order_.push_back(sweep->id);
  }
  // After the jobs' metas: a sweep record never names a job not on disk.
  QueueWrite(absl::StrCat(options_.data_dir, "/sweeps/", sweep->id, ".pb"),
             rec->SerializeAsString());
  Log("scoe-server",
      "sweep %s: %s (%d jobs: %d created, %d kept, %d queued again)", sweep->id,
      resp.known() ? "submitted again" : "submitted", sweep->jobs.size(),
      resp.created(), resp.kept(), resp.requeued());
  start_cv_.Signal();
  WaitForWrites();
  return resp;
}

v1::SweepStatus Hub::SweepStatusOf(const SweepRecord& rec) const {
  v1::SweepStatus st;
  *st.mutable_sweep() = rec;
  for (const SweepJobRecord& r : rec.jobs()) {
    v1::JobStatus* j = st.add_jobs();
    auto it = jobs_.find(r.job_id());
    if (it != jobs_.end()) {
      *j = StatusOf(*it->second);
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
  auto it = sweeps_.find(sweep_id);
  if (it == sweeps_.end()) {
    return absl::NotFoundError(
        absl::StrCat("sweep '", sweep_id, "' not found"));
  }
  return SweepStatusOf(it->second);
}

v1::ListSweepsResponse Hub::ListSweeps() {
  absl::MutexLock lock(&mu_);
  v1::ListSweepsResponse resp;
  for (const std::string& id : sweep_order_)
    *resp.add_sweeps() = SweepStatusOf(sweeps_.at(id));
  return resp;
}

}  // namespace scoe
