#include "common/experiment/sweep_results.h"

#include <sys/stat.h>

#include <map>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/base/text_proto.h"
#include "common/experiment/sweep.h"
#include "common/results/results_files.h"
#include "proto/job.pb.h"

namespace scoe {
namespace {

// The summary.txt keys copied into sweep.csv, in column order.
constexpr const char* kFigures[] = {
    kSummaryEpisodes,          kSummaryFinalMeanScore,
    kSummaryFinalSuccessRate,  kSummaryFinalMeanGap,
    kSummaryTrainSeconds,      kSummaryReevaluateSeconds,
    kSummaryGenerationSeconds, kSummarySnapshotSeconds,
    kSummaryEvaluations,       kSummaryCacheHits,
    kSummaryGenerations};

bool Exists(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace

absl::StatusOr<bool> HasCompleteResults(const std::string& dir,
                                        const std::string& job_id) {
  const std::string spec_path = ResultsPath(dir, kSpecFile);
  if (!Exists(spec_path)) return false;
  JobSpec spec;
  const absl::Status parsed = ReadTextProto(spec_path, &spec);
  if (!parsed.ok() || JobIdOf(spec) != job_id) {
    return absl::FailedPreconditionError(absl::StrCat(
        "'", dir, "' holds the results of another job (its spec.textproto ",
        parsed.ok() ? absl::StrCat("is job ", JobIdOf(spec))
                    : std::string("does not parse"),
        ", not ", job_id, "); move it away or choose another --out"));
  }
  for (const std::string& f : CompleteResultsFiles(spec.mode())) {
    if (!Exists(ResultsPath(dir, f))) return false;
  }
  return true;
}

absl::StatusOr<std::string> SweepCsv(const std::vector<std::string>& fields,
                                     const std::vector<SweepCsvRow>& rows) {
  std::vector<std::string> header = fields;
  header.push_back("job_id");
  header.push_back("state");
  for (const char* f : kFigures) header.push_back(f);
  std::string csv = absl::StrCat(absl::StrJoin(header, ","), "\n");
  for (const SweepCsvRow& row : rows) {
    std::vector<std::string> cells;
    for (const std::string& v : row.values) cells.push_back(CsvField(v));
    cells.push_back(row.job_id);
    cells.push_back(row.state);
    std::map<std::string, std::string> summary;
    if (row.state == "succeeded") {
      auto s = ReadSummary(row.dir);
      if (!s.ok()) return s.status();
      summary = *std::move(s);
    }
    for (const char* f : kFigures) {
      auto it = summary.find(f);
      cells.push_back(it == summary.end() ? "" : CsvField(it->second));
    }
    absl::StrAppend(&csv, absl::StrJoin(cells, ","), "\n");
  }
  return csv;
}

}  // namespace scoe
