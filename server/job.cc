// See job.h.
#include "server/job.h"

#include <algorithm>
#include <array>

namespace scoe {
namespace {

// The status of a job without a coordinator, from its meta.
v1::JobStatus StatusFromMeta(const Job& job) {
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

}  // namespace

v1::JobStatus StatusOf(const Job& job, absl::Time now) {
  if (!job.coord) {
    v1::JobStatus st = StatusFromMeta(job);
    if (Stalled(job)) *st.mutable_persist_stall() = job.stall;
    return st;
  }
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
    wall += absl::ToDoubleSeconds(now - job.run_start);
  }
  st.set_wall_seconds(wall);
  st.set_submitted_unix(job.meta.submitted_unix());
  *st.mutable_time() = c.time();
  st.set_restarts(job.meta.restarts());
  st.set_numerics_fingerprint(job.meta.numerics_fingerprint());
  if (Stalled(job)) *st.mutable_persist_stall() = job.stall;
  return st;
}

void UpdateJobMetrics(Job& job) {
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

void UpdateQueueGauges(Job& job) {
  std::array<int, 2> queued{}, leased{};
  for (const auto& [uid, o] : job.out) {
    (o.lease_id != 0 ? leased : queued)[o.unit.has_train() ? 0 : 1]++;
  }
  for (int r = 0; r < 2; ++r) {
    job.metrics.queue_depth[r]->Set(queued[r]);
    job.metrics.units_leased[r]->Set(leased[r]);
  }
}

}  // namespace scoe
