// Scenario ids over the whole space of the default layout, both ways (id ->
// mask -> id and mask -> id -> mask), against EnumerateMasks and against an
// independent brute force over every set of four distinct cells in increasing
// order; invalid masks and out-of-range ids refused with messages that name
// them; a hand-checked small layout.
#include "common/domain/scenario_index.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "tests/testing/small_layout.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

const ScenarioIndex& DefaultIndex() {
  static const ScenarioIndex* const index = [] {
    auto i = ScenarioIndex::Build(DefaultLayout());
    EXPECT_TRUE(i.ok()) << i.status();
    return new ScenarioIndex(std::move(*i));
  }();
  return *index;
}

uint64_t MaskOfText(const FactoryLayout& l, const std::string& text) {
  auto s = ParseScenario(l, text);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? s->Mask() : 0;
}

TEST(ScenarioIndexTest, EveryIdOfTheDefaultSpaceBothWays) {
  const ScenarioIndex& index = DefaultIndex();
  const std::vector<uint64_t> all =
      ScenarioSpace(DefaultLayout()).EnumerateMasks();
  ASSERT_EQ(index.count(), 229765);
  EXPECT_EQ(index.masks(), all);
  for (int64_t id = 0; id < index.count(); ++id) {
    auto mask = index.MaskOf(id);
    ASSERT_TRUE(mask.ok()) << id;
    ASSERT_EQ(*mask, all[id]) << id;
    auto back = index.IdOf(*mask);
    ASSERT_TRUE(back.ok()) << id << ": " << back.status();
    ASSERT_EQ(*back, id);
    // The genome form gives the same id, in any cell order.
    Scenario s = ScenarioFromMask(*mask);
    std::reverse(s.cells.begin(), s.cells.begin() + s.size);
    ASSERT_EQ(*index.IdOf(s), id);
  }
}

// The definition, independently of EnumerateMasks: walk every set of four
// distinct cells of the 8x7 grid in increasing lexicographic order; the valid
// ones get ids 0, 1, 2, ... in that order, and every other set has none.
TEST(ScenarioIndexTest, IdsAreTheRanksOfValidSetsInLexicographicOrder) {
  const FactoryLayout& l = DefaultLayout();
  const ScenarioIndex& index = DefaultIndex();
  ScenarioSpace space(l);
  int64_t next = 0, refused = 0;
  Scenario s;
  s.size = 4;
  for (int a = 0; a < l.num_cells; ++a)
    for (int b = a + 1; b < l.num_cells; ++b)
      for (int c = b + 1; c < l.num_cells; ++c)
        for (int d = c + 1; d < l.num_cells; ++d) {
          s.cells = {static_cast<uint8_t>(a), static_cast<uint8_t>(b),
                     static_cast<uint8_t>(c), static_cast<uint8_t>(d)};
          auto id = index.IdOf(s.Mask());
          if (space.IsValid(s)) {
            ASSERT_TRUE(id.ok()) << id.status();
            ASSERT_EQ(*id, next++);
          } else {
            ASSERT_FALSE(id.ok()) << FormatScenario(l, s);
            ASSERT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
            ++refused;
          }
        }
  EXPECT_EQ(next, 229765);
  // C(56, 4) sets of distinct cells, of which 229,765 are valid.
  EXPECT_EQ(refused, 367290 - 229765);
}

// Why IdOf uses a hash map: the enumeration order is not the order of mask
// values (it compares the lowest cells first).
TEST(ScenarioIndexTest, EnumerationOrderIsNotMaskValueOrder) {
  const std::vector<uint64_t>& m = DefaultIndex().masks();
  EXPECT_FALSE(std::is_sorted(m.begin(), m.end()));
}

