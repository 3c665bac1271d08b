// The job store alone (server/job_store.h): the data-directory layout, the
// write-behind writer (in order, drained on shutdown), the learner file
// written only when its version changes and the old one removed after the
// checkpoint naming the new one; sealed files checked on read, the fallback
// to the previous checkpoint, and a full disk (a real small tmpfs): the
// stall, the retry on the store's clock, other jobs going on.
#include "server/job_store.h"

#include <unistd.h>

#include <initializer_list>
#include <string>

#include "absl/time/clock.h"
#include "common/base/content_hash.h"
#include "common/base/file_io.h"
#include "common/base/text_proto.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/sealed_file.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/small_fs.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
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
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_FALSE(Exists("jobs/j1/meta.pb"));
  meta.set_order(2);
  store.SaveMeta("j1", meta);  // the later write wins
  store.StartWriter();
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  v1::JobMeta back;
  ASSERT_TRUE(store.ReadMeta("j1", &back).ok());
  EXPECT_EQ(back.order(), 2);
  EXPECT_EQ(*ReadFile(data_ + "/jobs/j1/meta.pb"), SealMessage(meta));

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
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_TRUE(Exists("jobs/j1/learner-3.pb"));
  JobCheckpoint on_disk;
  ASSERT_TRUE(ReadSealedProto(data_ + "/jobs/j1/checkpoint.pb", &on_disk).ok());
  EXPECT_FALSE(on_disk.has_learner());
  EXPECT_EQ(on_disk.episodes(), 30);

  // Same version: the learner file is not written again.
  ASSERT_EQ(::unlink((data_ + "/jobs/j1/learner-3.pb").c_str()), 0);
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), 3), 3);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_FALSE(Exists("jobs/j1/learner-3.pb"));

  // A new version: the previous checkpoint keeps its learner file until a
  // checkpoint after the new one is down.
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), -1), 3);
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(4, 0.25f), 3), 4);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_TRUE(Exists("jobs/j1/learner-3.pb"));
  EXPECT_TRUE(Exists("jobs/j1/learner-4.pb"));
  JobCheckpoint prev;
  ASSERT_TRUE(
      ReadSealedProto(data_ + "/jobs/j1/checkpoint.prev.pb", &prev).ok());
  EXPECT_EQ(prev.model_version(), 3);
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(5, 0.125f), 4), 5);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_FALSE(Exists("jobs/j1/learner-3.pb"));
  EXPECT_TRUE(Exists("jobs/j1/learner-4.pb"));
  JobCheckpoint cp;
  std::vector<std::string> damaged;
  ASSERT_TRUE(store.LoadCheckpoint("j1", &cp, &damaged).ok());
  EXPECT_THAT(damaged, IsEmpty());
  EXPECT_EQ(cp.model_version(), 5);
  ASSERT_EQ(cp.learner().online_size(), 1);
  EXPECT_EQ(cp.learner().online(0), 0.125f);
}

