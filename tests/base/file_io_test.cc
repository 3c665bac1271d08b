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
