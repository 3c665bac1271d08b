// scoe-server's Prometheus families; see metrics.h.
#include "server/metrics.h"

namespace scoe {
namespace {

using prometheus::BuildCounter;
using prometheus::BuildGauge;
using prometheus::BuildHistogram;

constexpr const char* kRoles[2] = {"learner", "evaluator"};

// Bucket bounds from `first`, multiplying by `factor`, `count` of them.
prometheus::Histogram::BucketBoundaries Exponential(double first, double factor,
                                                    int count) {
  prometheus::Histogram::BucketBoundaries b;
  for (double v = first; count-- > 0; v *= factor) b.push_back(v);
  return b;
}

}  // namespace

ServerMetrics::ServerMetrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      leases_issued_(BuildCounter()
                         .Name("scoe_leases_issued_total")
                         .Help("Units leased to workers.")
                         .Register(*registry_)),
      leases_expired_(BuildCounter()
                          .Name("scoe_leases_expired_total")
                          .Help("Leases that ran out; their units were "
                                "queued again.")
                          .Register(*registry_)),
      units_completed_(BuildCounter()
                           .Name("scoe_units_completed_total")
                           .Help("Results accepted.")
                           .Register(*registry_)),
      duplicates_(BuildCounter()
                      .Name("scoe_duplicate_completions_total")
                      .Help("Late or repeated results, ignored.")
                      .Register(*registry_)),
      rejected_(BuildCounter()
                    .Name("scoe_rejected_results_total")
                    .Help("Results refused as invalid.")
                    .Register(*registry_)),
      episodes_(BuildCounter()
                    .Name("scoe_episodes_total")
                    .Help("Training episodes done in this server run.")
                    .Register(*registry_)),
      evaluations_(BuildCounter()
                       .Name("scoe_evaluations_total")
                       .Help("Greedy evaluation episodes run in this server "
                             "run.")
                       .Register(*registry_)),
      queue_depth_(BuildGauge()
                       .Name("scoe_queue_depth")
                       .Help("Units waiting for a worker.")
                       .Register(*registry_)),
      units_leased_(BuildGauge()
                        .Name("scoe_units_leased")
                        .Help("Units leased out now.")
                        .Register(*registry_)),
      cache_hit_ratio_(BuildGauge()
                           .Name("scoe_fitness_cache_hit_ratio")
                           .Help("Fitness cache hits / (hits + evaluations).")
                           .Register(*registry_)) {
  model_fetches_ = &BuildCounter()
                        .Name("scoe_model_fetches_total")
                        .Help("GetModel calls served.")
                        .Register(*registry_)
                        .Add({});
  writes_coalesced_ =
      &BuildCounter()
           .Name("scoe_writes_coalesced_total")
           .Help(
               "Checkpoint and meta writes replaced by a newer one of the "
               "same file before the writer reached them.")
           .Register(*registry_)
           .Add({});
  result_log_appends_ =
      &BuildCounter()
           .Name("scoe_result_log_appends_total")
           .Help(
               "Appends to the jobs' result logs, one fdatasync each: a "
               "group commit of the results that arrived meanwhile.")
           .Register(*registry_)
           .Add({});
  result_log_records_ =
      &BuildCounter()
           .Name("scoe_result_log_records_total")
           .Help("Accepted results written to the jobs' result logs.")
           .Register(*registry_)
           .Add({});
  unknown_unit_completions_ =
      &BuildCounter()
           .Name("scoe_unknown_unit_completions_total")
           .Help(
               "Results for units this server process never issued (from "
               "before a restart), refused NOT_FOUND.")
           .Register(*registry_)
           .Add({});
  auto& refusals = BuildCounter()
                       .Name("scoe_numerics_refusals_total")
                       .Help(
                           "LeaseUnit answers without work that carried "
                           "numerics refusals.")
                       .Register(*registry_);
  auto& workers = BuildGauge()
                      .Name("scoe_connected_workers")
                      .Help(
                          "Workers seen within the last lease period + "
                          "10 s.")
                      .Register(*registry_);
  auto& jobs = BuildGauge()
                   .Name("scoe_jobs")
                   .Help("Jobs by state.")
                   .Register(*registry_);
  const char* states[5] = {"running", "succeeded", "failed", "cancelled",
                           "queued"};
  for (int i = 0; i < 5; ++i) jobs_[i] = &jobs.Add({{"state", states[i]}});
  auto& run = BuildHistogram()
                  .Name("scoe_unit_run_seconds")
                  .Help("Time a worker spent running a unit, as it reports.")
                  .Register(*registry_);
  auto& lease = BuildHistogram()
                    .Name("scoe_lease_latency_seconds")
                    .Help(
                        "LeaseUnit: arrival to the answer carrying units "
                        "(long-poll wait included).")
                    .Register(*registry_);
  auto& complete = BuildHistogram()
                       .Name("scoe_complete_latency_seconds")
                       .Help(
                           "CompleteUnit: time the server took to handle "
                           "a result.")
                       .Register(*registry_);
  for (int r = 0; r < 2; ++r) {
    connected_workers_[r] = &workers.Add({{"role", kRoles[r]}});
    numerics_refusals_[r] = &refusals.Add({{"role", kRoles[r]}});
    // 1 ms .. ~17 min.
    unit_run_[r] = &run.Add({{"role", kRoles[r]}}, Exponential(1e-3, 4, 11));
    // 10 us .. ~40 s.
    lease_latency_[r] =
        &lease.Add({{"role", kRoles[r]}}, Exponential(1e-5, 4, 12));
    complete_latency_[r] =
        &complete.Add({{"role", kRoles[r]}}, Exponential(1e-5, 4, 12));
  }
}

prometheus::Gauge& ServerMetrics::jobs(v1::JobState state) {
  switch (state) {
    case v1::JOB_STATE_SUCCEEDED:
      return *jobs_[1];
    case v1::JOB_STATE_FAILED:
      return *jobs_[2];
    case v1::JOB_STATE_CANCELLED:
      return *jobs_[3];
    case v1::JOB_STATE_QUEUED:
      return *jobs_[4];
    default:
      return *jobs_[0];
  }
}

ServerMetrics::JobSeries ServerMetrics::ForJob(const std::string& job,
                                               const std::string& mode) {
  JobSeries s;
  const prometheus::Labels base = {{"job", job}, {"mode", mode}};
  for (int r = 0; r < 2; ++r) {
    prometheus::Labels l = base;
    l["role"] = kRoles[r];
    s.leases_issued[r] = &leases_issued_.Add(l);
    s.leases_expired[r] = &leases_expired_.Add(l);
    s.units_completed[r] = &units_completed_.Add(l);
    s.queue_depth[r] = &queue_depth_.Add(l);
    s.units_leased[r] = &units_leased_.Add(l);
  }
  s.duplicates = &duplicates_.Add(base);
  s.rejected = &rejected_.Add(base);
  s.episodes = &episodes_.Add(base);
  s.evaluations = &evaluations_.Add(base);
  s.cache_hit_ratio = &cache_hit_ratio_.Add(base);
  return s;
}

}  // namespace scoe