// A writer that falls behind writes only the newest checkpoint and meta of a
// job: a newer one replaces one still waiting, never across a learner file.
TEST_F(JobStoreTest, ANewerCheckpointReplacesOneNotWrittenYet) {
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  v1::JobMeta meta;
  meta.set_job_id("j1");
  // No writer yet: everything waits in the queue.
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(3, 0.5f), -1), 3);
  meta.set_order(1);
  store.SaveMeta("j1", meta);
  JobCheckpoint later = Checkpoint(3, 0.5f);
  later.set_episodes(31);
  EXPECT_EQ(store.SaveCheckpoint("j1", later, 3), 3);
  meta.set_order(2);
  store.SaveMeta("j1", meta);
  EXPECT_EQ(store.Coalesced(), 2);
  EXPECT_EQ(store.WriteTicket(), 3);  // learner-3, checkpoint, meta
  // A new version queues its learner file, and nothing is replaced across
  // it: the checkpoint naming version 3 still lands before version 4's.
  EXPECT_EQ(store.SaveCheckpoint("j1", Checkpoint(4, 0.25f), 3), 4);
  meta.set_order(3);
  store.SaveMeta("j1", meta);
  EXPECT_EQ(store.Coalesced(), 2);
  EXPECT_EQ(store.WriteTicket(), 6);
  store.StartWriter();
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  JobCheckpoint cp, prev;
  ASSERT_TRUE(ReadSealedProto(data_ + "/jobs/j1/checkpoint.pb", &cp).ok());
  ASSERT_TRUE(
      ReadSealedProto(data_ + "/jobs/j1/checkpoint.prev.pb", &prev).ok());
  EXPECT_EQ(cp.model_version(), 4);
  EXPECT_EQ(prev.model_version(), 3);
  EXPECT_EQ(prev.episodes(), 31);  // the replacement's content
  EXPECT_TRUE(Exists("jobs/j1/learner-3.pb"));
  EXPECT_TRUE(Exists("jobs/j1/learner-4.pb"));
  v1::JobMeta back;
  ASSERT_TRUE(store.ReadMeta("j1", &back).ok());
  EXPECT_EQ(back.order(), 3);
  std::vector<std::string> damaged;
  ASSERT_TRUE(store.LoadCheckpoint("j1", &cp, &damaged).ok());
  EXPECT_THAT(damaged, IsEmpty());
  EXPECT_EQ(cp.learner().online(0), 0.25f);
  store.Shutdown();
  store.Join();
}

// Two checkpoints down (versions 1 and 2) in a fresh store.
class DamagedCheckpointTest : public JobStoreTest {
 protected:
  void SetUp() override {
    JobStoreTest::SetUp();
    JobStore store(data_);
    ASSERT_TRUE(store.Open().ok());
    ASSERT_TRUE(store.MakeJobDir("j1").ok());
    store.StartWriter();
    store.SaveCheckpoint("j1", Checkpoint(1, 1.0f), -1);
    store.SaveCheckpoint("j1", Checkpoint(2, 2.0f), 1);
    ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  }
  std::string Path(const std::string& name) {
    return data_ + "/jobs/j1/" + name;
  }
  void Truncate(const std::string& name) {
    auto content = ReadFile(Path(name));
    ASSERT_TRUE(content.ok());
    ASSERT_TRUE(
        WriteFileAtomic(Path(name), content->substr(0, content->size() - 3))
            .ok());
  }
  void FlipAByte(const std::string& name) {
    auto content = ReadFile(Path(name));
    ASSERT_TRUE(content.ok());
    (*content)[content->size() - 1] ^= 0x40;  // in the payload
    ASSERT_TRUE(WriteFileAtomic(Path(name), *content).ok());
  }
  // Loads j1 from a new store: the version it resumed from, -1 if none.
  int64_t Load(std::vector<std::string>* damaged, absl::Status* status) {
    JobStore store(data_);
    JobCheckpoint cp;
    *status = store.LoadCheckpoint("j1", &cp, damaged);
    return status->ok() ? cp.model_version() : -1;
  }
};

TEST_F(DamagedCheckpointTest, ATruncatedCheckpointFallsBackToThePrevious) {
  Truncate("checkpoint.pb");
  std::vector<std::string> damaged;
  absl::Status s;
  EXPECT_EQ(Load(&damaged, &s), 1) << s;
  ASSERT_EQ(damaged.size(), 1u);
  EXPECT_THAT(damaged[0], HasSubstr(Path("checkpoint.pb")));
  EXPECT_THAT(damaged[0], HasSubstr("truncated"));
  // Set aside: the next save does not make it the previous checkpoint.
  EXPECT_FALSE(Exists("jobs/j1/checkpoint.pb"));
  EXPECT_TRUE(Exists("jobs/j1/checkpoint.pb.damaged"));
}

