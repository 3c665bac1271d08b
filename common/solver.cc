#include "common/solver.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <limits>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "common/smart_factory.h"

namespace scoe {
namespace {

constexpr int kUnreached = std::numeric_limits<int16_t>::max();
// Above this many states the per-layer index is a hash map (memory).
constexpr int64_t kMaxDenseStates = int64_t{1} << 21;

// Packs the item state (carried item, item bytes) and the agent cell.
uint64_t Key(const FactoryState& s, int num_items) {
  uint64_t k = static_cast<uint64_t>(s.agent) |
               static_cast<uint64_t>(static_cast<uint8_t>(s.carried + 1)) << 6;
  for (int i = 0; i < num_items; ++i) {
    k |= static_cast<uint64_t>(s.items[i] & 63) << (10 + 6 * i);
  }
  return k;
}

}  // namespace

std::string FormatPlan(const std::vector<int>& plan) {
  std::string out;
  for (size_t i = 0; i < plan.size(); ++i) {
    if (i > 0) out += ',';
    out += kActionLetters[plan[i]];
  }
  return out;
}

absl::StatusOr<std::vector<int>> ParsePlan(absl::string_view text) {
  std::vector<int> actions;
  if (absl::StripAsciiWhitespace(text).empty()) return actions;
  for (absl::string_view part : absl::StrSplit(text, ',')) {
    part = absl::StripAsciiWhitespace(part);
    // strchr would also find the terminating '\0'.
    const char* pos = part.size() == 1 && part[0] != '\0'
                          ? std::strchr(kActionLetters, part[0])
                          : nullptr;
    if (pos == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown action \"", absl::CHexEscape(part),
                       "\" (allowed: N, E, S, W moves, P pick-up, D place; "
                       "comma-separated)"));
    }
    actions.push_back(static_cast<int>(pos - kActionLetters));
  }
  return actions;
}

Solver::Solver(const FactoryLayout& layout) : layout_(&layout), space_(layout) {
  // Number the (progress, location) pairs each item can be in: progress 0 at
  // its start, progress p at any workstation of the type of step p.
  const FactoryLayout& l = layout;
  int64_t size = 1;
  for (int i = 0; i < l.num_items; ++i) {
    sub_index_[i].fill(-1);
    int digits = 0;
    sub_index_[i][FactoryState::Item(0, l.item_start[i])] = digits++;
    for (int p = 1; p <= l.item_length[i]; ++p) {
      for (int w = 0; w < l.num_workstations; ++w) {
        if (l.ws_type[w] == l.item_sequence[i][p - 1]) {
          sub_index_[i][FactoryState::Item(p, w)] = digits++;
        }
      }
    }
    stride_[i] = size;
    size *= digits;
    if (size > kMaxDenseStates) break;
  }
  for (int c = 0; c < l.num_cells; ++c) {
    int k = 0;
    adjacent_ws_[c].fill(-1);
    for (int d = 0; d < 4; ++d) {
      const int n = l.neighbour[c][d];
      if (n >= 0 && l.ws_at[n] >= 0) adjacent_ws_[c][k++] = l.ws_at[n];
    }
  }
  // Times the carried item (or none) and the agent's cell.
  size *= (l.num_items + 1) * l.num_cells;
  if (size <= kMaxDenseStates) {
    dense_size_ = size;
    slots_.assign(size, Slot{});
  }
}

absl::StatusOr<Solution> Solver::Solve(const Scenario& scenario) {
  return Run(scenario, /*want_plan=*/true);
}

absl::StatusOr<int> Solver::OptimalScore(const Scenario& scenario) {
  auto s = Run(scenario, /*want_plan=*/false);
  if (!s.ok()) return s.status();
  return s->score;
}

