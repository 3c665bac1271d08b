#include "common/domain/scenario.h"

#include <algorithm>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace scoe {

Scenario Scenario::Canonical() const {
  Scenario c = *this;
  std::sort(c.cells.begin(), c.cells.begin() + c.size);
  return c;
}

Scenario ScenarioFromMask(uint64_t mask) {
  Scenario s;
  while (mask != 0 && s.size < kMaxObstacles) {
    s.cells[s.size++] = static_cast<uint8_t>(__builtin_ctzll(mask));
    mask &= mask - 1;
  }
  return s;
}

std::string FormatScenario(const FactoryLayout& layout, const Scenario& s) {
  std::string out;
  for (int i = 0; i < s.size; ++i) {
    if (i > 0) out += ';';
    absl::StrAppend(&out, layout.CellX(s.cells[i]), ",",
                    layout.CellY(s.cells[i]));
  }
  return out;
}

absl::StatusOr<Scenario> ParseScenario(const FactoryLayout& layout,
                                       absl::string_view text) {
  const std::string expected = absl::StrFormat(
      "expected %d cells written \"x,y;x,y;...\" with x in 0..%d, y in 0..%d",
      layout.num_obstacles, layout.rows - 1, layout.cols - 1);
  std::vector<absl::string_view> parts =
      absl::StrSplit(absl::StripAsciiWhitespace(text), ';');
  if (static_cast<int>(parts.size()) != layout.num_obstacles ||
      (parts.size() == 1 && parts[0].empty() && layout.num_obstacles != 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "scenario \"", text, "\": ", parts.size(), " cells given; ", expected));
  }
  Scenario s;
  if (layout.num_obstacles == 0) return s;
  for (absl::string_view part : parts) {
    std::vector<absl::string_view> xy = absl::StrSplit(part, ',');
    int x, y;
    if (xy.size() != 2 ||
        !absl::SimpleAtoi(absl::StripAsciiWhitespace(xy[0]), &x) ||
        !absl::SimpleAtoi(absl::StripAsciiWhitespace(xy[1]), &y)) {
      return absl::InvalidArgumentError(
          absl::StrCat("scenario \"", text, "\": cell \"", part,
                       "\" is not \"x,y\"; ", expected));
    }
    if (x < 0 || x >= layout.rows || y < 0 || y >= layout.cols) {
      return absl::InvalidArgumentError(absl::StrFormat(
          "scenario \"%s\": cell (%d, %d) is outside the %dx%d grid; %s", text,
          x, y, layout.rows, layout.cols, expected));
    }
    s.cells[s.size++] = static_cast<uint8_t>(layout.CellIndex(x, y));
  }
  return s;
}

ScenarioSpace::ScenarioSpace(const FactoryLayout& layout, Half only)
    : ScenarioSpace(layout) {
  only_ = only;
}

ScenarioSpace::ScenarioSpace(const FactoryLayout& layout) : layout_(&layout) {
  for (int c = 0; c < layout.num_cells; ++c) {
    if (c == layout.start || layout.ws_at[c] >= 0) continue;
    candidates_.push_back(c);
    candidate_mask_ |= 1ULL << c;
  }
  for (int c = 0; c < layout.num_cells; ++c) {
    if (layout.CellY(c) > 0) not_first_col_ |= 1ULL << c;
    if (layout.CellY(c) < layout.cols - 1) not_last_col_ |= 1ULL << c;
  }
  for (int i = 0; i < layout.num_items; ++i) {
    required_.push_back(layout.ws_adjacent[layout.item_start[i]]);
    for (int k = 0; k < layout.item_length[i]; ++k) {
      uint64_t any = 0;
      for (int w = 0; w < layout.num_workstations; ++w) {
        if (layout.ws_type[w] == layout.item_sequence[i][k]) {
          any |= layout.ws_adjacent[w];
        }
      }
      required_.push_back(any);
    }
  }
  std::sort(required_.begin(), required_.end());
  required_.erase(std::unique(required_.begin(), required_.end()),
                  required_.end());
}

uint64_t ScenarioSpace::Reachable(uint64_t obstacles) const {
  const FactoryLayout& l = *layout_;
  const uint64_t free = l.AllCells() & ~obstacles & ~l.ws_mask;
  const int c = l.cols;
  // A row of 64 cells (a 1 x 64 layout) has no row above or below it; a
  // shift by 64 would be undefined.
  auto up = [c](uint64_t m) { return c < 64 ? m >> c : 0; };
  auto down = [c](uint64_t m) { return c < 64 ? m << c : 0; };
  uint64_t reach = (1ULL << l.start) & free;
  while (true) {
    uint64_t next = reach | up(reach) | down(reach) |
                    ((reach & not_first_col_) >> 1) |
                    ((reach & not_last_col_) << 1);
    next &= free;
    if (next == reach) return reach;
    reach = next;
  }
}

bool ScenarioSpace::Finishable(uint64_t obstacles) const {
  const uint64_t reach = Reachable(obstacles);
  for (uint64_t r : required_) {
    if ((reach & r) == 0) return false;
  }
  return true;
}

