// See results_files.h.
#include "common/results/results_files.h"

#include <algorithm>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/base/file_io.h"
#include "common/domain/scenario.h"

namespace scoe {
namespace {

// A scenario cell of a results CSV: parsed and valid for `layout`, or an
// error starting with `where` (file and line).
absl::StatusOr<Scenario> ParseValidScenario(const FactoryLayout& layout,
                                            const ScenarioSpace& space,
                                            absl::string_view text,
                                            absl::string_view where) {
  auto s = ParseScenario(layout, text);
  if (!s.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(where, s.status().message()));
  }
  if (auto st = space.Check(*s); !st.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, "scenario \"", FormatScenario(layout, *s),
        "\" is not a valid scenario of the model's layout: ", st.message()));
  }
  return s;
}

// The header line of hardest.csv, without its newline.
std::string HardestHeader(bool with_ids) {
  constexpr size_t kColumns = sizeof(kHardestColumns) / sizeof(char*);
  return absl::StrJoin(kHardestColumns,
                       kHardestColumns + (with_ids ? kColumns : kColumns - 1),
                       ",");
}

// A CSV file's header and its non-empty rows, trailing whitespace stripped,
// each row with the start of its errors ("<source> line <n>: ").
struct CsvLines {
  absl::string_view header;
  struct Row {
    absl::string_view line;
    std::string where;
  };
  std::vector<Row> rows;
};

CsvLines SplitCsv(absl::string_view text, absl::string_view source_name) {
  // Never empty: splitting "" gives one empty line.
  const std::vector<absl::string_view> lines = absl::StrSplit(text, '\n');
  CsvLines csv;
  csv.header = absl::StripTrailingAsciiWhitespace(lines[0]);
  for (size_t i = 1; i < lines.size(); ++i) {
    const absl::string_view line = absl::StripTrailingAsciiWhitespace(lines[i]);
    if (line.empty()) continue;
    csv.rows.push_back(
        {line, absl::StrCat(source_name, " line ", i + 1, ": ")});
  }
  return csv;
}

}  // namespace

std::string ResultsPath(absl::string_view dir, absl::string_view name) {
  return absl::StrCat(dir, "/", name);
}

std::vector<std::string> CompleteResultsFiles(absl::string_view mode) {
  std::vector<std::string> files = {kCurveCsv,   kTrainCsv,  kHardestCsv,
                                    kHardestTxt, kModelFile, kLearnerFile,
                                    kSummaryFile};
  if (mode == "scoe") files.push_back(kSuiteFile);
  if (mode == "certify") files.push_back(kCertifyFile);
  return files;
}

std::string FormatHardestCsv(const FactoryLayout& layout,
                             absl::Span<const HardestRow> rows) {
  std::string csv = absl::StrCat(HardestHeader(/*with_ids=*/true), "\n");
  int rank = 0;
  for (const HardestRow& r : rows) {
    absl::StrAppendFormat(&csv, "%d,\"%s\",%d,%d,%s\n", ++rank,
                          FormatScenario(layout, ScenarioFromMask(r.scenario)),
                          r.fitness, r.success ? 1 : 0,
                          r.id >= 0 ? absl::StrCat(r.id) : std::string());
  }
  return csv;
}

