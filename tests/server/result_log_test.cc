// A job's result log (server/result_log.h) and the store's appends to it
// (JobStore::AppendResult): records read back as written, a torn tail cut
// at the last good record, a corrupt record in the middle an error naming
// the file and the offset, group commit (many records, one fdatasync per
// batch) and the segments after a checkpoint.
#include "server/result_log.h"

#include <unistd.h>

#include <atomic>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "common/base/file_io.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "server/job_store.h"
#include "tests/testing/fake_clock.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

UnitResult Result(int64_t unit, int scenarios) {
  UnitResult r;
  r.set_job_id("j1");
  r.set_unit_id(unit);
  for (int i = 0; i < scenarios; ++i) {
    EpisodeSummary* e = r.mutable_eval()->add_outcomes();
    e->set_score(static_cast<double>(unit * 100 + i));
    e->set_steps(i + 1);
  }
  return r;
}

class JobStoreResultLog : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(tmp_.ok()) << tmp_.error();
    dir_ = tmp_.path();
  }
  // Records first..last (unit ids 10 * seq) framed back to back.
  std::string Records(int64_t first, int64_t last) {
    std::string out;
    for (int64_t seq = first; seq <= last; ++seq) {
      out += FrameResultRecord(seq, Result(10 * seq, 3).SerializeAsString());
    }
    return out;
  }
  std::string Segment(int64_t first) {
    return dir_ + "/" + ResultLogName(first);
  }
  std::vector<int64_t> Seqs(const std::vector<LoggedResult>& log) {
    std::vector<int64_t> out;
    for (const LoggedResult& r : log) out.push_back(r.seq);
    return out;
  }

  TempDir tmp_{"scoe-result-log-test-", ::testing::TempDir()};
  std::string dir_;
};

TEST_F(JobStoreResultLog, RecordsRoundTrip) {
  EXPECT_EQ(ResultLogName(42), "results-00000000000000000042.log");
  EXPECT_EQ(ResultLogFirstSeq(ResultLogName(42)), 42);
  EXPECT_EQ(ResultLogFirstSeq("results-42.log"), -1);
  ASSERT_TRUE(WriteFileAtomic(Segment(1), Records(1, 3)).ok());
  ASSERT_TRUE(WriteFileAtomic(Segment(4), Records(4, 5)).ok());
  auto log = ReadResultLog(dir_);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(Seqs(*log), ElementsAre(1, 2, 3, 4, 5));
  for (const LoggedResult& r : *log) {
    EXPECT_EQ(r.result.SerializeAsString(),
              Result(10 * r.seq, 3).SerializeAsString());
  }
  EXPECT_EQ((*log)[1].file, Segment(1));
  EXPECT_EQ((*log)[1].offset, static_cast<int64_t>(Records(1, 1).size()));
  EXPECT_EQ((*log)[3].file, Segment(4));
  EXPECT_EQ((*log)[3].offset, 0);
  // The record is a ResultLogRecord after its 12-byte frame.
  v1::ResultLogRecord rec;
  ASSERT_TRUE(rec.ParseFromString(Records(7, 7).substr(12)));
  EXPECT_EQ(rec.seq(), 7);
  EXPECT_EQ(rec.result().unit_id(), 70);
}

TEST_F(JobStoreResultLog, ATornTailIsCutAtTheLastGoodRecord) {
  const std::string good = Records(1, 3);
  const std::string next = Records(4, 4);
  for (size_t keep : {size_t{1}, size_t{11}, size_t{12}, next.size() - 1}) {
    SCOPED_TRACE(absl::StrCat(keep, " bytes of the 4th record"));
    ASSERT_TRUE(WriteFileAtomic(Segment(1), good + next.substr(0, keep)).ok());
    auto log = ReadResultLog(dir_);
    ASSERT_TRUE(log.ok()) << log.status();
    EXPECT_THAT(Seqs(*log), ElementsAre(1, 2, 3));
    EXPECT_EQ(*ReadFile(Segment(1)), good);  // cut
  }
  // What a crash can leave on some file systems: the size grown, zeros.
  ASSERT_TRUE(
      WriteFileAtomic(Segment(1), good + std::string(next.size(), '\0')).ok());
  auto log = ReadResultLog(dir_);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(Seqs(*log), ElementsAre(1, 2, 3));
  // The last record whole but wrong (its checksum fails): torn too.
  std::string bad_last = good + next;
  bad_last.back() ^= 1;
  ASSERT_TRUE(WriteFileAtomic(Segment(1), bad_last).ok());
  log = ReadResultLog(dir_);
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(Seqs(*log), ElementsAre(1, 2, 3));
  EXPECT_EQ(*ReadFile(Segment(1)), good);
}

TEST_F(JobStoreResultLog, ACorruptRecordInTheMiddleFailsNamingFileAndOffset) {
  std::string data = Records(1, 3);
  const size_t second = Records(1, 1).size();
  data[second + 20] ^= 0x40;  // in record 2's bytes: its checksum fails
  ASSERT_TRUE(WriteFileAtomic(Segment(1), data).ok());
  auto log = ReadResultLog(dir_);
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(
      std::string(log.status().message()),
      HasSubstr(absl::StrCat("'", Segment(1), "' is damaged at byte ", second,
                             ": a record whose checksum does "
                             "not match")));
  EXPECT_EQ(*ReadFile(Segment(1)), data);  // left for a person to look at
  // A gap between segments: records are missing.
  ASSERT_TRUE(WriteFileAtomic(Segment(1), Records(1, 2)).ok());
  ASSERT_TRUE(WriteFileAtomic(Segment(4), Records(4, 4)).ok());
  log = ReadResultLog(dir_);
  ASSERT_FALSE(log.ok());
  EXPECT_THAT(std::string(log.status().message()),
              HasSubstr(absl::StrCat("'", Segment(4),
                                     "' at byte 0: record 4 follows 2")));
}

