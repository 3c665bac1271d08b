// The rule that keeps a job on one numerics fingerprint (docs/distributed.md,
// "Mixed fleets"), as a pure function: no clock, no lock, no Hub. The lease
// table gathers its inputs; the Hub applies its answer.
#ifndef SCOE_SERVER_NUMERICS_ADMISSION_H_
#define SCOE_SERVER_NUMERICS_ADMISSION_H_

#include <string>
#include <vector>

namespace scoe {

struct NumericsAdmission {
  // Whether the worker may take units of the job.
  bool admit = false;
  // Whether the job is pinned to the worker's fingerprint once the worker
  // takes one of its units (the job is not pinned yet and the worker has a
  // fingerprint).
  bool pin = false;
  // Why not, naming the job, for the worker and the log; empty when admitted.
  std::string refusal;
};

// A pinned job takes only its own fingerprint; a job not pinned yet takes
// learners, old workers without a fingerprint (which never pin it), and
// evaluators unless learners are connected and none shares the evaluator's
// fingerprint (a job is not pinned to numerics the connected learners lack).
//   job_id:      the job, for the refusal's text
//   pinned:      JobMeta.numerics_fingerprint; empty: not pinned yet
//   worker:      the worker's RegisterRequest.numerics_fingerprint; empty for
//                old workers
//   worker_is_learner: the worker registered as ROLE_LEARNER
//   connected_learners: the fingerprints of the learners connected now (one
//                entry per learner, empty strings for old ones); read only
//                for an evaluator with a fingerprint and a job not pinned yet
NumericsAdmission AdmitNumerics(
    const std::string& job_id, const std::string& pinned,
    const std::string& worker, bool worker_is_learner,
    const std::vector<std::string>& connected_learners);

}  // namespace scoe

#endif  // SCOE_SERVER_NUMERICS_ADMISSION_H_
