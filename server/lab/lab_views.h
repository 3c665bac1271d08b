// The Lab's computed views (lab_api.h routes to them): a job's population
// scored against its current model, one scenario's greedy episode beside the
// solver's optimal plan, and its latest certification with the failure
// atlas. They run on the server with the job's model (common/eval/
// episode_trace.h, common/domain/solver.h), bounded: a population answer
// scores at most kMaxMembers scenarios and is cached per job and model
// version; an episode is one greedy episode and one plan.
//
// Threading: any number of threads may call at once. The caches are behind
// mu_, held only to look up and store; the work is done outside it (two
// threads asking for the same missing answer may both compute it, with the
// same result).
#ifndef SCOE_SERVER_LAB_LAB_VIEWS_H_
#define SCOE_SERVER_LAB_LAB_VIEWS_H_

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "absl/base/thread_annotations.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "common/domain/layout.h"
#include "common/domain/scenario_index.h"
#include "proto/lab.pb.h"
#include "server/hub.h"

namespace scoe::lab {

class LabViews final {
 public:
  // Members scored and drawn per population answer.
  static constexpr int kMaxMembers = 256;

  explicit LabViews(Hub* hub) : hub_(hub) {}
  LabViews(const LabViews&) = delete;
  LabViews& operator=(const LabViews&) = delete;

  absl::StatusOr<v1::LabPopulation> Population(const std::string& job_id);
  // `scenario` is the query's text; InvalidArgument naming the allowed range
  // 0..N-1 (the layout's valid scenarios) for anything but an id in it.
  absl::StatusOr<v1::LabEpisode> Episode(const std::string& job_id,
                                         const std::string& scenario);
  absl::StatusOr<v1::LabCertify> Certify(const std::string& job_id);

 private:
  // A layout with its scenario index (the process's shared one,
  // SharedScenarioIndex). index is null for a layout too large to number.
  struct LayoutEntry {
    FactoryLayout layout;
    std::shared_ptr<const ScenarioIndex> index;
  };
  absl::StatusOr<std::shared_ptr<const LayoutEntry>> LayoutOf(
      const JobSpec& spec);

  Hub* const hub_;
  absl::Mutex mu_;
  // By the layout's serialized proto; at most a few layouts are kept.
  std::map<std::string, std::shared_ptr<const LayoutEntry>> layouts_
      ABSL_GUARDED_BY(mu_);
  // The last population answer of each job, with its key (model version and
  // the members' fingerprint).
  struct CachedPopulation {
    std::string key;
    v1::LabPopulation answer;
  };
  std::map<std::string, CachedPopulation> populations_ ABSL_GUARDED_BY(mu_);
};

}  // namespace scoe::lab

#endif  // SCOE_SERVER_LAB_LAB_VIEWS_H_
