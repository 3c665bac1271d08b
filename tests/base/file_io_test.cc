// The one file-IO module (common/base/file_io.h) and the log format
// (common/base/log.h).
#include "common/base/file_io.h"

#include <sys/stat.h>

#include <csignal>
#include <cstdlib>
#include <string>
#include <vector>

#include "absl/strings/match.h"
#include "common/base/log.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/small_fs.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::MatchesRegex;

class FileIoTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(tmp_.ok()) << tmp_.error(); }
  TempDir tmp_{"scoe-file-io-test-", ::testing::TempDir()};
};

TEST_F(FileIoTest, AtomicWriteReplacesAndLeavesNoTemporary) {
  const std::string path = tmp_.path() + "/a.txt";
  ASSERT_TRUE(WriteFileAtomic(path, "first").ok());
  ASSERT_TRUE(WriteFileAtomic(path, "second, longer").ok());
  auto text = ReadFile(path);
  ASSERT_TRUE(text.ok()) << text.status();
  EXPECT_EQ(*text, "second, longer");
  EXPECT_THAT(ListDir(tmp_.path()), ElementsAre("a.txt"));
}

TEST_F(FileIoTest, ReadOfAMissingFileNamesIt) {
  auto text = ReadFile(tmp_.path() + "/missing.pb");
  ASSERT_FALSE(text.ok());
  EXPECT_TRUE(absl::IsNotFound(text.status()));
  EXPECT_THAT(std::string(text.status().message()), HasSubstr("missing.pb"));
}

TEST_F(FileIoTest, MakeDirsCreatesParentsAndAcceptsAnExistingDirectory) {
  const std::string deep = tmp_.path() + "/x/y/z";
  ASSERT_TRUE(MakeDirs(deep).ok());
  struct stat st;
  ASSERT_EQ(::stat(deep.c_str(), &st), 0);
  EXPECT_TRUE(S_ISDIR(st.st_mode));
  EXPECT_TRUE(MakeDirs(deep).ok());
}

TEST_F(FileIoTest, MakeDirsUnderAFileFailsNamingThePath) {
  const std::string file = tmp_.path() + "/plain";
  ASSERT_TRUE(WriteFileAtomic(file, "x").ok());
  absl::Status s = MakeDirs(file + "/sub");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.message()), HasSubstr("plain/sub"));
}

TEST_F(FileIoTest, ListDirIsSortedAndEmptyForAMissingDirectory) {
  for (const char* n : {"c", "a", "b"}) {
    ASSERT_TRUE(WriteFileAtomic(tmp_.path() + "/" + n, n).ok());
  }
  EXPECT_THAT(ListDir(tmp_.path()), ElementsAre("a", "b", "c"));
  EXPECT_TRUE(ListDir(tmp_.path() + "/nope").empty());
}

// The chaos test's hook (SCOE_TEST_CRASH_AT_WRITE=N): the Nth write of the
// process dies half way, by SIGKILL, leaving the old file and a torn
// temporary. The hook reads the variable at every write and
// counts only the writes made while the variable is set: the forked child's
// first two.
TEST_F(FileIoTest, CrashHookKillsTheProcessInTheMiddleOfTheNthWrite) {
  const std::string path = tmp_.path() + "/c.txt";
  ASSERT_TRUE(WriteFileAtomic(path, "old").ok());
  EXPECT_EXIT(
      {
        setenv("SCOE_TEST_CRASH_AT_WRITE", "2", 1);
        if (!WriteFileAtomic(path + ".first", "first").ok()) std::exit(3);
        WriteFileAtomic(path, "new content").IgnoreError();
        std::exit(4);  // not reached
      },
      ::testing::KilledBySignal(SIGKILL), "SCOE_TEST_CRASH_AT_WRITE=2");
  EXPECT_EQ(*ReadFile(path), "old");
  EXPECT_EQ(*ReadFile(path + ".first"), "first");
  EXPECT_EQ(*ReadFile(path + ".tmp"), "new c");
}

