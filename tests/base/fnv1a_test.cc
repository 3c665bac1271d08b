// Fnv1a64 against the reference vectors, and the values built on it pinned.
#include "common/base/fnv1a.h"

#include <cstdint>
#include <string>

#include "common/base/rng.h"
#include "gtest/gtest.h"
#include "tests/testing/golden_hash.h"

namespace scoe {
namespace {

TEST(Fnv1a64Test, MatchesTheReferenceVectors) {
  // From the FNV reference (isthe.com/chongo/tech/comp/fnv).
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
  // Bytes above 0x7f are taken unsigned.
  EXPECT_NE(Fnv1a64(std::string(1, '\xff')), Fnv1a64(std::string(1, '\x7f')));
}

TEST(Fnv1a64Test, StreamingIsTheDigestOfTheConcatenation) {
  Fnv1a64Hasher hash;
  hash.Update("foo").Update(std::string("ba")).Update("r", 1);
  EXPECT_EQ(hash.digest(), Fnv1a64("foobar"));
}

TEST(Fnv1a64Test, LittleEndianFeedsTheLowBytesLeastSignificantFirst) {
  Fnv1a64Hasher hash;
  hash.UpdateLittleEndian(0x0102030405060708ULL, 8).UpdateLittleEndian(7, 4);
  EXPECT_EQ(hash.digest(),
            Fnv1a64(std::string("\x08\x07\x06\x05\x04\x03\x02\x01"
                                "\x07\x00\x00\x00",
                                12)));
  EXPECT_EQ(hash.digest(), 0x386da9b13b9b17f2ULL);
}

// Rng::Derive names its streams with Fnv1a64: these draws are what every
// recorded run was made with.
TEST(Fnv1a64Test, RngStreamNamesAreUnchanged) {
  EXPECT_EQ(Rng::Derive(7, "fnv-pin").Next(), 0xfc057dff569e6457ULL);
  EXPECT_EQ(Rng::Derive(7, "fnv-pin", 3).Next(), 0x367a67bfa67b6d1dULL);
}

// The golden tests' hash keeps the basis its values were pinned with.
TEST(Fnv1a64Test, GoldenHashKeepsItsBasis) {
  EXPECT_EQ(GoldenHash(""), 1469598103934665603ULL);
  EXPECT_EQ(GoldenHash("a"), (1469598103934665603ULL ^ 'a') * 0x100000001b3ULL);
  EXPECT_NE(GoldenHash("a"), Fnv1a64("a"));
}

}  // namespace
}  // namespace scoe
