#include "common/domain/layout.h"

#include <fstream>
#include <sstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/base/text_proto.h"
#include "common/domain/scenario.h"

namespace scoe {
namespace {

absl::Status FieldError(absl::string_view field, absl::string_view problem) {
  return absl::InvalidArgumentError(
      absl::StrCat("layout: ", field, ": ", problem));
}

absl::StatusOr<int> ParseType(const std::string& type,
                              absl::string_view field) {
  if (type.size() != 1 || type[0] < 'A' || type[0] > 'Z') {
    return FieldError(field,
                      absl::StrCat("unknown workstation type '", type,
                                   "' (allowed: one capital letter A-Z)"));
  }
  return type[0] - 'A';
}

}  // namespace

absl::StatusOr<FactoryLayout> LayoutFromProto(const Layout& p) {
  FactoryLayout l;
  // Each side is bounded first so the product cannot overflow.
  if (p.rows() < 1 || p.cols() < 1 || p.rows() > kMaxCells ||
      p.cols() > kMaxCells || p.rows() * p.cols() > kMaxCells) {
    return FieldError("rows/cols",
                      absl::StrFormat("%d x %d grid is not allowed (need rows, "
                                      "cols >= 1 and rows * cols <= %d)",
                                      p.rows(), p.cols(), kMaxCells));
  }
  l.rows = p.rows();
  l.cols = p.cols();
  l.num_cells = l.rows * l.cols;
  auto in_grid = [&](const Cell& c, absl::string_view field) -> absl::Status {
    if (c.x() < 0 || c.x() >= l.rows || c.y() < 0 || c.y() >= l.cols) {
      return FieldError(
          field, absl::StrFormat("(%d, %d) is outside the %dx%d grid "
                                 "(x in 0..%d, y in 0..%d)",
                                 c.x(), c.y(), l.rows, l.cols, l.rows - 1,
                                 l.cols - 1));
    }
    return absl::OkStatus();
  };
  if (!p.has_start()) return FieldError("start", "missing");
  if (auto s = in_grid(p.start(), "start"); !s.ok()) return s;
  l.start = l.CellIndex(p.start().x(), p.start().y());

  if (p.workstations_size() < 1 || p.workstations_size() > kMaxWorkstations) {
    return FieldError("workstations",
                      absl::StrFormat("%d given, allowed 1 to %d",
                                      p.workstations_size(), kMaxWorkstations));
  }
  l.ws_at.fill(-1);
  l.num_workstations = p.workstations_size();
  for (int w = 0; w < l.num_workstations; ++w) {
    const std::string field = absl::StrCat("workstations[", w, "]");
    const Workstation& ws = p.workstations(w);
    auto type = ParseType(ws.type(), absl::StrCat(field, ".type"));
    if (!type.ok()) return type.status();
    if (!ws.has_cell())
      return FieldError(absl::StrCat(field, ".cell"), "missing");
    if (auto s = in_grid(ws.cell(), absl::StrCat(field, ".cell")); !s.ok()) {
      return s;
    }
    const int cell = l.CellIndex(ws.cell().x(), ws.cell().y());
    if (cell == l.start) {
      return FieldError(absl::StrCat(field, ".cell"),
                        "the agent's start is on a workstation");
    }
    if (l.ws_at[cell] >= 0) {
      return FieldError(absl::StrCat(field, ".cell"),
                        absl::StrCat("two workstations on one cell (also "
                                     "workstations[",
                                     l.ws_at[cell], "])"));
    }
    l.ws_at[cell] = static_cast<int8_t>(w);
    l.ws_cell[w] = cell;
    l.ws_type[w] = *type;
    l.ws_mask |= 1ULL << cell;
  }

  for (int c = 0; c < l.num_cells; ++c) {
    const int x = l.CellX(c), y = l.CellY(c);
    l.neighbour[c][kNorth] = x > 0 ? l.CellIndex(x - 1, y) : -1;
    l.neighbour[c][kEast] = y + 1 < l.cols ? l.CellIndex(x, y + 1) : -1;
    l.neighbour[c][kSouth] = x + 1 < l.rows ? l.CellIndex(x + 1, y) : -1;
    l.neighbour[c][kWest] = y > 0 ? l.CellIndex(x, y - 1) : -1;
  }
  for (int w = 0; w < l.num_workstations; ++w) {
    for (int d = 0; d < 4; ++d) {
      const int n = l.neighbour[l.ws_cell[w]][d];
      if (n >= 0) l.ws_adjacent[w] |= 1ULL << n;
    }
  }

  if (p.items_size() < 1 || p.items_size() > kMaxItems) {
    return FieldError("items", absl::StrFormat("%d given, allowed 1 to %d",
                                               p.items_size(), kMaxItems));
  }
  l.num_items = p.items_size();
  l.total_valid_actions = 0;
  for (int i = 0; i < l.num_items; ++i) {
    const std::string field = absl::StrCat("items[", i, "]");
    const Item& item = p.items(i);
    if (item.start_workstation() < 0 ||
        item.start_workstation() >= l.num_workstations) {
      return FieldError(
          absl::StrCat(field, ".start_workstation"),
          absl::StrFormat("%d is not a workstation index (allowed 0..%d)",
                          item.start_workstation(), l.num_workstations - 1));
    }
    l.item_start[i] = item.start_workstation();
    if (item.sequence_size() < 1 || item.sequence_size() > kMaxSequence) {
      return FieldError(absl::StrCat(field, ".sequence"),
                        absl::StrFormat("%d steps given, allowed 1 to %d",
                                        item.sequence_size(), kMaxSequence));
    }
    l.item_length[i] = item.sequence_size();
    for (int k = 0; k < item.sequence_size(); ++k) {
      const std::string sfield = absl::StrCat(field, ".sequence[", k, "]");
      auto type = ParseType(item.sequence(k), sfield);
      if (!type.ok()) return type.status();
      bool exists = false;
      for (int w = 0; w < l.num_workstations; ++w)
        exists |= l.ws_type[w] == *type;
      if (!exists) {
        return FieldError(sfield, absl::StrCat("no workstation has type '",
                                               item.sequence(k), "'"));
      }
      l.item_sequence[i][k] = *type;
    }
    l.total_valid_actions += 2 * l.item_length[i];
  }

  l.num_obstacles = p.has_num_obstacles() ? p.num_obstacles() : 4;
  const int free_cells = l.num_cells - l.num_workstations - 1;
  if (l.num_obstacles < 0 || l.num_obstacles > kMaxObstacles ||
      l.num_obstacles > free_cells) {
    return FieldError(
        "num_obstacles",
        absl::StrFormat("%d is not allowed (0 to %d, and at most "
                        "the %d free cells)",
                        l.num_obstacles, kMaxObstacles, free_cells));
  }
  l.max_steps = p.has_max_steps() ? p.max_steps() : 150;
  if (l.max_steps < 1 || l.max_steps > 10000) {
    return FieldError(
        "max_steps",
        absl::StrFormat("%d is not allowed (1 to 10000)", l.max_steps));
  }
  const Rewards& r = p.rewards();
  if (r.has_move()) l.reward_move = r.move();
  if (r.has_collision()) l.reward_collision = r.collision();
  if (r.has_valid_action()) l.reward_valid = r.valid_action();
  if (r.has_invalid_action()) l.reward_invalid = r.invalid_action();
  if (l.reward_move > 0 || l.reward_collision > l.reward_move ||
      l.reward_invalid > l.reward_move || l.reward_valid < 0) {
    return FieldError("rewards",
                      "need collision <= move <= 0, invalid_action <= move and "
                      "valid_action >= 0 (the exact planner relies on it: a "
                      "wasted action never pays more than a move)");
  }
  // Without a valid scenario nothing can be sampled or evolved (sampling
  // would never end): refuse such a layout here, with the reason.
  const ScenarioSpace space(l);
  if (!space.Finishable(0)) {
    return FieldError("workstations",
                      "the task cannot be finished even without obstacles: "
                      "an item's start workstation, or every workstation of "
                      "a type some step needs, has no free neighbour "
                      "reachable from the start");
  }
  if (!space.HasValidScenario()) {
    return FieldError(
        "num_obstacles",
        absl::StrFormat("no placement of %d obstacles leaves the task "
                        "finishable",
                        l.num_obstacles));
  }
  l.source = p;
  l.source.set_num_obstacles(l.num_obstacles);
  l.source.set_max_steps(l.max_steps);
  l.source.mutable_rewards()->set_move(l.reward_move);
  l.source.mutable_rewards()->set_collision(l.reward_collision);
  l.source.mutable_rewards()->set_valid_action(l.reward_valid);
  l.source.mutable_rewards()->set_invalid_action(l.reward_invalid);
  return l;
}

absl::Status SetMaxSteps(int max_steps, FactoryLayout* layout) {
  if (max_steps < 1 || max_steps > 10000) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "max_steps: %d is not allowed (1 to 10000)", max_steps));
  }
  layout->max_steps = max_steps;
  layout->source.set_max_steps(max_steps);
  return absl::OkStatus();
}

absl::StatusOr<FactoryLayout> ParseLayout(absl::string_view textproto,
                                          absl::string_view source_name) {
  Layout proto;
  if (auto s = ParseTextProto(textproto, source_name, &proto); !s.ok())
    return s;
  auto layout = LayoutFromProto(proto);
  if (!layout.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(source_name, ": ", layout.status().message()));
  }
  return layout;
}

absl::StatusOr<FactoryLayout> LoadLayout(const std::string& path) {
  if (path.empty()) return DefaultLayout();
  auto text = ReadFile(path);
  if (!text.ok()) return text.status();
  return ParseLayout(*text, path);
}

const FactoryLayout& DefaultLayout() {
  static const FactoryLayout* const layout = [] {
    auto l = ParseLayout(DefaultLayoutText(), "default layout");
    if (!l.ok()) {
      fprintf(stderr, "%s\n", std::string(l.status().message()).c_str());
      abort();
    }
    return new FactoryLayout(*l);
  }();
  return *layout;
}

}  // namespace scoe
