// The results directory's file formats (common/results/results_files.h):
// hardest.csv written with its named columns and read back (ids checked
// against the layout's index), the files a complete directory holds, and
// summary.txt both ways. The parsers' refusals are in
// tests/eval/certify_test.cc (`scoe certify` reads these files).
#include "common/results/results_files.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/domain/scenario_index_cache.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

using ::testing::Contains;
using ::testing::ElementsAre;
using ::testing::Not;

FactoryLayout Small() {
  auto l = ParseLayout(kSmallLayout, "small");
  EXPECT_TRUE(l.ok()) << l.status();
  return *l;
}

TEST(HardestCsv, WrittenWithItsColumnsAndReadBack) {
  const FactoryLayout l = Small();
  auto index = SharedScenarioIndex(l);
  ASSERT_TRUE(index.ok()) << index.status();
  const uint64_t a = *(*index)->MaskOf(3), b = *(*index)->MaskOf(40);
  const std::vector<HardestRow> rows = {{a, -1210, false, 3},
                                        {b, 57, true, -1}};
  const std::string csv = FormatHardestCsv(l, rows);
  EXPECT_EQ(csv, "rank,scenario,fitness,success,id\n1,\"" +
                     FormatScenario(l, ScenarioFromMask(a)) +
                     "\",-1210,0,3\n2,\"" +
                     FormatScenario(l, ScenarioFromMask(b)) + "\",57,1,\n");
  auto parsed = ParseHardestCsv(l, csv, "hardest.csv", index->get());
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_THAT(*parsed, ElementsAre(a, b));
  // Any CSV of scenarios reads its "scenario" column.
  auto members = ParseMembersCsv(l, csv, "hardest.csv");
  ASSERT_TRUE(members.ok()) << members.status();
  EXPECT_THAT(*members, ElementsAre(a, b));
  // A wrong id is refused when the index is given.
  const std::vector<HardestRow> wrong = {{a, 0, false, 4}};
  EXPECT_FALSE(
      ParseHardestCsv(l, FormatHardestCsv(l, wrong), "h.csv", index->get())
          .ok());
}

TEST(ResultsFiles, ACompleteDirectoryHasTheSuiteOnlyInScoeMode) {
  const std::vector<std::string> random = CompleteResultsFiles("random");
  EXPECT_THAT(random, Contains("hardest.csv"));
  EXPECT_THAT(random, Contains("summary.txt"));
  EXPECT_THAT(random, Not(Contains("suite.textproto")));
  EXPECT_THAT(CompleteResultsFiles("scoe"), Contains("suite.textproto"));
}

TEST(Summary, KeyValueLinesBothWays) {
  const std::string text =
      FormatSummary({{kSummaryMode, "scoe"}, {kSummaryEpisodes, "12"}});
  EXPECT_EQ(text, "mode scoe\nepisodes 12\n");
  const auto summary = ParseSummary(text + "curriculum plr\n");
  EXPECT_EQ(summary.size(), 3u);
  EXPECT_EQ(summary.at(kSummaryEpisodes), "12");
  EXPECT_EQ(summary.at(kSummaryCurriculum), "plr");
}

}  // namespace
}  // namespace scoe
