// Sweep files (proto/sweep.proto, docs/sweeps.md): a base JobSpec plus axes,
// expanded into the cartesian product of the axes' values, every job
// resolved and validated, and named by a hash of its resolved spec. The
// expansion is a pure function of the SweepSpec (and the shipped default
// layout), so the server, `scoe sweep run` and `scoe sweep show` agree on
// every job and every name.
#ifndef SCOE_COMMON_EXPERIMENT_SWEEP_H_
#define SCOE_COMMON_EXPERIMENT_SWEEP_H_

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "proto/job.pb.h"
#include "proto/sweep.pb.h"

namespace scoe {

// Limits of a sweep file. A label (the results directory's name) longer than
// kMaxSweepLabelBytes is refused, so that it stays a valid file name.
inline constexpr int kMaxSweepJobs = 1000;
inline constexpr int kMaxSweepAxes = 16;
inline constexpr int kMaxSweepLabelBytes = 200;

struct SweepJob {
  // The canonical text of the job's value on each axis, in axis order
  // (numbers as the shortest text that reads back to the same value).
  std::vector<std::string> values;
  // "mode=scoe,seed=1" (SweepLabel).
  std::string label;
  // Resolved (ResolveJobSpec) and valid.
  JobSpec spec;
  // JobIdOf(spec).
  std::string id;
};

struct ExpandedSweep {
  // SweepIdOf(jobs).
  std::string id;
  // The axes' field paths, in order.
  std::vector<std::string> fields;
  // In product order: the first axis varies slowest, the last fastest.
  std::vector<SweepJob> jobs;
};

// Expands and validates `spec`. Every error names the axis (by its field
// path) or the job (by its position and axis values) and what is allowed:
// an unknown or unsettable field path, a value the field's type cannot hold,
// an empty or duplicate axis, a repeated value, more than `max_jobs` jobs, a
// job whose resolved spec fails validation, two jobs with the same resolved
// spec. `max_jobs` is kMaxSweepJobs except in tests.
absl::StatusOr<ExpandedSweep> ExpandSweep(const SweepSpec& spec,
                                          int max_jobs = kMaxSweepJobs);

// Reads a SweepSpec textproto file.
absl::StatusOr<SweepSpec> ReadSweepSpec(const std::string& path);

// The bytes a job's id hashes: `spec` with `name` cleared (a label, not part
// of the computation), in protobuf's deterministic binary serialization.
std::string JobIdentityBytes(const JobSpec& spec);
// The first 16 hex digits of SHA-256(JobIdentityBytes(spec)).
std::string JobIdOf(const JobSpec& spec);
// "s" and the first 16 hex digits of the SHA-256 of one line
// "<label> <job id>\n" per job, in product order.
std::string SweepIdOf(const std::vector<SweepJob>& jobs);

// "field=value,field=value" in axis order; in a value every byte other than
// A-Z a-z 0-9 . _ + - is written %XX (two uppercase hex digits), so a label is
// a safe, unique file name for the job's results directory.
std::string SweepLabel(const std::vector<std::string>& fields,
                       const std::vector<std::string>& values);

}  // namespace scoe

#endif  // SCOE_COMMON_EXPERIMENT_SWEEP_H_
