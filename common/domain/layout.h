// The smart factory's layout (grid, start, workstations, items, rewards) as
// validated, precomputed data for the hot path. Read from a textproto
// `scoe.Layout` (proto/layout.proto); the default layout of SPEC section 2 is
// compiled into every binary, so none of them needs the repo at run time.
// Immutable after loading; safe to share between threads.
#ifndef SCOE_COMMON_DOMAIN_LAYOUT_H_
#define SCOE_COMMON_DOMAIN_LAYOUT_H_

#include <array>
#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "proto/layout.pb.h"

namespace scoe {

inline constexpr int kMaxCells = 64;
inline constexpr int kMaxWorkstations = 8;
inline constexpr int kMaxItems = 8;
inline constexpr int kMaxSequence = 7;
inline constexpr int kMaxObstacles = 8;

// Actions, in the order north, east, south, west (the tie order of SPEC), then
// pick-up and place. Letters: N E S W P D.
enum Action : int {
  kNorth = 0,
  kEast = 1,
  kSouth = 2,
  kWest = 3,
  kPickUp = 4,
  kPlace = 5,
};
inline constexpr int kNumActions = 6;
inline constexpr char kActionLetters[kNumActions + 1] = "NESWPD";

struct FactoryLayout {
  int rows = 0;
  int cols = 0;
  int num_cells = 0;
  int start = 0;  // cell index x * cols + y
  int num_obstacles = 4;
  int max_steps = 150;
  int reward_move = -1;
  int reward_collision = -100;
  int reward_valid = 100;
  int reward_invalid = -50;

  int num_workstations = 0;
  std::array<int, kMaxWorkstations> ws_cell{};
  std::array<int, kMaxWorkstations> ws_type{};  // 0 for 'A' ... 25 for 'Z'
  std::array<int8_t, kMaxCells> ws_at{};        // workstation on a cell or -1
  uint64_t ws_mask = 0;                         // cells holding a workstation
  // Cells 4-adjacent to workstation w (any content).
  std::array<uint64_t, kMaxWorkstations> ws_adjacent{};

  int num_items = 0;
  std::array<int, kMaxItems> item_start{};  // workstation index
  std::array<int, kMaxItems> item_length{};
  std::array<std::array<int, kMaxSequence>, kMaxItems> item_sequence{};
  // Valid pick-ups plus places of a whole successful episode.
  int total_valid_actions = 0;

  // Neighbour of each cell in direction N, E, S, W, or -1 off the grid.
  std::array<std::array<int8_t, 4>, kMaxCells> neighbour{};

  // The message this was built from, with every default filled in (and any
  // override, e.g. --max-steps, applied): what persisted states carry.
  Layout source;

  int CellIndex(int x, int y) const { return x * cols + y; }
  int CellX(int cell) const { return cell / cols; }
  int CellY(int cell) const { return cell % cols; }
  uint64_t AllCells() const {
    return num_cells == 64 ? ~0ULL : (1ULL << num_cells) - 1;
  }
};

// Validates `proto` and precomputes the tables. Errors name the field and the
// problem, e.g. "workstations[2].cell: (9, 1) is outside the 7x8 grid".
absl::StatusOr<FactoryLayout> LayoutFromProto(const Layout& proto);
// Parses textproto text, then LayoutFromProto.
absl::StatusOr<FactoryLayout> ParseLayout(absl::string_view textproto,
                                          absl::string_view source_name);
// Sets max_steps in both the table and `source`.
absl::Status SetMaxSteps(int max_steps, FactoryLayout* layout);
// Reads a textproto file; an empty path gives the default layout.
absl::StatusOr<FactoryLayout> LoadLayout(const std::string& path);
const FactoryLayout& DefaultLayout();
// The text of the shipped default layout.
absl::string_view DefaultLayoutText();

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_LAYOUT_H_
