// The job store alone (server/job_store.h): the data-directory layout, the
// write-behind writer (in order, drained on shutdown), the learner file
// written only when its version changes and the old one removed after the
// checkpoint naming the new one.
#include "server/job_store.h"

#include <unistd.h>

#include <string>

#include "common/base/file_io.h"
#include "common/base/text_proto.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::IsEmpty;
using ::testing::UnorderedElementsAre;

class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    data_ = tmp_.path() + "/data";
  }
  bool Exists(const std::string& rel) {
    return ::access((data_ + "/" + rel).c_str(), F_OK) == 0;
  }
  JobCheckpoint Checkpoint(int64_t version, float weight) {
    JobCheckpoint cp;
    cp.set_model_version(version);
    cp.set_episodes(version * 10);
    cp.mutable_learner()->add_online(weight);
    return cp;
  }

  TempDir tmp_{"scoe-job-store-test-", ::testing::TempDir()};
  std::string data_;
};

TEST_F(JobStoreTest, OpenNeedsADataDirAndMakesTheLayout) {
  EXPECT_EQ(JobStore("").Open().message(), "--data-dir is required");
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  EXPECT_TRUE(Exists("jobs"));
  EXPECT_TRUE(Exists("sweeps"));
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  ASSERT_TRUE(store.MakeJobDir("abc").ok());
  EXPECT_THAT(store.JobIds(), UnorderedElementsAre("j1", "abc"));
  EXPECT_EQ(store.JobDir("j1"), data_ + "/jobs/j1");
  EXPECT_EQ(store.ResultsDir("j1"), data_ + "/jobs/j1/results");
}

TEST_F(JobStoreTest, QueuedWritesLandInOrderAndShutdownDrainsThem) {
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  // No writer yet: waiting returns at once, nothing is written.
  v1::JobMeta meta;
  meta.set_job_id("j1");
  meta.set_order(1);
  store.SaveMeta("j1", meta);
  store.WaitForWrites(store.WriteTicket());
  EXPECT_FALSE(Exists("jobs/j1/meta.pb"));
  meta.set_order(2);
  store.SaveMeta("j1", meta);  // the later write wins
  store.StartWriter();
  store.WaitForWrites(store.WriteTicket());
  v1::JobMeta back;
  ASSERT_TRUE(store.ReadMeta("j1", &back).ok());
  EXPECT_EQ(back.order(), 2);
  EXPECT_EQ(*ReadFile(data_ + "/jobs/j1/meta.pb"), meta.SerializeAsString());

  SweepRecord rec;
  rec.set_sweep_id("s1");
  store.SaveSweep(rec);
  store.Shutdown();
  store.Join();
  EXPECT_THAT(store.SweepPaths(), ElementsAre(data_ + "/sweeps/s1.pb"));
  SweepRecord rec_back;
  ASSERT_TRUE(store.ReadSweep(data_ + "/sweeps/s1.pb", &rec_back).ok());
  EXPECT_EQ(rec_back.sweep_id(), "s1");
}

TEST_F(JobStoreTest, TheLearnerFileIsWrittenOnlyForANewVersion) {
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  store.StartWriter();
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), -1), 3);
  store.WaitForWrites(store.WriteTicket());
  EXPECT_TRUE(Exists("jobs/j1/learner-3.pb"));
  JobCheckpoint on_disk;
  ASSERT_TRUE(ReadBinaryProto(data_ + "/jobs/j1/checkpoint.pb", &on_disk).ok());
  EXPECT_FALSE(on_disk.has_learner());
  EXPECT_EQ(on_disk.episodes(), 30);

  // Same version: the learner file is not written again.
  ASSERT_EQ(::unlink((data_ + "/jobs/j1/learner-3.pb").c_str()), 0);
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), 3), 3);
  store.WaitForWrites(store.WriteTicket());
  EXPECT_FALSE(Exists("jobs/j1/learner-3.pb"));

  // A new version replaces the old file once the checkpoint names it.
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), -1), 3);
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(4, 0.25f), 3), 4);
  store.WaitForWrites(store.WriteTicket());
  EXPECT_FALSE(Exists("jobs/j1/learner-3.pb"));
  EXPECT_TRUE(Exists("jobs/j1/learner-4.pb"));
  JobCheckpoint cp;
  ASSERT_TRUE(store.ReadCheckpoint("j1", &cp).ok());
  EXPECT_EQ(cp.model_version(), 4);
  ASSERT_EQ(cp.learner().online_size(), 1);
  EXPECT_EQ(cp.learner().online(0), 0.25f);
}

TEST_F(JobStoreTest, ForgetRunKeepsTheMetaAndResultsSkipTemporaryFiles) {
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  store.StartWriter();
  store.SaveMeta("j1", v1::JobMeta());
  store.SaveCheckpoint("j1", Checkpoint(1, 1.0f), -1);
  store.WaitForWrites(store.WriteTicket());
  store.ForgetRun("j1");
  EXPECT_TRUE(Exists("jobs/j1/meta.pb"));
  EXPECT_FALSE(Exists("jobs/j1/checkpoint.pb"));
  EXPECT_FALSE(Exists("jobs/j1/learner-1.pb"));

  ASSERT_TRUE(MakeDirs(store.ResultsDir("j1")).ok());
  ASSERT_TRUE(
      WriteFileAtomic(store.ResultsDir("j1") + "/curve.csv", "1,2\n").ok());
  ASSERT_TRUE(WriteFileAtomic(store.ResultsDir("j1") + "/x.tmp", "no").ok());
  auto results = store.ReadResults("j1");
  ASSERT_TRUE(results.ok()) << results.status();
  ASSERT_EQ(results->files_size(), 1);
  EXPECT_EQ(results->files(0).name(), "curve.csv");
  EXPECT_EQ(results->files(0).content(), "1,2\n");
}

}  // namespace
}  // namespace scoe
