// The Prometheus metrics of scoe-server, through prometheus-cpp: every family
// is registered once, in the constructor, in one registry that an exposer
// serves (server_main.cc, --metrics-listen). The Hub updates the series as
// things happen. prometheus-cpp's counters, gauges and histograms are
// thread-safe; ForJob is called with the Hub's lock held.
#ifndef SCOE_SERVER_METRICS_H_
#define SCOE_SERVER_METRICS_H_

#include <array>
#include <memory>
#include <string>

#include "prometheus/counter.h"
#include "prometheus/family.h"
#include "prometheus/gauge.h"
#include "prometheus/histogram.h"
#include "prometheus/registry.h"
#include "proto/scoe_service.pb.h"

namespace scoe {

class ServerMetrics {
 public:
  // Index of a per-role series: 0 learner, 1 evaluator.
  static int RoleIndex(v1::Role role) {
    return role == v1::ROLE_LEARNER ? 0 : 1;
  }

  // The series of one job, labelled {job, mode} and, where it matters, role.
  // Counters count since this server process started.
  struct JobSeries {
    std::array<prometheus::Counter*, 2> leases_issued{};
    std::array<prometheus::Counter*, 2> leases_expired{};
    std::array<prometheus::Counter*, 2> units_completed{};
    std::array<prometheus::Gauge*, 2> queue_depth{};   // units waiting
    std::array<prometheus::Gauge*, 2> units_leased{};  // leased out now
    prometheus::Counter* duplicates = nullptr;   // late or repeated results
    prometheus::Counter* rejected = nullptr;     // invalid results
    prometheus::Counter* episodes = nullptr;     // training episodes
    prometheus::Counter* evaluations = nullptr;  // greedy episodes
    prometheus::Gauge* cache_hit_ratio = nullptr;
  };

  ServerMetrics();
  ServerMetrics(const ServerMetrics&) = delete;
  ServerMetrics& operator=(const ServerMetrics&) = delete;

  std::shared_ptr<prometheus::Registry> registry() const { return registry_; }

  // Adds (or finds) the series of a job.
  JobSeries ForJob(const std::string& job, const std::string& mode);

  prometheus::Counter& model_fetches() { return *model_fetches_; }
  // LeaseUnit answers without work that carried numerics refusals (the
  // worker's fingerprint is not the one of any job it could serve).
  prometheus::Counter& numerics_refusals(v1::Role role) {
    return *numerics_refusals_[RoleIndex(role)];
  }
  // Results for units this server process never issued (sent before a
  // restart, for a phase that is not issued again), refused NOT_FOUND.
  prometheus::Counter& unknown_unit_completions() {
    return *unknown_unit_completions_;
  }
  // Checkpoint and meta writes replaced by a newer one before their turn
  // (JobStore::Coalesced).
  prometheus::Counter& writes_coalesced() { return *writes_coalesced_; }
  // Result log appends (one fdatasync each: a group commit) and the records
  // they held (JobStore::LogAppends, LogRecords).
  prometheus::Counter& result_log_appends() { return *result_log_appends_; }
  prometheus::Counter& result_log_records() { return *result_log_records_; }
  prometheus::Gauge& connected_workers(v1::Role role) {
    return *connected_workers_[RoleIndex(role)];
  }
  // Jobs by state: running, succeeded, failed, cancelled, queued.
  prometheus::Gauge& jobs(v1::JobState state);
  // Seconds a worker spent running a unit (as it reports).
  prometheus::Histogram& unit_run_seconds(v1::Role role) {
    return *unit_run_[RoleIndex(role)];
  }
  // Seconds from a LeaseUnit request's arrival to the answer carrying units
  // (includes the long-poll wait for work).
  prometheus::Histogram& lease_latency_seconds(v1::Role role) {
    return *lease_latency_[RoleIndex(role)];
  }
  // Seconds the server took to handle a CompleteUnit (the coordinator's work
  // on the result included).
  prometheus::Histogram& complete_latency_seconds(v1::Role role) {
    return *complete_latency_[RoleIndex(role)];
  }

 private:
  std::shared_ptr<prometheus::Registry> registry_;
  prometheus::Family<prometheus::Counter>& leases_issued_;
  prometheus::Family<prometheus::Counter>& leases_expired_;
  prometheus::Family<prometheus::Counter>& units_completed_;
  prometheus::Family<prometheus::Counter>& duplicates_;
  prometheus::Family<prometheus::Counter>& rejected_;
  prometheus::Family<prometheus::Counter>& episodes_;
  prometheus::Family<prometheus::Counter>& evaluations_;
  prometheus::Family<prometheus::Gauge>& queue_depth_;
  prometheus::Family<prometheus::Gauge>& units_leased_;
  prometheus::Family<prometheus::Gauge>& cache_hit_ratio_;
  prometheus::Counter* model_fetches_;
  std::array<prometheus::Counter*, 2> numerics_refusals_;
  prometheus::Counter* unknown_unit_completions_;
  prometheus::Counter* writes_coalesced_;
  prometheus::Counter* result_log_appends_;
  prometheus::Counter* result_log_records_;
  std::array<prometheus::Gauge*, 2> connected_workers_;
  std::array<prometheus::Gauge*, 5> jobs_;
  std::array<prometheus::Histogram*, 2> unit_run_;
  std::array<prometheus::Histogram*, 2> lease_latency_;
  std::array<prometheus::Histogram*, 2> complete_latency_;
};

}  // namespace scoe

#endif  // SCOE_SERVER_METRICS_H_
