// Layout loading and validation: the default layout is the one of SPEC
// section 2, and every malformed layout is rejected with a message that names
// the offending field.
#include "common/domain/layout.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "absl/strings/str_cat.h"

namespace scoe {
namespace {

using ::testing::HasSubstr;

// A valid 3x4 layout; the tests replace one part at a time.
constexpr char kGrid[] = "rows: 3 cols: 4 start { x: 0 y: 0 }\n";
constexpr char kStations[] =
    "workstations { type: \"A\" cell { x: 2 y: 3 } }\n"
    "workstations { type: \"B\" cell { x: 0 y: 3 } }\n";
constexpr char kItems[] = "items { start_workstation: 0 sequence: \"B\" }\n";

std::string Text(absl::string_view grid = kGrid,
                 absl::string_view stations = kStations,
                 absl::string_view items = kItems,
                 absl::string_view extra = "") {
  return absl::StrCat(grid, stations, items, extra);
}

// Parses `text`, expects failure, returns the message.
std::string Error(const std::string& text) {
  auto l = ParseLayout(text, "test.textproto");
  EXPECT_FALSE(l.ok()) << text;
  if (l.ok()) return "";
  EXPECT_TRUE(absl::IsInvalidArgument(l.status())) << l.status();
  EXPECT_THAT(std::string(l.status().message()), HasSubstr("test.textproto"));
  return std::string(l.status().message());
}

TEST(LayoutTest, BaseTextIsValid) {
  auto l = ParseLayout(Text(), "test");
  ASSERT_TRUE(l.ok()) << l.status();
  EXPECT_EQ(l->num_cells, 12);
  EXPECT_EQ(l->num_obstacles, 4);  // defaults when the fields are absent
  EXPECT_EQ(l->max_steps, 150);
  EXPECT_EQ(l->reward_move, -1);
  EXPECT_EQ(l->reward_collision, -100);
  EXPECT_EQ(l->reward_valid, 100);
  EXPECT_EQ(l->reward_invalid, -50);
  EXPECT_EQ(l->total_valid_actions, 2);
}

TEST(LayoutTest, DefaultLayoutIsTheSpecTable) {
  const FactoryLayout& l = DefaultLayout();
  EXPECT_EQ(l.rows, 7);
  EXPECT_EQ(l.cols, 8);
  EXPECT_EQ(l.start, l.CellIndex(1, 1));
  ASSERT_EQ(l.num_workstations, 5);
  const int cells[5][2] = {{0, 5}, {3, 0}, {3, 4}, {6, 2}, {5, 7}};
  const char types[] = "ABCAB";
  for (int w = 0; w < 5; ++w) {
    EXPECT_EQ(l.ws_cell[w], l.CellIndex(cells[w][0], cells[w][1])) << w;
    EXPECT_EQ(l.ws_type[w], types[w] - 'A') << w;
    EXPECT_EQ(l.ws_at[l.ws_cell[w]], w);
  }
  ASSERT_EQ(l.num_items, 5);
  const char* sequences[] = {"C", "AC", "BAC", "B", "CA"};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(l.item_start[i], i);
    const std::string seq = sequences[i];
    ASSERT_EQ(l.item_length[i], static_cast<int>(seq.size())) << i;
    for (size_t k = 0; k < seq.size(); ++k) {
      EXPECT_EQ(l.item_sequence[i][k], seq[k] - 'A') << i << " " << k;
    }
  }
  EXPECT_EQ(l.num_obstacles, 4);
  EXPECT_EQ(l.max_steps, 150);
  EXPECT_EQ(l.reward_move, -1);
  EXPECT_EQ(l.reward_collision, -100);
  EXPECT_EQ(l.reward_valid, 100);
  EXPECT_EQ(l.reward_invalid, -50);
  EXPECT_EQ(l.total_valid_actions, 18);
}

TEST(LayoutTest, ShippedFileEqualsCompiledDefault) {
  auto l =
      LoadLayout(std::string(SCOE_SOURCE_DIR) + "/layouts/default.textproto");
  ASSERT_TRUE(l.ok()) << l.status();
  const FactoryLayout& d = DefaultLayout();
  EXPECT_EQ(l->ws_cell, d.ws_cell);
  EXPECT_EQ(l->ws_type, d.ws_type);
  EXPECT_EQ(l->item_sequence, d.item_sequence);
  EXPECT_EQ(l->item_length, d.item_length);
  EXPECT_EQ(l->start, d.start);
  // An empty path means the compiled-in default.
  auto e = LoadLayout("");
  ASSERT_TRUE(e.ok());
  EXPECT_EQ(e->ws_cell, d.ws_cell);
}

TEST(LayoutTest, NeighbourAndAdjacencyTables) {
  const FactoryLayout& l = DefaultLayout();
  const int corner = l.CellIndex(0, 0);
  EXPECT_EQ(l.neighbour[corner][kNorth], -1);
  EXPECT_EQ(l.neighbour[corner][kWest], -1);
  EXPECT_EQ(l.neighbour[corner][kEast], l.CellIndex(0, 1));
  EXPECT_EQ(l.neighbour[corner][kSouth], l.CellIndex(1, 0));
  const int far = l.CellIndex(6, 7);
  EXPECT_EQ(l.neighbour[far][kSouth], -1);
  EXPECT_EQ(l.neighbour[far][kEast], -1);
  // W0 at (0, 5): neighbours (0, 4), (0, 6), (1, 5).
  EXPECT_EQ(l.ws_adjacent[0], (1ULL << l.CellIndex(0, 4)) |
                                  (1ULL << l.CellIndex(0, 6)) |
                                  (1ULL << l.CellIndex(1, 5)));
}

TEST(LayoutTest, RewardsAndLimitsAreRead) {
  auto l = ParseLayout(
      Text(kGrid, kStations, kItems,
           "num_obstacles: 2 max_steps: 9 rewards { move: -2 collision: -7 "
           "valid_action: 11 invalid_action: -3 }"),
      "test");
  ASSERT_TRUE(l.ok()) << l.status();
  EXPECT_EQ(l->num_obstacles, 2);
  EXPECT_EQ(l->max_steps, 9);
  EXPECT_EQ(l->reward_move, -2);
  EXPECT_EQ(l->reward_collision, -7);
  EXPECT_EQ(l->reward_valid, 11);
  EXPECT_EQ(l->reward_invalid, -3);
}

TEST(LayoutTest, CellOutsideGrid) {
  const std::string m =
      Error(Text(kGrid,
                 "workstations { type: \"A\" cell { x: 2 y: 3 } }\n"
                 "workstations { type: \"B\" cell { x: 3 y: 0 } }\n"));
  EXPECT_THAT(m, HasSubstr("workstations[1].cell"));
  EXPECT_THAT(m, HasSubstr("(3, 0) is outside the 3x4 grid"));
  EXPECT_THAT(Error(Text(kGrid,
                         "workstations { type: \"A\" cell { x: 2 y: -1 } }\n"
                         "workstations { type: \"B\" cell { x: 0 y: 3 } }\n")),
              HasSubstr("workstations[0].cell"));
  EXPECT_THAT(Error(Text("rows: 3 cols: 4 start { x: 0 y: 4 }\n")),
              HasSubstr("start: (0, 4) is outside"));
}

TEST(LayoutTest, TwoThingsOnOneCell) {
  EXPECT_THAT(Error(Text(kGrid,
                         "workstations { type: \"A\" cell { x: 2 y: 3 } }\n"
                         "workstations { type: \"B\" cell { x: 2 y: 3 } }\n")),
              HasSubstr("workstations[1].cell: two workstations on one cell"));
}

TEST(LayoutTest, StartOnAWorkstation) {
  const std::string m =
      Error(Text(kGrid,
                 "workstations { type: \"A\" cell { x: 0 y: 0 } }\n"
                 "workstations { type: \"B\" cell { x: 0 y: 3 } }\n"));
  EXPECT_THAT(m, HasSubstr("workstations[0].cell"));
  EXPECT_THAT(m, HasSubstr("start"));
}

TEST(LayoutTest, UnknownType) {
  EXPECT_THAT(Error(Text(kGrid,
                         "workstations { type: \"a\" cell { x: 2 y: 3 } }\n"
                         "workstations { type: \"B\" cell { x: 0 y: 3 } }\n")),
              HasSubstr("workstations[0].type: unknown workstation type 'a'"));
  EXPECT_THAT(Error(Text(kGrid,
                         "workstations { type: \"AB\" cell { x: 2 y: 3 } }\n"
                         "workstations { type: \"B\" cell { x: 0 y: 3 } }\n")),
              HasSubstr("workstations[0].type"));
  EXPECT_THAT(
      Error(Text(kGrid, kStations,
                 "items { start_workstation: 0 sequence: [\"B\", \"?\"] }")),
      HasSubstr("items[0].sequence[1]: unknown workstation type '?'"));
  // A valid letter that no workstation has.
  EXPECT_THAT(Error(Text(kGrid, kStations,
                         "items { start_workstation: 0 sequence: \"C\" }")),
              HasSubstr("items[0].sequence[0]: no workstation has type 'C'"));
}

TEST(LayoutTest, SequenceLength) {
  EXPECT_THAT(Error(Text(kGrid, kStations,
                         "items { start_workstation: 0 sequence: \"B\" }\n"
                         "items { start_workstation: 1 }\n")),
              HasSubstr("items[1].sequence: 0 steps given"));
  EXPECT_THAT(
      Error(Text(kGrid, kStations,
                 "items { start_workstation: 0 sequence: [\"A\", \"B\", "
                 "\"A\", \"B\", \"A\", \"B\", \"A\", \"B\"] }")),
      HasSubstr("items[0].sequence: 8 steps given, allowed 1 to 7"));
  // Seven steps is the most the state encoding holds.
  EXPECT_TRUE(ParseLayout(Text(kGrid, kStations,
                               "items { start_workstation: 0 sequence: [\"A\", "
                               "\"B\", \"A\", \"B\", \"A\", \"B\", \"A\"] }"),
                          "test")
                  .ok());
}

TEST(LayoutTest, BadStartWorkstation) {
  EXPECT_THAT(Error(Text(kGrid, kStations,
                         "items { start_workstation: 2 sequence: \"B\" }")),
              HasSubstr("items[0].start_workstation: 2 is not a workstation "
                        "index (allowed 0..1)"));
  EXPECT_THAT(Error(Text(kGrid, kStations,
                         "items { start_workstation: -1 sequence: \"B\" }")),
              HasSubstr("items[0].start_workstation"));
}

TEST(LayoutTest, GridSize) {
  EXPECT_THAT(Error(Text("rows: 0 cols: 4 start { x: 0 y: 0 }\n")),
              HasSubstr("rows/cols"));
  EXPECT_THAT(Error(Text("rows: 9 cols: 8 start { x: 0 y: 0 }\n")),
              HasSubstr("rows/cols: 9 x 8"));
  // The product would overflow int32 to 0 (a bug once).
  EXPECT_THAT(Error(Text("rows: 65536 cols: 65536 start { x: 0 y: 0 }\n")),
              HasSubstr("rows/cols"));
  EXPECT_THAT(Error(Text("rows: 3 cols: 4\n")), HasSubstr("start: missing"));
}

TEST(LayoutTest, Counts) {
  EXPECT_THAT(Error(Text(kGrid, "", kItems)),
              HasSubstr("workstations: 0 given"));
  EXPECT_THAT(Error(Text(kGrid, kStations, "")), HasSubstr("items: 0 given"));
  EXPECT_THAT(Error(Text(kGrid, kStations, kItems, "num_obstacles: 9")),
              HasSubstr("num_obstacles: 9"));
  // 12 cells - 2 workstations - start = 9 free cells: 9 obstacles fit only if
  // kMaxObstacles allows; 8 is the cap, and -1 is never allowed.
  EXPECT_THAT(Error(Text(kGrid, kStations, kItems, "num_obstacles: -1")),
              HasSubstr("num_obstacles"));
  EXPECT_THAT(Error(Text(kGrid, kStations, kItems, "max_steps: 0")),
              HasSubstr("max_steps: 0"));
  EXPECT_THAT(Error(Text(kGrid, kStations, kItems, "max_steps: 10001")),
              HasSubstr("max_steps"));
}

TEST(LayoutTest, RewardSigns) {
  for (const char* bad :
       {"rewards { move: 1 }", "rewards { collision: 5 }",
        "rewards { invalid_action: 1 }", "rewards { valid_action: -1 }"}) {
    EXPECT_THAT(Error(Text(kGrid, kStations, kItems, bad)),
                HasSubstr("rewards"))
        << bad;
  }
}

TEST(LayoutTest, MalformedTextproto) {
  const std::string m = Error("rows: 3\ncols: seven\n");
  EXPECT_THAT(m, HasSubstr("line 2"));
  EXPECT_THAT(Error("rows: 3 colour: 4"), HasSubstr("colour"));
  EXPECT_THAT(Error("workstations { type: \"A\" "), HasSubstr("line 1"));
}

TEST(LayoutTest, MissingFile) {
  auto l = LoadLayout("/nonexistent/dir/layout.textproto");
  ASSERT_FALSE(l.ok());
  EXPECT_TRUE(absl::IsNotFound(l.status()));
  EXPECT_THAT(std::string(l.status().message()),
              HasSubstr("/nonexistent/dir/layout.textproto"));
}

}  // namespace
}  // namespace scoe