TEST(ScenarioIndexTest, InvalidScenariosHaveNoId) {
  const FactoryLayout& l = DefaultLayout();
  const ScenarioIndex& index = DefaultIndex();
  struct Bad {
    uint64_t mask;
    const char* message;
  };
  for (const Bad& b : std::vector<Bad>{
           // The start (1, 1) is cell 8.
           {MaskOfText(l, "0,0;1,1;4,4;5,5"), "obstacle on the agent's start"},
           // (5, 5) is cell 45.
           {MaskOfText(l, "0,0;2,2;4,4;5,5") & ~(uint64_t{1} << 45),
            "3 obstacles given, the layout needs 4"},
           {0, "0 obstacles given"},
           {uint64_t{1} << 60 | 7, "some off the grid"},
           {0x1FF, "9 cells set, too many"},
           {MaskOfText(l, "0,0;2,2;4,4;5,5") | 2, "5 obstacles given"},
       }) {
    auto id = index.IdOf(b.mask);
    ASSERT_FALSE(id.ok()) << b.mask;
    EXPECT_EQ(id.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(id.status().message(), HasSubstr(b.message));
    EXPECT_THAT(id.status().message(), HasSubstr("not a valid scenario"));
  }
  // The message names the scenario.
  auto id = index.IdOf(MaskOfText(l, "5,5;0,0;1,1;4,4"));
  EXPECT_THAT(id.status().message(), HasSubstr("\"0,0;1,1;4,4;5,5\""));
  // Duplicate cells in a genome.
  auto dup = ParseScenario(l, "0,0;0,0;4,4;5,5");
  ASSERT_TRUE(dup.ok());
  EXPECT_THAT(index.IdOf(*dup).status().message(),
              HasSubstr("two obstacles on one cell"));
}

TEST(ScenarioIndexTest, OutOfRangeIdsAreRefused) {
  const ScenarioIndex& index = DefaultIndex();
  EXPECT_TRUE(index.MaskOf(0).ok());
  EXPECT_TRUE(index.MaskOf(229764).ok());
  for (int64_t id : {int64_t{-1}, int64_t{229765}, int64_t{1} << 40,
                     std::numeric_limits<int64_t>::min()}) {
    auto m = index.MaskOf(id);
    ASSERT_FALSE(m.ok()) << id;
    EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(m.status().message(), HasSubstr(absl::StrCat("id ", id)));
    EXPECT_THAT(m.status().message(), HasSubstr("0..229764"));
  }
}

// kSmallLayout, 3x5:        row 0:  A  .  .  B  .     cells  0  1  2  3  4
// start S at (1, 1),        row 1:  .  S  .  .  .            5  6  7  8  9
// two obstacles.            row 2:  .  .  .  .  B           10 11 12 13 14
// Candidates: 1 2 4 5 7 8 9 10 11 12 13 (11 cells, C(11, 2) = 55 pairs).
TEST(ScenarioIndexTest, SmallLayoutByHand) {
  auto parsed = ParseLayout(kSmallLayout, "small");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  const FactoryLayout l = *parsed;
  auto index = ScenarioIndex::Build(l);
  ASSERT_TRUE(index.ok()) << index.status();
  ASSERT_EQ(index->count(), 48);
  // The pairs with cell 1 come first: (1,2) (1,4) [(1,5) invalid] (1,7) ...
  EXPECT_EQ(*index->IdOf(MaskOfText(l, "0,1;0,2")), 0);
  EXPECT_EQ(*index->IdOf(MaskOfText(l, "0,1;0,4")), 1);
  EXPECT_FALSE(index->IdOf(MaskOfText(l, "0,1;1,0")).ok());  // cells 1, 5
  EXPECT_EQ(*index->IdOf(MaskOfText(l, "0,1;1,2")), 2);      // cells 1, 7
  EXPECT_EQ(*index->IdOf(MaskOfText(l, "0,2;0,4")), 9);      // cells 2, 4
  EXPECT_EQ(*index->MaskOf(0), MaskOfText(l, "0,1;0,2"));
  // The last pair, (12, 13), is valid: the lower B is served from 9.
  EXPECT_EQ(*index->IdOf(MaskOfText(l, "2,2;2,3")), 47);
  EXPECT_EQ(*index->MaskOf(47), MaskOfText(l, "2,2;2,3"));
  EXPECT_FALSE(index->IdOf(MaskOfText(l, "1,4;2,3")).ok());  // cells 9, 13
  EXPECT_THAT(index->MaskOf(48).status().message(), HasSubstr("0..47"));
  // The seven invalid pairs, found by hand (55 - 48): A blocked, the lower
  // B blocked, or the start walled off from both of the lower B's neighbours
  // 9 and 13 (the paths to them run through 7-8 and 11-12).
  const std::vector<std::string> invalid = {
      "0,1;1,0",  // 1, 5
      "1,4;2,3",  // 9, 13
      "1,2;2,1",  // 7, 11
      "1,2;2,2",  // 7, 12
      "1,3;2,2",  // 8, 12
      "1,3;2,3",  // 8, 13 (9 is only reached through 8 or 13)
      "1,2;2,3",  // 7, 13 (8 is only reached through 7 or 13)
  };
  for (const std::string& text : invalid) {
    auto id = index->IdOf(MaskOfText(l, text));
    EXPECT_FALSE(id.ok()) << text;
    EXPECT_THAT(id.status().message(), HasSubstr("task cannot be finished"))
        << text;
  }
  int64_t ids = 0;
  for (int a = 0; a < l.num_cells; ++a) {
    for (int b = a + 1; b < l.num_cells; ++b) {
      const uint64_t m = uint64_t{1} << a | uint64_t{1} << b;
      ids += index->IdOf(m).ok();
    }
  }
  EXPECT_EQ(ids, 48);
}

TEST(ScenarioIndexTest, RefusesASpaceTooLargeToNumber) {
  // 8x8, eight obstacles: C(57, 8), over 10^9 obstacle sets.
  std::string text =
      "rows: 8 cols: 8 start { x: 1 y: 1 } num_obstacles: 8\n"
      "workstations { type: 'A' cell { x: 0 y: 0 } }\n"
      "workstations { type: 'B' cell { x: 7 y: 7 } }\n"
      "items { start_workstation: 0 sequence: 'B' }\n";
  auto l = ParseLayout(text, "big");
  ASSERT_TRUE(l.ok()) << l.status();
  auto index = ScenarioIndex::Build(*l);
  ASSERT_FALSE(index.ok());
  EXPECT_THAT(index.status().message(), HasSubstr("obstacle sets"));
  EXPECT_THAT(index.status().message(), HasSubstr("at most 20000000"));
}

TEST(ScenarioIndexTest, ObstacleSetCount) {
  EXPECT_EQ(ObstacleSetCount(50, 4), 230300u);
  EXPECT_EQ(ObstacleSetCount(11, 2), 55u);
  EXPECT_EQ(ObstacleSetCount(3, 4), 0u);
  EXPECT_EQ(ObstacleSetCount(64, 0), 1u);
  EXPECT_EQ(ObstacleSetCount(200, 100), ~uint64_t{0});
}

}  // namespace
}  // namespace scoe