absl::StatusOr<std::vector<uint64_t>> ParseHardestCsv(
    const FactoryLayout& layout, absl::string_view text,
    absl::string_view source_name, const ScenarioIndex* index) {
  // The header since scenario ids; files written before have no id column.
  const std::string header = HardestHeader(/*with_ids=*/true);
  const std::string header_without_ids = HardestHeader(/*with_ids=*/false);
  const std::string expected = absl::StrCat(
      "expected the hardest.csv of a results directory: the header \"", header,
      "\" (or \"", header_without_ids,
      "\"), then rows such as 1,\"0,3;2,5;4,1;6,6\",-1210,0,1234");
  const CsvLines csv = SplitCsv(text, source_name);
  if (csv.header != header && csv.header != header_without_ids) {
    return absl::InvalidArgumentError(
        absl::StrCat(source_name, " line 1: \"", csv.header,
                     "\" is not the header; ", expected));
  }
  const bool with_ids = csv.header == header;
  ScenarioSpace space(layout);
  std::vector<uint64_t> out;
  for (const auto& [line, where] : csv.rows) {
    // rank,"scenario",fitness,success[,id]: the scenario holds commas; the id
    // may be empty (a space too large to number).
    const size_t open = line.find(",\"");
    const size_t close = open == absl::string_view::npos
                             ? absl::string_view::npos
                             : line.find("\",", open + 2);
    int64_t rank = 0, fitness = 0, id = -1;
    int success = -1;
    std::vector<absl::string_view> tail;
    if (close != absl::string_view::npos) {
      tail = absl::StrSplit(line.substr(close + 2), ',');
    }
    if (close == absl::string_view::npos ||
        !absl::SimpleAtoi(line.substr(0, open), &rank) ||
        tail.size() != (with_ids ? 3u : 2u) ||
        !absl::SimpleAtoi(tail[0], &fitness) ||
        !absl::SimpleAtoi(tail[1], &success) ||
        (success != 0 && success != 1) ||
        (with_ids && !tail[2].empty() &&
         (!absl::SimpleAtoi(tail[2], &id) || id < 0))) {
      return absl::InvalidArgumentError(
          absl::StrCat(where, "\"", line, "\" is not a row; ", expected));
    }
    auto s = ParseValidScenario(layout, space,
                                line.substr(open + 2, close - open - 2), where);
    if (!s.ok()) return s.status();
    if (index != nullptr && id >= 0) {
      auto actual = index->IdOf(*s);
      if (!actual.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat(where, actual.status().message()));
      }
      if (*actual != id) {
        return absl::InvalidArgumentError(absl::StrCat(
            where, "id ", id, " is not the id of scenario \"",
            FormatScenario(layout, s->Canonical()), "\" (", *actual,
            " in the model's layout): the file was written for another "
            "layout or edited"));
      }
    }
    out.push_back(s->Mask());
  }
  if (out.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        source_name,
        " has no scenarios (random-mode jobs export none; use the results of "
        "a SCoE job)"));
  }
  return out;
}

absl::StatusOr<std::vector<uint64_t>> ParseMembersCsv(
    const FactoryLayout& layout, absl::string_view text,
    absl::string_view source_name) {
  const std::string expected =
      "expected a results directory's buffer.csv, population.csv or "
      "hardest.csv: a header with a \"scenario\" column, then rows with the "
      "scenario quoted, such as 1,\"0,3;2,5;4,1;6,6\",0.5,12";
  const CsvLines csv = SplitCsv(text, source_name);
  const std::vector<absl::string_view> columns =
      absl::StrSplit(csv.header, ',');
  if (std::find(columns.begin(), columns.end(), "scenario") == columns.end()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source_name, " line 1: \"", csv.header,
                     "\" has no scenario column; ", expected));
  }
  ScenarioSpace space(layout);
  std::vector<uint64_t> out;
  for (const auto& [line, where] : csv.rows) {
    const size_t open = line.find('"');
    const size_t close = open == absl::string_view::npos
                             ? absl::string_view::npos
                             : line.find('"', open + 1);
    if (close == absl::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat(
          where, "\"", line, "\" has no quoted scenario; ", expected));
    }
    auto s = ParseValidScenario(layout, space,
                                line.substr(open + 1, close - open - 1), where);
    if (!s.ok()) return s.status();
    out.push_back(s->Mask());
  }
  if (out.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source_name,
                     " has no scenarios (a job's buffer is empty before its "
                     "first scoring phase; random-mode jobs have none)"));
  }
  return out;
}

std::string FormatSummary(absl::Span<const SummaryLine> lines) {
  std::string text;
  for (const SummaryLine& l : lines)
    absl::StrAppend(&text, l.key, " ", l.value, "\n");
  return text;
}

std::map<std::string, std::string> ParseSummary(absl::string_view text) {
  std::map<std::string, std::string> summary;
  for (absl::string_view line : absl::StrSplit(text, '\n', absl::SkipEmpty())) {
    std::pair<std::string, std::string> kv =
        absl::StrSplit(line, absl::MaxSplits(' ', 1));
    summary[kv.first] = kv.second;
  }
  return summary;
}

absl::StatusOr<std::map<std::string, std::string>> ReadSummary(
    const std::string& dir) {
  auto text = ReadFile(ResultsPath(dir, kSummaryFile));
  if (!text.ok()) return text.status();
  return ParseSummary(*text);
}

}  // namespace scoe