// The store's side: records appended while the writer is busy (here: not
// started yet) share one fdatasync, each is answered once it is down, and a
// checkpoint starts a new segment and removes the old ones once it is down.
TEST_F(JobStoreResultLog, GroupCommitWritesManyResultsWithFewerSyncs) {
  const std::string data = dir_ + "/data";
  JobStore store(data);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(store.MakeJobDir("j1").ok());
  absl::Mutex mu;
  std::vector<int64_t> answered;
  int failed = 0;
  auto append = [&](int64_t seq) {
    store.AppendResult("j1", seq, Result(10 * seq, 2).SerializeAsString(), 0,
                       [&, seq](absl::Status s) {
                         absl::MutexLock lock(&mu);
                         if (s.ok()) {
                           answered.push_back(seq);
                         } else {
                           ++failed;
                         }
                       });
  };
  for (int64_t seq = 1; seq <= 200; ++seq) append(seq);
  {
    absl::MutexLock lock(&mu);
    EXPECT_TRUE(answered.empty()) << "answered before it was written";
  }
  store.StartWriter();
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_EQ(store.LogAppends(), 1);
  EXPECT_EQ(store.LogRecords(), 200);
  {
    // The writer answers a batch just after its write is counted done, so
    // the answers may still be on their way when WaitForWrites returns
    // (under load, 4 runs in 60 here saw 0 to 198 of them): wait for them,
    // bounded.
    absl::MutexLock lock(&mu);
    auto all = [&]() {
      mu.AssertHeld();
      return answered.size() + failed >= 200;
    };
    mu.AwaitWithTimeout(absl::Condition(&all), absl::Seconds(60));
    EXPECT_EQ(answered.size(), 200u);
    EXPECT_EQ(failed, 0);
  }
  // Four threads appending as fast as they can while the writer syncs:
  // every record lands, in fewer appends than records.
  std::atomic<int64_t> next{201};
  std::vector<std::thread> threads;
  absl::Mutex order;  // seqs are numbered and queued in one order
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int i = 0; i < 100; ++i) {
        absl::MutexLock lock(&order);
        append(next++);
      }
    });
  }
  for (std::thread& t : threads) t.join();
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  EXPECT_EQ(store.LogRecords(), 600);
  EXPECT_LT(store.LogAppends(), 1 + 400);
  std::printf("[ info ] 400 records in %lld appends\n",
              static_cast<long long>(store.LogAppends() - 1));
  auto log = ReadResultLog(store.JobDir("j1"));
  ASSERT_TRUE(log.ok()) << log.status();
  ASSERT_EQ(log->size(), 600u);
  EXPECT_EQ(log->back().seq, 600);

  // A checkpoint including them: the next records go to a new segment and
  // the old one is removed once the checkpoint is down.
  JobCheckpoint cp;
  cp.set_log_seq(600);
  cp.mutable_learner()->add_online(1);
  store.SaveCheckpoint("j1", cp, -1, nullptr, 601);
  append(601);
  append(602);
  ASSERT_TRUE(store.WaitForWrites(store.WriteTicket()).ok());
  std::vector<std::string> segments = ResultLogSegments(store.JobDir("j1"));
  EXPECT_THAT(segments, ElementsAre(ResultLogName(601)));
  log = ReadResultLog(store.JobDir("j1"));
  ASSERT_TRUE(log.ok()) << log.status();
  EXPECT_THAT(Seqs(*log), ElementsAre(601, 602));
  store.Shutdown();
  store.Join();
  // Nothing writes after shutdown: answered at once, not lost silently.
  absl::Status late;
  store.AppendResult("j1", 603, "", 0, [&](absl::Status s) { late = s; });
  EXPECT_EQ(late.code(), absl::StatusCode::kUnavailable);
}

// A record queued behind a job's failing write (here its meta, into a job
// directory that is a plain file) is answered at once with that write's
// error rather than after the retry, and so is one appended while the job
// is stalled; nothing is written past the failure.
TEST_F(JobStoreResultLog, ARecordBehindAFailingWriteIsAnsweredAtOnce) {
  FakeClock clock;  // never moved: no retry falls due
  JobStore store(dir_ + "/data", RetryPolicy::Every(absl::Hours(1)), &clock);
  ASSERT_TRUE(store.Open().ok());
  ASSERT_TRUE(WriteFileAtomic(store.JobDir("j1"), "not a directory").ok());
  v1::JobMeta meta;
  meta.set_job_id("j1");
  store.SaveMeta("j1", meta);
  absl::Notification first, second;
  absl::Status s1, s2;
  store.AppendResult("j1", 1, Result(10, 1).SerializeAsString(), 0,
                     [&](absl::Status s) {
                       s1 = s;
                       first.Notify();
                     });
  store.StartWriter();
  ASSERT_TRUE(first.WaitForNotificationWithTimeout(absl::Seconds(60)));
  EXPECT_EQ(s1.code(), absl::StatusCode::kDataLoss);
  EXPECT_THAT(std::string(s1.message()),
              HasSubstr("the result is accepted but not durable: "));
  EXPECT_THAT(std::string(s1.message()), HasSubstr("Not a directory"));
  store.AppendResult("j1", 2, Result(20, 1).SerializeAsString(), 0,
                     [&](absl::Status s) {
                       s2 = s;
                       second.Notify();
                     });
  ASSERT_TRUE(second.WaitForNotificationWithTimeout(absl::Seconds(60)));
  EXPECT_THAT(std::string(s2.message()), HasSubstr("Not a directory"));
  EXPECT_EQ(store.LogAppends(), 0);
}

}  // namespace
}  // namespace scoe