bool ScenarioSpace::HasValidScenario(int64_t budget) const {
  const int n = static_cast<int>(candidates_.size());
  const int k = layout_->num_obstacles;
  if (k > n) return false;
  // Adding an obstacle never makes an unfinishable task finishable, so a
  // branch stops at the first unfinishable set.
  std::vector<int> idx;  // chosen candidate indices, increasing
  std::vector<uint64_t> masks = {0};
  if (!Finishable(0)) return false;
  int next = 0;
  while (budget-- > 0) {
    if (static_cast<int>(idx.size()) == k) return true;
    if (next + (k - static_cast<int>(idx.size())) <= n) {
      const uint64_t m = masks.back() | 1ULL << candidates_[next];
      if (Finishable(m)) {
        idx.push_back(next);
        masks.push_back(m);
      }
      ++next;
      continue;
    }
    if (idx.empty()) return false;  // every branch tried
    next = idx.back() + 1;
    idx.pop_back();
    masks.pop_back();
  }
  return false;
}

absl::Status ScenarioSpace::Check(const Scenario& s) const {
  const FactoryLayout& l = *layout_;
  if (s.size != l.num_obstacles) {
    return absl::InvalidArgumentError(absl::StrCat(
        s.size, " obstacles given, the layout needs ", l.num_obstacles));
  }
  uint64_t mask = 0;
  for (int i = 0; i < s.size; ++i) {
    const int c = s.cells[i];
    const std::string cell =
        absl::StrFormat("(%d, %d)", l.CellX(c), l.CellY(c));
    if (c >= l.num_cells) {
      return absl::InvalidArgumentError(
          absl::StrCat("obstacle ", i, " is off the grid"));
    }
    if (c == l.start) {
      return absl::InvalidArgumentError(
          absl::StrCat("obstacle on the agent's start ", cell));
    }
    if (l.ws_at[c] >= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("obstacle on workstation W", l.ws_at[c], " at ", cell));
    }
    if ((mask >> c) & 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("two obstacles on one cell ", cell));
    }
    mask |= 1ULL << c;
  }
  const uint64_t reach = Reachable(mask);
  auto served = [&](int w) { return (reach & l.ws_adjacent[w]) != 0; };
  for (int i = 0; i < l.num_items; ++i) {
    if (!served(l.item_start[i])) {
      return absl::InvalidArgumentError(
          absl::StrCat("task cannot be finished: item I", i,
                       "'s starting workstation W", l.item_start[i],
                       " has no adjacent free cell reachable from the start"));
    }
    for (int k = 0; k < l.item_length[i]; ++k) {
      bool any = false;
      for (int w = 0; w < l.num_workstations; ++w) {
        any |= l.ws_type[w] == l.item_sequence[i][k] && served(w);
      }
      if (!any) {
        return absl::InvalidArgumentError(absl::StrCat(
            "task cannot be finished: no workstation of type ",
            std::string(1, static_cast<char>('A' + l.item_sequence[i][k])),
            " (step ", k + 1, " of item I", i,
            ") has an adjacent free cell reachable from the start"));
      }
    }
  }
  if (!Admits(mask)) {
    return absl::InvalidArgumentError(
        absl::StrCat("scenario is in the ", HalfName(HalfOf(mask)),
                     " half of the sealed split; this space holds only the ",
                     HalfName(*only_),
                     " half (eval.sealed_split: the job trains, scores "
                     "and keeps only training-half scenarios)"));
  }
  return absl::OkStatus();
}

Scenario ScenarioSpace::Sample(Rng& rng) const {
  const int n = static_cast<int>(candidates_.size());
  const int k = layout_->num_obstacles;
  while (true) {
    // A uniformly random k-subset of the candidates (Floyd's algorithm), then
    // rejection of invalid ones: uniform over the valid scenarios.
    uint64_t chosen = 0;
    for (int j = n - k; j < n; ++j) {
      const int t = static_cast<int>(rng.Uniform(j + 1));
      const uint64_t bit = 1ULL << candidates_[t];
      chosen |= (chosen & bit) ? (1ULL << candidates_[j]) : bit;
    }
    if (Finishable(chosen) && Admits(chosen)) return ScenarioFromMask(chosen);
  }
}

std::vector<uint64_t> ScenarioSpace::EnumerateMasks() const {
  std::vector<uint64_t> out;
  const int n = static_cast<int>(candidates_.size());
  const int k = layout_->num_obstacles;
  std::vector<int> idx(k);
  for (int i = 0; i < k; ++i) idx[i] = i;
  if (k > n) return out;
  while (true) {
    uint64_t mask = 0;
    for (int i = 0; i < k; ++i) mask |= 1ULL << candidates_[idx[i]];
    if (Finishable(mask) && Admits(mask)) out.push_back(mask);
    int i = k - 1;
    while (i >= 0 && idx[i] == n - k + i) --i;
    if (i < 0) break;
    ++idx[i];
    for (int j = i + 1; j < k; ++j) idx[j] = idx[j - 1] + 1;
  }
  return out;
}

int64_t ScenarioSpace::CountValid() const {
  return static_cast<int64_t>(EnumerateMasks().size());
}

}  // namespace scoe
