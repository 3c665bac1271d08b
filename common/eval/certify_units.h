// Certification as evaluation units (`eval.certify_every` of a job): the whole
// valid space of a layout, in the canonical order `scoe certify` uses
// (ScenarioSpace::EnumerateMasks), split into EvalUnits that any evaluator
// worker can run, and the reducer that turns the units' results back into the
// CertifyReport that `scoe certify` would print for the same model: both go
// through BuildReport (common/eval/certify.h), so every figure is the same.
// Not thread-safe; the owner (a job's coordinator) serialises calls.
#ifndef SCOE_COMMON_EVAL_CERTIFY_UNITS_H_
#define SCOE_COMMON_EVAL_CERTIFY_UNITS_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/scenario_index.h"
#include "common/eval/evaluator.h"
#include "proto/certify.pb.h"
#include "proto/job.pb.h"

namespace scoe {

// Scenarios per certify unit (the default of eval.certify_unit_size): large
// enough that an evaluator's lockstep batch (500) drains once per several
// refills, small enough that two evaluators share the default space (229,765
// scenarios, 113 units) evenly.
inline constexpr int kCertifyUnitSize = 2048;

// The space is held whole (about 30 bytes a scenario), so its size is
// bounded: 20 million obstacle sets (the default layout has 249,900).
inline constexpr uint64_t kMaxObstacleSets = kMaxEnumeratedObstacleSets;

// Every valid scenario of `layout` in canonical order (copied from the
// process's shared index, scenario_index_cache.h). InvalidArgument when
// the layout has more than kMaxObstacleSets obstacle sets to check (the
// message says how many) or no valid scenario at all.
absl::StatusOr<std::vector<uint64_t>> EnumerateWholeSpace(
    const FactoryLayout& layout);

// The whole space with its exact optima (kNoPlan where no plan fits within
// max_steps), and where the optima came from.
struct WholeSpace {
  std::vector<uint64_t> masks;
  std::vector<int> optima;
  // "the cache <path>", "the planner, saved to <path>", "the planner".
  std::string optima_source;
  double optima_seconds = 0;  // wall seconds to load or solve them
};

// Enumerates the space and takes its optima from the optima cache in
// `cache_dir` (optima_cache.h) when one checks out; otherwise solves them on
// `threads` threads and saves them there (when `cache_dir` is not empty; a
// failed save is only noted in optima_source). The optima are a function of
// the layout, so a cached and a solved WholeSpace are equal.
absl::StatusOr<WholeSpace> LoadWholeSpace(const FactoryLayout& layout,
                                          const std::string& cache_dir,
                                          int threads);

// The position of one unit in the space: masks[begin, end).
struct CertifyRange {
  int64_t begin = 0;
  int64_t end = 0;
};

// `scenarios` split into consecutive ranges of `unit_size` (the last one
// shorter), covering each index exactly once, in order.
std::vector<CertifyRange> PlanCertifyUnits(int64_t scenarios, int unit_size);

// The evaluation unit of `range` for the model `model_version`.
EvalUnit MakeCertifyUnit(absl::Span<const uint64_t> masks, CertifyRange range,
                         int64_t model_version);

// Collects the results of the units of one plan, in any order, and reduces
// them to a CertifyReport.
class CertifyReducer {
 public:
  CertifyReducer(int64_t scenarios, std::vector<CertifyRange> ranges);

  int units() const { return static_cast<int>(ranges_.size()); }
  const CertifyRange& range(int unit) const { return ranges_[unit]; }
  // Stores unit `unit`'s result. InvalidArgument (nothing changes) for an
  // unknown unit, one already stored, or a result of the wrong size.
  absl::Status Add(int unit, const EvalResult& result);
  bool complete() const { return stored_ == units(); }
  // Every scenario's outcome in plan order (only meaningful when complete()).
  const std::vector<EpisodeOutcome>& outcomes() const { return outcomes_; }

  // The report BuildReport makes of these outcomes (`worst` scenarios
  // listed), with loop_cuts the sum of the units' loop cuts (a unit reports
  // its count, not which episodes were cut). `masks` and `optima` are the
  // space the plan was made for; `index` (the layout's), when given, numbers
  // the listed scenarios. Only when complete().
  CertifyReport Report(const FactoryLayout& layout,
                       absl::Span<const uint64_t> masks,
                       absl::Span<const int> optima, int worst,
                       const ScenarioIndex* index = nullptr) const;

 private:
  std::vector<CertifyRange> ranges_;
  std::vector<EpisodeOutcome> outcomes_;
  std::vector<bool> have_;
  int stored_ = 0;
  int64_t loop_cuts_ = 0;
};

// eval.certify_unit_size, or kCertifyUnitSize when it is unset.
int CertifyUnitSize(const EvalProtocol& ev);

// One certification of `masks` run as units by a job's phase: the plan's
// units, numbered from `*next_unit_id` (which it advances) and appended to
// `*ready`, and the reducer of their results, found by unit id. Used by the
// certify phase and by the counterexample curriculum's passes.
class CertifyRun {
 public:
  CertifyRun(absl::Span<const uint64_t> masks, int unit_size,
             int64_t model_version, int64_t* next_unit_id,
             std::vector<WorkUnit>* ready);

  // Stores the result of unit `unit_id`: InternalError naming `what` (the
  // phase) for a unit not of this run, else as CertifyReducer::Add.
  absl::Status Add(int64_t unit_id, const EvalResult& result,
                   absl::string_view what);
  const CertifyReducer& reducer() const { return reducer_; }

 private:
  CertifyReducer reducer_;
  absl::flat_hash_map<int64_t, int> unit_of_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVAL_CERTIFY_UNITS_H_
