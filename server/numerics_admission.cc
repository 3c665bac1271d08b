// See numerics_admission.h.
#include "server/numerics_admission.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace scoe {

NumericsAdmission AdmitNumerics(
    const std::string& job_id, const std::string& pinned,
    const std::string& worker, bool worker_is_learner,
    const std::vector<std::string>& connected_learners) {
  NumericsAdmission a;
  if (!pinned.empty()) {
    a.admit = worker == pinned;
    if (!a.admit) {
      a.refusal = absl::StrCat(
          "job ", job_id, " is pinned to numerics ", pinned, "; this worker ",
          worker.empty()
              ? "sent no numerics fingerprint (it predates them): upgrade it"
              : absl::StrCat("has ", worker));
    }
    return a;
  }
  // An old worker serves jobs no fingerprinted worker has touched, as before
  // fingerprints, and never pins one; a learner can always pin.
  a.admit = worker.empty() || worker_is_learner || connected_learners.empty() ||
            std::find(connected_learners.begin(), connected_learners.end(),
                      worker) != connected_learners.end();
  if (!a.admit) {
    a.refusal = absl::StrCat("job ", job_id,
                             " is not pinned to a numerics fingerprint yet and "
                             "no connected learner has this worker's (",
                             worker, "): a job takes its learner's numerics");
  }
  a.pin = a.admit && !worker.empty();
  return a;
}

}  // namespace scoe