// Appends count as writes too, and one killed half way leaves a torn tail
// (what the result log's reader cuts); a retried append first cuts what a
// failed attempt left at its offset.
TEST_F(FileIoTest, CrashHookCoversAppendsAndARetryCutsATornAttempt) {
  const std::string path = tmp_.path() + "/log";
  int64_t offset = -1;
  ASSERT_TRUE(AppendFileDurable(path, &offset, "abc").ok());
  EXPECT_EQ(offset, 0);
  EXPECT_EXIT(
      {
        setenv("SCOE_TEST_CRASH_AT_WRITE", "2", 1);
        int64_t at = -1;
        if (!AppendFileDurable(path, &at, "def").ok()) std::exit(3);
        at = -1;
        AppendFileDurable(path, &at, "123456").IgnoreError();
        std::exit(4);  // not reached
      },
      ::testing::KilledBySignal(SIGKILL), "SCOE_TEST_CRASH_AT_WRITE=2");
  EXPECT_EQ(*ReadFile(path), "abcdef123");
  offset = 6;  // the torn attempt's offset, as a retry passes it back
  ASSERT_TRUE(AppendFileDurable(path, &offset, "123456").ok());
  EXPECT_EQ(*ReadFile(path), "abcdef123456");
}

TEST_F(FileIoTest, LinkOverGivesASecondNameThatOutlivesTheFirst) {
  const std::string a = tmp_.path() + "/a", b = tmp_.path() + "/b";
  ASSERT_TRUE(WriteFileAtomic(a, "one").ok());
  ASSERT_TRUE(WriteFileAtomic(b, "old").ok());
  ASSERT_TRUE(LinkOver(a, b).ok());
  ASSERT_TRUE(WriteFileAtomic(a, "two").ok());  // a new inode under `a`
  EXPECT_EQ(*ReadFile(b), "one");
  EXPECT_EQ(*ReadFile(a), "two");
  EXPECT_THAT(ListDir(tmp_.path()), ElementsAre("a", "b"));
  absl::Status s = LinkOver(tmp_.path() + "/missing", b);
  EXPECT_THAT(std::string(s.message()), HasSubstr("missing"));
  EXPECT_EQ(*ReadFile(b), "one");
}

TEST_F(FileIoTest, SyncDirNamesAMissingDirectory) {
  EXPECT_TRUE(SyncDir(tmp_.path()).ok());
  absl::Status s = SyncDir(tmp_.path() + "/nope");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(std::string(s.message()), HasSubstr("nope"));
}

// A real full filesystem (a 64 KiB tmpfs): the failed write names the file
// and the OS error, leaves the old file as it was and no temporary behind.
TEST(FileIoFullDiskTest, AFailedWriteLeavesTheOldFileAndNoTemporary) {
  SmallFs fs(64 << 10);
  if (!fs.ok()) GTEST_SKIP() << fs.why();
  const std::string path = fs.path() + "/state.pb";
  ASSERT_TRUE(WriteFileAtomic(path, "the durable version").ok());
  const std::string big(1 << 20, 'x');
  absl::Status s = WriteFileAtomic(path, big);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(absl::IsDataLoss(s)) << s;
  EXPECT_THAT(std::string(s.message()), HasSubstr("'" + path + "'"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("No space left on device"));
  EXPECT_EQ(*ReadFile(path), "the durable version");
  EXPECT_THAT(ListDir(fs.path()), ElementsAre("state.pb"));
  // Once there is room the same write goes through.
  ASSERT_TRUE(fs.Resize(4 << 20)) << fs.why();
  ASSERT_TRUE(WriteFileAtomic(path, big).ok());
  EXPECT_EQ(ReadFile(path)->size(), big.size());
}

TEST(LogTest, OneLineWithAUtcTimestampAndTheSpeaker) {
  ::testing::internal::CaptureStderr();
  Log("scoe-worker ev1", "registered as %s (%d)", "evaluator", 3);
  const std::string out = ::testing::internal::GetCapturedStderr();
  EXPECT_THAT(out, MatchesRegex("[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:"
                                "[0-9]{2}\\.[0-9]{3}Z scoe-worker ev1: "
                                "registered as evaluator \\(3\\)\n"));
}

}  // namespace
}  // namespace scoe
