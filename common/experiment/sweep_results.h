// The results directory of a sweep (docs/sweeps.md): one directory per job,
// named by its label and holding exactly what `scoe run --out` writes, and
// sweep.csv with one row per job. Shared by `scoe sweep run` (jobs run here)
// and `scoe sweep results` (jobs fetched from a server).
#ifndef SCOE_COMMON_EXPERIMENT_SWEEP_RESULTS_H_
#define SCOE_COMMON_EXPERIMENT_SWEEP_RESULTS_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace scoe {

// True when `dir` holds the complete results of the job `job_id`: every file
// WriteResults writes is there and spec.textproto is a spec with that id.
// False when the directory is missing or incomplete (an interrupted run: run
// the job again). FailedPrecondition when it holds another job's results.
absl::StatusOr<bool> HasCompleteResults(const std::string& dir,
                                        const std::string& job_id);

struct SweepCsvRow {
  // The job's axis values (canonical text), in axis order.
  std::vector<std::string> values;
  std::string job_id;
  // "succeeded", "running", "queued", "failed", "cancelled", "not run".
  std::string state;
  // The job's results directory; its summary.txt gives the figures of a job
  // whose state is "succeeded".
  std::string dir;
};

// sweep.csv: a header of the axis fields, then job_id, state and the figures
// of summary.txt (ReadSummary, common/results/results_files.h: episodes,
// final_mean_score, final_success_rate, final_mean_gap, train_seconds,
// reevaluate_seconds, generation_seconds, snapshot_seconds, evaluations,
// cache_hits, generations); one row per job, figures empty for a job that has
// not succeeded.
absl::StatusOr<std::string> SweepCsv(const std::vector<std::string>& fields,
                                     const std::vector<SweepCsvRow>& rows);

}  // namespace scoe

#endif  // SCOE_COMMON_EXPERIMENT_SWEEP_RESULTS_H_
