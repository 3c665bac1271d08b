// The files of a job's results directory as files: their names, which of them
// a complete directory has, and the formats other programs read back
// (hardest.csv and the CSVs of scenarios, summary.txt), each written and
// parsed here only, with its columns or keys named once. What goes into them
// is the writer's (common/runner/results_dir.h); `scoe certify` and the sweep
// results (common/experiment/sweep_results.h) read them through this module.
//
// Threading: plain functions on values; no state.
#ifndef SCOE_COMMON_RESULTS_RESULTS_FILES_H_
#define SCOE_COMMON_RESULTS_RESULTS_FILES_H_

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "absl/types/span.h"
#include "common/domain/layout.h"
#include "common/domain/scenario_index.h"

namespace scoe {

// File names.
inline constexpr char kSpecFile[] = "spec.textproto";
inline constexpr char kCurveCsv[] = "curve.csv";
inline constexpr char kTrainCsv[] = "train.csv";
inline constexpr char kHardestCsv[] = "hardest.csv";
inline constexpr char kHardestTxt[] = "hardest.txt";
inline constexpr char kModelFile[] = "model.pb";
inline constexpr char kLearnerFile[] = "learner.pb";
inline constexpr char kSummaryFile[] = "summary.txt";
inline constexpr char kSuiteFile[] = "suite.textproto";
inline constexpr char kRoundsCsv[] = "rounds.csv";
inline constexpr char kBufferCsv[] = "buffer.csv";
inline constexpr char kAuditCsv[] = "audit.csv";
inline constexpr char kPopulationCsv[] = "population.csv";
inline constexpr char kWorst1Csv[] = "worst1.csv";
// A job of mode certify: its CertifyReport (binary), what `scoe certify
// --server` prints.
inline constexpr char kCertifyFile[] = "certify.pb";

// `dir`/`name`.
std::string ResultsPath(absl::string_view dir, absl::string_view name);

// The files every complete results directory of a job of `mode` holds (the
// optional ones, audit.csv or buffer.csv, are not among them).
std::vector<std::string> CompleteResultsFiles(absl::string_view mode);

// ---- hardest.csv: the job's hardest scenarios, hardest first ----

// The columns, in file order. Files written before scenario ids lack the
// last one.
inline constexpr const char* kHardestColumns[] = {"rank", "scenario", "fitness",
                                                  "success", "id"};

struct HardestRow {
  uint64_t scenario = 0;  // obstacle mask
  int64_t fitness = 0;
  bool success = false;
  // The scenario's id in the layout's ScenarioIndex; -1 when the space is
  // too large to number (the cell is empty).
  int64_t id = -1;
};

// The file: the header, then one row per scenario ranked 1, 2, ... in order,
// the scenario quoted ("x,y;x,y;...").
std::string FormatHardestCsv(const FactoryLayout& layout,
                             absl::Span<const HardestRow> rows);

// Parses a hardest.csv (with or without the id column; an id may be empty),
// returning the scenarios in file order as masks. Given `index` (the
// layout's), a row's id must be its scenario's id. Errors name the file, the
// line and what is wrong (a scenario invalid for `layout` included).
absl::StatusOr<std::vector<uint64_t>> ParseHardestCsv(
    const FactoryLayout& layout, absl::string_view text,
    absl::string_view source_name, const ScenarioIndex* index = nullptr);

// Parses any CSV of scenarios of a results directory (buffer.csv,
// population.csv, hardest.csv): a header with a "scenario" column, then one
// row per scenario with the scenario quoted; the other columns are ignored.
// Returns the masks in file order. Errors as ParseHardestCsv's.
absl::StatusOr<std::vector<uint64_t>> ParseMembersCsv(
    const FactoryLayout& layout, absl::string_view text,
    absl::string_view source_name);

// ---- summary.txt: "key value" lines ----

// The keys, in file order (a curriculum job adds the last two).
inline constexpr char kSummaryMode[] = "mode";
inline constexpr char kSummarySeed[] = "seed";
inline constexpr char kSummaryEpisodes[] = "episodes";
inline constexpr char kSummaryFinalMeanScore[] = "final_mean_score";
inline constexpr char kSummaryFinalSuccessRate[] = "final_success_rate";
inline constexpr char kSummaryFinalMeanGap[] = "final_mean_gap";
inline constexpr char kSummaryTrainSeconds[] = "train_seconds";
inline constexpr char kSummaryReevaluateSeconds[] = "reevaluate_seconds";
inline constexpr char kSummaryGenerationSeconds[] = "generation_seconds";
inline constexpr char kSummarySnapshotSeconds[] = "snapshot_seconds";
inline constexpr char kSummaryEvaluations[] = "evaluations";
inline constexpr char kSummaryCacheHits[] = "cache_hits";
inline constexpr char kSummaryLoopCuts[] = "loop_cuts";
inline constexpr char kSummaryGenerations[] = "generations";
inline constexpr char kSummaryCurriculum[] = "curriculum";
inline constexpr char kSummaryScore[] = "score";
// The counterexample curriculum's passes and re-checks: wall seconds, and
// the scenarios its passes played.
inline constexpr char kSummaryCounterexampleSeconds[] =
    "counterexample_seconds";
inline constexpr char kSummaryCounterexampleEvaluations[] =
    "counterexample_evaluations";

// One line of summary.txt: the key and the value as text (the writer fixes
// each number's format).
struct SummaryLine {
  const char* key;
  std::string value;
};
std::string FormatSummary(absl::Span<const SummaryLine> lines);
// Key -> value of a summary.txt's text.
std::map<std::string, std::string> ParseSummary(absl::string_view text);
// ParseSummary of `dir`/summary.txt.
absl::StatusOr<std::map<std::string, std::string>> ReadSummary(
    const std::string& dir);

}  // namespace scoe

#endif  // SCOE_COMMON_RESULTS_RESULTS_FILES_H_
