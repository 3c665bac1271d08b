// The in-process runner (common/runner/local_runner.h) and the results
// directory it writes (common/runner/results_dir.h): a job gives the same
// outcome on one or two threads and driven by hand, and every file of the
// directory holds what the coordinator holds.
#include "common/runner/local_runner.h"

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "common/domain/scenario_index.h"
#include "common/runner/results_dir.h"
#include "gmock/gmock.h"
#include "google/protobuf/text_format.h"
#include "google/protobuf/util/message_differencer.h"
#include "gtest/gtest.h"
#include "tests/testing/coordinator_driving.h"
#include "tests/testing/small_job.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::google::protobuf::util::MessageDifferencer;
using ::scoe::testing::MustCreateCoordinator;
using ::scoe::testing::Outcome;
using ::testing::HasSubstr;

TEST(LocalRunnerTest, SameDescriptionSameResultOnOneOrTwoThreads) {
  const JobSpec spec = SmallJob("scoe", "eval_unit_size: 5");
  int progress_calls = 0;
  auto one = RunJob(spec, 1, [&](const Coordinator&) { ++progress_calls; });
  ASSERT_TRUE(one.ok()) << one.status();
  auto two = RunJob(spec, 2, nullptr);
  ASSERT_TRUE(two.ok()) << two.status();
  auto again = RunJob(spec, 1, nullptr);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*one)->done());
  EXPECT_GT(progress_calls, 10);
  EXPECT_EQ(Outcome(**one), Outcome(**two));
  EXPECT_EQ(Outcome(**one), Outcome(**again));
  // And the same as driving it by hand with the default unit size: units
  // are a transport detail.
  auto by_hand = MustCreateCoordinator(SmallJob("scoe", ""));
  Drive(*by_hand);
  EXPECT_EQ(Outcome(*by_hand), Outcome(**one));
  // A different seed gives a different job.
  JobSpec other = spec;
  other.set_seed(4);
  auto different = RunJob(other, 2, nullptr);
  ASSERT_TRUE(different.ok());
  EXPECT_NE(Outcome(**different), Outcome(**one));
}

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int Lines(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
}

TEST(LocalRunnerTest, WriteResultsWritesTheResultsDirectory) {
  auto job = RunJob(SmallJob("scoe", ""), 2, nullptr);
  ASSERT_TRUE(job.ok()) << job.status();
  const Coordinator& c = **job;
  TempDir tmp("local_runner_test_");
  ASSERT_TRUE(tmp.ok()) << tmp.error();
  const std::string dir = tmp.path() + "/results";
  ASSERT_TRUE(WriteResults(c, dir).ok());

  const std::string curve = ReadAll(dir + "/curve.csv");
  EXPECT_EQ(curve.substr(0, curve.find('\n')),
            "episodes,train_seconds,mean_score,success_rate,mean_gap,model_"
            "version,distinct,mean_distance");
  EXPECT_EQ(Lines(curve), 1 + static_cast<int>(c.curve().size()));
  EXPECT_THAT(curve, HasSubstr("\n12,"));
  // The population's measures close each row: the last row is the last
  // round's.
  const RoundPoint& last = c.rounds().back();
  EXPECT_THAT(curve, HasSubstr(absl::StrFormat(",%d,%.4f\n", last.distinct(),
                                               last.mean_distance())));
  const std::string rounds = ReadAll(dir + "/rounds.csv");
  EXPECT_EQ(rounds.substr(0, rounds.find('\n')),
            "round,first_episode,episodes,replayed,distinct,mean_distance");
  EXPECT_EQ(Lines(rounds), 1 + 3);
  EXPECT_THAT(rounds,
              HasSubstr(absl::StrFormat("\n2,8,4,4,%d,%.4f\n", last.distinct(),
                                        last.mean_distance())));
  const std::string train = ReadAll(dir + "/train.csv");
  EXPECT_EQ(Lines(train), 1 + 12);
  const std::string hardest_csv = ReadAll(dir + "/hardest.csv");
  EXPECT_EQ(Lines(hardest_csv), 1 + 3);
  // Each row ends with its scenario's id (the last column).
  auto index = ScenarioIndex::Build(c.layout());
  ASSERT_TRUE(index.ok()) << index.status();
  EXPECT_EQ(hardest_csv.substr(0, hardest_csv.find('\n')),
            "rank,scenario,fitness,success,id");
  const std::vector<std::string> rows =
      absl::StrSplit(hardest_csv, '\n', absl::SkipEmpty());
  ASSERT_EQ(rows.size(), 1u + c.hardest().size());
  for (size_t i = 0; i < c.hardest().size(); ++i) {
    const uint64_t m = c.hardest()[i].scenario();
    EXPECT_EQ(
        rows[i + 1],
        absl::StrFormat("%d,\"%s\",%d,%d,%d", i + 1,
                        FormatScenario(c.layout(), ScenarioFromMask(m)),
                        c.hardest()[i].fitness(),
                        c.hardest()[i].success() ? 1 : 0, *index->IdOf(m)));
  }
  const std::string hardest = ReadAll(dir + "/hardest.txt");
  EXPECT_EQ(Lines(hardest), 3);
  EXPECT_EQ(
      hardest.substr(0, hardest.find('\n')),
      FormatScenario(c.layout(), ScenarioFromMask(c.hardest()[0].scenario())));
  Model model;
  ASSERT_TRUE(model.ParseFromString(ReadAll(dir + "/model.pb")));
  EXPECT_TRUE(MessageDifferencer::Equals(model, c.model()));
  LearnerState learner;
  ASSERT_TRUE(learner.ParseFromString(ReadAll(dir + "/learner.pb")));
  EXPECT_EQ(learner.episodes(), 12);
  JobSpec spec;
  ASSERT_TRUE(google::protobuf::TextFormat::ParseFromString(
      ReadAll(dir + "/spec.textproto"), &spec));
  EXPECT_TRUE(MessageDifferencer::Equals(spec, c.spec()));
  const std::string summary = ReadAll(dir + "/summary.txt");
  EXPECT_THAT(summary, HasSubstr("mode scoe\n"));
  EXPECT_THAT(summary, HasSubstr("episodes 12\n"));
  EXPECT_THAT(summary, HasSubstr("generations 4\n"));
  EXPECT_FALSE(ReadAll(dir + "/suite.textproto").empty());  // SCoE mode
  // A file where the directory should be is an error, not a crash.
  const std::string file = tmp.path() + "/file";
  std::ofstream(file) << "x";
  EXPECT_FALSE(WriteResults(c, file + "/sub").ok());
}

}  // namespace
}  // namespace scoe