TEST_F(DamagedCheckpointTest, ACorruptedLearnerFileFallsBackToThePrevious) {
  FlipAByte("learner-2.pb");
  std::vector<std::string> damaged;
  absl::Status s;
  EXPECT_EQ(Load(&damaged, &s), 1) << s;
  ASSERT_EQ(damaged.size(), 1u);
  EXPECT_THAT(damaged[0], HasSubstr(Path("learner-2.pb")));
  EXPECT_THAT(damaged[0], HasSubstr("does not match its digest"));
}

TEST_F(DamagedCheckpointTest, WithNoGoodCheckpointTheErrorNamesEveryFile) {
  FlipAByte("checkpoint.pb");
  Truncate("checkpoint.prev.pb");
  std::vector<std::string> damaged;
  absl::Status s;
  EXPECT_EQ(Load(&damaged, &s), -1);
  EXPECT_TRUE(absl::IsDataLoss(s)) << s;
  EXPECT_THAT(std::string(s.message()), HasSubstr(Path("checkpoint.pb")));
  EXPECT_THAT(std::string(s.message()), HasSubstr(Path("checkpoint.prev.pb")));
}

TEST_F(JobStoreTest, SealedFilesAreCheckedAndBareOnesStillRead) {
  v1::JobMeta meta;
  meta.set_job_id("j1");
  meta.set_error(std::string(200, 'e'));
  const std::string sealed = SealMessage(meta);
  v1::JobMeta back;
  ASSERT_TRUE(UnsealMessage("m", sealed, &back).ok());
  EXPECT_EQ(back.error(), meta.error());
  // Every truncation is caught (a bare JobMeta cut short may still parse).
  for (size_t n = 0; n < sealed.size(); n += 7) {
    absl::Status s = UnsealMessage("m.pb", sealed.substr(0, n), &back);
    EXPECT_FALSE(s.ok()) << "cut at " << n;
    EXPECT_THAT(std::string(s.message()), HasSubstr("'m.pb' is damaged"));
  }
  std::string flipped = sealed;
  flipped[sealed.size() / 2] ^= 1;
  EXPECT_FALSE(UnsealMessage("m.pb", flipped, &back).ok());
  // Written before the envelope: read as it is.
  ASSERT_TRUE(UnsealMessage("m.pb", meta.SerializeAsString(), &back).ok());
  EXPECT_EQ(back.job_id(), "j1");
}

// SealMessage writes the payload in place; its bytes are those of the
// SealedFile message (what every file on disk holds), for an empty payload,
// a small one and one whose length takes a four-byte varint.
TEST_F(JobStoreTest, SealedBytesAreTheSealedFileMessage) {
  LearnerState big;
  big.mutable_online()->Resize(700000, 0.25f);  // 2.8 MB of floats
  v1::JobMeta small;
  small.set_job_id("j7");
  for (const google::protobuf::Message* m :
       std::initializer_list<const google::protobuf::Message*>{
           &v1::JobMeta::default_instance(), &small, &big}) {
    v1::SealedFile want;
    want.set_magic(0x53434f4553454131ULL);
    want.set_payload(m->SerializeAsString());
    want.set_length(want.payload().size());
    want.set_sha256(Sha256Hex(want.payload()));
    EXPECT_EQ(SealMessage(*m), want.SerializeAsString())
        << m->GetTypeName() << " of " << m->ByteSizeLong() << " bytes";
  }
}

