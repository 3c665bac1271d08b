// The tokens file and the secret files (rpc/tokens.h): roles, comments and
// blank lines; bad files refused naming the line; a secret file readable by
// its owner only; where a client's token comes from.
#include "rpc/tokens.h"

#include <stdlib.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <ios>
#include <string>

#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/testing/temp_dir.h"

namespace scoe {
namespace {

using rpc::TokenRole;
using rpc::TokenTable;
using ::testing::HasSubstr;

TEST(TokenTable, ParsesRolesCommentsAndBlankLines) {
  auto t = TokenTable::Parse(
      "# the fleet's tokens\n\nadmin a1\n  worker\tw1  \nviewer v1\n", "f");
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_EQ(t->size(), 3u);
  EXPECT_EQ(t->Find("a1"), TokenRole::kAdmin);
  EXPECT_EQ(t->Find("w1"), TokenRole::kWorker);
  EXPECT_EQ(t->Find("v1"), TokenRole::kViewer);
  EXPECT_EQ(t->Find("v"), std::nullopt);
  EXPECT_EQ(t->Find("v1 "), std::nullopt);
  EXPECT_EQ(t->Find(""), std::nullopt);
  EXPECT_FALSE(t->open());
  EXPECT_TRUE(TokenTable().open());
}

TEST(TokenTable, RefusesBadFilesNamingTheLine) {
  struct Case {
    std::string text, error;
  } cases[] = {
      {"admin a\nroot r\n",
       "f:2: unknown role 'root' (allowed roles: admin, "
       "worker, viewer)"},
      {"admin\n",
       "f:1: expected `ROLE TOKEN` (two fields; ROLE one of admin, "
       "worker, viewer), got 1 field"},
      {"admin a b\n", "f:1: expected `ROLE TOKEN`"},
      {"admin a\nviewer a\n", "f:2: the token of line 1 again"},
      {"worker w\n\nworker w\n", "f:3: the token of line 1 again"},
      {"", "f has no token"},
      {"# only a comment\n\n", "f has no token"},
      {"viewer caf\xc3\xa9\n", "f:1: the token has byte 0xc3 at position 4"},
  };
  for (const Case& c : cases) {
    auto t = TokenTable::Parse(c.text, "f");
    ASSERT_FALSE(t.ok()) << c.text;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(t.status().message()), HasSubstr(c.error))
        << c.text;
  }
}

TEST(SecretFile, OnlyTheOwnerMayReadIt) {
  TempDir tmp("scoe-secret-test-");
  ASSERT_TRUE(tmp.ok()) << tmp.error();
  const std::string path = tmp.path() + "/token";
  std::ofstream(path) << "  s3cret\n";
  for (mode_t ok : {0600, 0400}) {
    chmod(path.c_str(), ok);
    auto t = rpc::LoadClientToken("", path);
    ASSERT_TRUE(t.ok()) << t.status();
    EXPECT_EQ(*t, "s3cret");
  }
  for (mode_t bad : {0644, 0640, 0604, 0660, 0606}) {
    chmod(path.c_str(), bad);
    auto t = rpc::ReadSecretFile(path);
    ASSERT_FALSE(t.ok()) << std::oct << bad;
    EXPECT_EQ(t.status().code(), absl::StatusCode::kPermissionDenied);
    char mode[8];
    std::snprintf(mode, sizeof(mode), "%04o", static_cast<unsigned>(bad));
    EXPECT_THAT(std::string(t.status().message()),
                HasSubstr(std::string("has mode ") + mode));
    EXPECT_THAT(std::string(t.status().message()), HasSubstr("0600 or 0400"));
    EXPECT_FALSE(TokenTable::Load(path).ok());
  }
  EXPECT_FALSE(rpc::ReadSecretFile(tmp.path()).ok());  // a directory
  auto missing = rpc::ReadSecretFile(tmp.path() + "/nope");
  EXPECT_THAT(std::string(missing.status().message()),
              HasSubstr(tmp.path() + "/nope"));
  chmod(path.c_str(), 0600);
  std::ofstream(path, std::ios::trunc) << "\n";
  auto empty = rpc::LoadClientToken("", path);
  EXPECT_THAT(std::string(empty.status().message()), HasSubstr("empty"));
}

TEST(SecretFile, ClientTokenComesFromTheFileThenTheEnvironment) {
  setenv("SCOE_TOKEN", "from-env", 1);
  EXPECT_EQ(*rpc::LoadClientToken("", ""), "from-env");
  EXPECT_EQ(*rpc::LoadClientToken("set-by-code", ""), "set-by-code");
  unsetenv("SCOE_TOKEN");
  EXPECT_EQ(*rpc::LoadClientToken("", ""), "");
  EXPECT_FALSE(rpc::LoadClientToken("two words", "").ok());
}

}  // namespace
}  // namespace scoe