absl::StatusOr<Solution> Solver::Run(const Scenario& scenario, bool want_plan) {
  if (auto st = space_.Check(scenario); !st.ok()) return st;
  const FactoryLayout& l = *layout_;
  const Factory factory(l, scenario);
  const uint64_t free = l.AllCells() & ~factory.blocked();

  // Service cells: free, reachable cells next to a workstation. Only there can
  // a pick-up or place be valid, so the plan stops the agent only there.
  const uint64_t reach = space_.Reachable(factory.obstacles());
  uint64_t adjacent = 0;
  for (int w = 0; w < l.num_workstations; ++w) adjacent |= l.ws_adjacent[w];
  service_.clear();
  service_index_.fill(-1);
  for (uint64_t m = reach & adjacent; m != 0; m &= m - 1) {
    const int c = __builtin_ctzll(m);
    service_index_[c] = static_cast<int8_t>(service_.size());
    service_.push_back(c);
  }
  const int ns = static_cast<int>(service_.size());
  // Service cells next to a workstation of each type, and next to each
  // workstation: the only cells where a place / pick-up there can be valid.
  std::array<uint64_t, 26> type_cells{};
  std::array<uint64_t, kMaxWorkstations> ws_cells{};
  for (int w = 0; w < l.num_workstations; ++w) {
    ws_cells[w] = reach & l.ws_adjacent[w];
    type_cells[l.ws_type[w]] |= ws_cells[w];
  }
  // dist_[j][c]: grid distance between service cell j and cell c (BFS from
  // j; the grid is undirected, so it is symmetric). Row ns is the start's.
  dist_.resize(ns + 1);
  for (int j = 0; j <= ns; ++j) {
    auto& d = dist_[j];
    d.fill(kUnreached);
    int queue[kMaxCells];
    int head = 0, tail = 0;
    const int source = j < ns ? service_[j] : l.start;
    d[source] = 0;
    queue[tail++] = source;
    while (head < tail) {
      const int c = queue[head++];
      for (int k = 0; k < 4; ++k) {
        const int n = l.neighbour[c][k];
        if (n >= 0 && ((free >> n) & 1) && d[n] == kUnreached) {
          d[n] = static_cast<int16_t>(d[c] + 1);
          queue[tail++] = n;
        }
      }
    }
  }

  // Layer k holds the states right after the k-th valid pick-up or place.
  nodes_.clear();
  nodes_.push_back({factory.Initial(), 0, -1, -1});
  layer_.assign(1, 0);
  const int nc = l.num_cells;
  const int carried_radix = l.num_items + 1;
  for (int k = 0; k < l.total_valid_actions; ++k) {
    next_.clear();
    index_.clear();
    if (++generation_ == 0) {  // wrapped: forget every stamp
      std::fill(slots_.begin(), slots_.end(), Slot{});
      generation_ = 1;
    }
    for (int id : layer_) {
      const Node node = nodes_[id];
      const bool picking = node.state.carried < 0;
      const int row = service_index_[node.state.agent];
      const auto& dist_from_agent = dist_[row >= 0 ? row : ns];
      // The node's item digits; one pick-up or place changes at most one.
      int64_t node_items = 0;
      if (dense_size_ > 0) {
        for (int i = 0; i < l.num_items; ++i) {
          node_items += sub_index_[i][node.state.items[i]] * stride_[i];
        }
      }
      // Factory::TryPickUp / TryPlace, unrolled for this node: the item a
      // pick-up at each workstation takes (lowest index with steps left), or
      // the type the carried item needs. Debug builds check the two agree.
      std::array<int, kMaxWorkstations> first_item;
      int carried_type = -1;
      uint64_t targets = 0;
      if (picking) {
        first_item.fill(-1);
        for (int i = l.num_items - 1; i >= 0; --i) {
          const uint8_t item = node.state.items[i];
          if (FactoryState::Progress(item) < l.item_length[i]) {
            first_item[FactoryState::Location(item)] = i;
            targets |= ws_cells[FactoryState::Location(item)];
          }
        }
      } else {
        const int i = node.state.carried;
        carried_type =
            l.item_sequence[i][FactoryState::Progress(node.state.items[i])];
        targets = type_cells[carried_type];
      }
      // Increasing cell order is increasing service index order.
      for (; targets != 0; targets &= targets - 1) {
        const int cell = __builtin_ctzll(targets);
        const int d = dist_from_agent[cell];
        if (d == kUnreached) continue;
        FactoryState s = node.state;
        s.agent = static_cast<uint8_t>(cell);
        bool valid = false;
        for (int w : adjacent_ws_[cell]) {
          if (w < 0) break;
          if (picking ? first_item[w] >= 0 : l.ws_type[w] == carried_type) {
            if (picking) {
              s.carried = static_cast<int8_t>(first_item[w]);
            } else {
              const int i = s.carried;
              s.items[i] =
                  FactoryState::Item(FactoryState::Progress(s.items[i]) + 1, w);
              s.carried = -1;
            }
            valid = true;
            break;
          }
        }
#ifndef NDEBUG
        {
          FactoryState check = node.state;
          check.agent = static_cast<uint8_t>(cell);
          const bool ok =
              picking ? factory.TryPickUp(check) : factory.TryPlace(check);
          assert(ok == valid && (!ok || check == s));
        }
#endif
        if (!valid) continue;
        const int cost = node.cost + d;
        int* slot;
        bool inserted;
        if (dense_size_ > 0) {
          int64_t items = node_items;
          if (!picking) {
            const int i = node.state.carried;
            items += (sub_index_[i][s.items[i]] -
                      sub_index_[i][node.state.items[i]]) *
                     stride_[i];
          }
          const int64_t state =
              (items * carried_radix + (s.carried + 1)) * nc + s.agent;
          Slot& entry = slots_[state];
          slot = &entry.node;
          inserted = entry.stamp != generation_;
          if (inserted) {
            entry.stamp = generation_;
            entry.node = static_cast<int>(nodes_.size());
          }
        } else {
          auto [it, fresh] = index_.try_emplace(
              Key(s, l.num_items), static_cast<int>(nodes_.size()));
          slot = &it->second;
          inserted = fresh;
        }
        if (inserted) {
          nodes_.push_back({s, cost, id, picking ? kPickUp : kPlace});
          next_.push_back(*slot);
        } else if (cost < nodes_[*slot].cost) {
          nodes_[*slot] = {s, cost, id, picking ? kPickUp : kPlace};
        }
      }
    }
    layer_.swap(next_);
    if (layer_.empty()) break;
  }
  int best = -1;
  for (int id : layer_) {
    if (factory.AllFinished(nodes_[id].state) &&
        (best < 0 || nodes_[id].cost < nodes_[best].cost)) {
      best = id;
    }
  }
  if (best < 0) {
    return absl::NotFoundError("no plan finishes every item");
  }
  Solution sol;
  sol.moves = nodes_[best].cost;
  const int actions = sol.moves + l.total_valid_actions;
  if (actions > l.max_steps) {
    return absl::NotFoundError(absl::StrCat("the shortest plan takes ", actions,
                                            " actions, more than max_steps ",
                                            l.max_steps));
  }
  sol.score =
      l.total_valid_actions * l.reward_valid + sol.moves * l.reward_move;
  if (!want_plan) return sol;

  std::vector<int> chain;
  for (int id = best; nodes_[id].parent >= 0; id = nodes_[id].parent) {
    chain.push_back(id);
  }
  std::reverse(chain.begin(), chain.end());
  int cell = l.start;
  for (int id : chain) {
    const int target = nodes_[id].state.agent;
    const auto& d = dist_[service_index_[target]];
    while (cell != target) {  // descend the BFS distances, ties N, E, S, W
      for (int k = 0; k < 4; ++k) {
        const int n = l.neighbour[cell][k];
        if (n >= 0 && ((free >> n) & 1) && d[n] == d[cell] - 1) {
          sol.plan.push_back(k);
          cell = n;
          break;
        }
      }
    }
    sol.plan.push_back(nodes_[id].action);
  }
  return sol;
}

}  // namespace scoe