// A 1 MiB tmpfs: a 1.5 MB learner file of j1 cannot be written. j1 stalls
// (file and error named), its checkpoint does not overtake the learner file
// it names, and what was down stays as it was; j2's small writes go on; the
// write is tried again exactly when the store's clock reaches its retry time,
// and once the filesystem grows the retry goes through and the stall clears.
TEST_F(JobStoreTest, AFullDiskStallsTheJobUntilThereIsRoom) {
  SmallFs fs(1 << 20);
  if (!fs.ok()) GTEST_SKIP() << fs.why();
  const std::string data = fs.path() + "/data";
  FakeClock clock;
  JobStore store(data, RetryPolicy::Every(absl::Seconds(1)), &clock);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  ASSERT_TRUE(store.MakeJobDir("j2").ok());
  store.StartWriter();
  store.SaveCheckpoint("j1", Checkpoint(1, 1.0f), -1);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  const std::string dir = data + "/jobs/j1";
  const std::string cp1 = *ReadFile(dir + "/checkpoint.pb");

  JobCheckpoint big = Checkpoint(2, 2.0f);
  big.mutable_learner()->mutable_online()->Resize(400000, 0.5f);  // 1.6 MB
  store.SaveCheckpoint("j1", big, 1);
  const int64_t j1_ticket = store.WriteTicket();
  v1::JobMeta meta;
  meta.set_job_id("j2");
  store.SaveMeta("j2", meta);
  absl::Status s = store.WaitForWrites(j1_ticket);
  EXPECT_TRUE(absl::IsDataLoss(s)) << s;
  EXPECT_THAT(std::string(s.message()), HasSubstr("learner-2.pb"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("No space left on device"));
  auto stalls = store.Stalls();
  ASSERT_EQ(stalls.count("j1"), 1u);
  EXPECT_EQ(stalls["j1"].file, dir + "/learner-2.pb");
  EXPECT_THAT(stalls["j1"].error, HasSubstr("No space left on device"));
  EXPECT_EQ(stalls["j1"].since, clock.Now());
  EXPECT_EQ(stalls["j1"].attempts, 1);
  EXPECT_EQ(stalls.count("j2"), 0u);
  // j2 is not held up by j1: its meta is written while j1 waits for its
  // retry, with the clock standing still. (The file is a real write, so the
  // test waits for it to appear, bounded; then the writer waits on the clock
  // for j1's retry, having nothing else to write.)
  const std::string j2_meta = data + "/jobs/j2/meta.pb";
  for (int i = 0; i < 1000 && ::access(j2_meta.c_str(), F_OK) != 0; ++i) {
    absl::SleepFor(absl::Milliseconds(10));
  }
  EXPECT_EQ(::access(j2_meta.c_str(), F_OK), 0);
  ASSERT_TRUE(clock.AwaitWaiters(1));
  EXPECT_EQ(store.Stalls()["j1"].attempts, 1);
  // Nothing durable was touched, nothing partial left.
  EXPECT_EQ(*ReadFile(dir + "/checkpoint.pb"), cp1);
  EXPECT_THAT(ListDir(dir), ElementsAre("checkpoint.pb", "learner-1.pb"));
  // Not tried again before its second, then once a second.
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(999)));
  EXPECT_EQ(store.Stalls()["j1"].attempts, 1);
  ASSERT_TRUE(clock.Advance(absl::Milliseconds(1)));
  EXPECT_EQ(store.Stalls()["j1"].attempts, 2);
  ASSERT_TRUE(clock.Advance(absl::Seconds(1)));
  EXPECT_EQ(store.Stalls()["j1"].attempts, 3);
  ASSERT_TRUE(fs.Resize(8 << 20)) << fs.why();
  ASSERT_TRUE(clock.Advance(absl::Seconds(1)));
  EXPECT_THAT(store.Stalls(), IsEmpty());
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  JobCheckpoint cp;
  std::vector<std::string> damaged;
  ASSERT_TRUE(store.LoadCheckpoint("j1", &cp, &damaged).ok());
  EXPECT_EQ(cp.model_version(), 2);
  EXPECT_EQ(cp.learner().online_size(), 400000);
  EXPECT_THAT(ListDir(dir), ElementsAre("checkpoint.pb", "checkpoint.prev.pb",
                                        "learner-1.pb", "learner-2.pb"));
}

TEST_F(JobStoreTest, ForgetRunKeepsTheMetaAndResultsSkipTemporaryFiles) {
  JobStore store(data_);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  store.StartWriter();
  store.SaveMeta("j1", v1::JobMeta());
  store.SaveCheckpoint("j1", Checkpoint(1, 1.0f), -1);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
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
