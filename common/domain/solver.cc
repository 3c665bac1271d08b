#include "common/domain/solver.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <limits>

#include "absl/base/optimization.h"
#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "common/domain/smart_factory.h"

namespace scoe {
namespace {

constexpr int kUnreached = std::numeric_limits<int16_t>::max();
// LowerBound's "unreachable": sums of a few stay far from overflow.
constexpr int kFar = 1 << 20;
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

void Solver::NewGeneration() {
  index_.clear();
  if (++generation_ == 0) {  // wrapped: forget every stamp
    std::fill(slots_.begin(), slots_.end(), Slot{});
    generation_ = 1;
  }
}

std::pair<int*, bool> Solver::ClaimHashed(const FactoryState& s, int node) {
  auto [it, fresh] = index_.try_emplace(Key(s, layout_->num_items), node);
  return {&it->second, fresh};
}

inline std::pair<int*, bool> Solver::Claim(const FactoryState& s, int node) {
  const FactoryLayout& l = *layout_;
  if (ABSL_PREDICT_FALSE(dense_size_ == 0)) return ClaimHashed(s, node);
  int64_t items = 0;
  for (int i = 0; i < l.num_items; ++i) {
    items += sub_index_[i][s.items[i]] * stride_[i];
  }
  const int64_t state =
      (items * (l.num_items + 1) + (s.carried + 1)) * l.num_cells + s.agent;
  Slot& entry = slots_[state];
  const bool fresh = entry.stamp != generation_;
  if (fresh) {
    entry.stamp = generation_;
    entry.node = node;
  }
  return {&entry.node, fresh};
}

absl::Status Solver::Prepare(const Scenario& scenario, const Factory& factory) {
  if (auto st = space_.Check(scenario); !st.ok()) return st;
  const FactoryLayout& l = *layout_;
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
  type_cells_.fill(0);
  for (int w = 0; w < l.num_workstations; ++w) {
    ws_cells_[w] = reach & l.ws_adjacent[w];
    type_cells_[l.ws_type[w]] |= ws_cells_[w];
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
  return absl::OkStatus();
}

template <typename Visit>
void Solver::ForEachSuccessor(const Factory& factory, const FactoryState& from,
                              Visit&& visit) const {
  const FactoryLayout& l = *layout_;
  const bool picking = from.carried < 0;
  const int row = service_index_[from.agent];
  const auto& dist_from_agent =
      dist_[row >= 0 ? row : static_cast<int>(service_.size())];
  // Factory::TryPickUp / TryPlace, unrolled for this state: the item a
  // pick-up at each workstation takes (lowest index with steps left), or
  // the type the carried item needs. Debug builds check the two agree.
  std::array<int, kMaxWorkstations> first_item;
  int carried_type = -1;
  uint64_t targets = 0;
  if (picking) {
    first_item.fill(-1);
    for (int i = l.num_items - 1; i >= 0; --i) {
      const uint8_t item = from.items[i];
      if (FactoryState::Progress(item) < l.item_length[i]) {
        first_item[FactoryState::Location(item)] = i;
        targets |= ws_cells_[FactoryState::Location(item)];
      }
    }
  } else {
    const int i = from.carried;
    carried_type = l.item_sequence[i][FactoryState::Progress(from.items[i])];
    targets = type_cells_[carried_type];
  }
  // Increasing cell order is increasing service index order.
  for (; targets != 0; targets &= targets - 1) {
    const int cell = __builtin_ctzll(targets);
    const int d = dist_from_agent[cell];
    if (d == kUnreached) continue;
    FactoryState s = from;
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
      FactoryState check = from;
      check.agent = static_cast<uint8_t>(cell);
      const bool ok =
          picking ? factory.TryPickUp(check) : factory.TryPlace(check);
      assert(ok == valid && (!ok || check == s));
    }
#else
    (void)factory;
#endif
    if (valid) visit(s, d, picking ? kPickUp : kPlace);
  }
}

int Solver::LayeredSearch(const Factory& factory) {
  // Layer k holds the states right after the k-th valid pick-up or place.
  nodes_.clear();
  nodes_.push_back({factory.Initial(), 0, -1, -1});
  layer_.assign(1, 0);
  for (int k = 0; k < layout_->total_valid_actions; ++k) {
    next_.clear();
    NewGeneration();
    for (int id : layer_) {
      const Node node = nodes_[id];
      ForEachSuccessor(
          factory, node.state, [&](const FactoryState& s, int d, int action) {
            const int cost = node.cost + d;
            auto [slot, fresh] = Claim(s, static_cast<int>(nodes_.size()));
            if (fresh) {
              nodes_.push_back({s, cost, id, action});
              next_.push_back(*slot);
            } else if (cost < nodes_[*slot].cost) {
              nodes_[*slot] = {s, cost, id, action};
            }
          });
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
  return best;
}

void Solver::PrepareBounds() {
  const FactoryLayout& l = *layout_;
  const int rows = static_cast<int>(service_.size()) + 1;
  auto nearest = [](const std::array<int16_t, kMaxCells>& d, uint64_t cells) {
    int best = kFar;
    for (; cells != 0; cells &= cells - 1) {
      best = std::min<int>(best, d[__builtin_ctzll(cells)]);
    }
    return best >= kUnreached ? kFar : best;
  };
  to_ws_.resize(rows);
  to_type_.resize(rows);
  for (int j = 0; j < rows; ++j) {
    for (int w = 0; w < l.num_workstations; ++w) {
      to_ws_[j][w] = nearest(dist_[j], ws_cells_[w]);
      to_type_[j][l.ws_type[w]] = nearest(dist_[j], type_cells_[l.ws_type[w]]);
    }
  }
  for (auto& row : type_to_type_) row.fill(kFar);
  for (int w = 0; w < l.num_workstations; ++w) {
    for (int v = 0; v < l.num_workstations; ++v) {
      const int t = l.ws_type[v];
      int best = kFar;
      for (uint64_t c = ws_cells_[w]; c != 0; c &= c - 1) {
        best = std::min(best, to_type_[service_index_[__builtin_ctzll(c)]][t]);
      }
      ws_to_type_[w][t] = best;
      int& tt = type_to_type_[l.ws_type[w]][t];
      tt = std::min(tt, best);
    }
  }
  for (int i = 0; i < l.num_items; ++i) {
    const int len = l.item_length[i];
    later_carries_[i][len - 1] = 0;
    for (int p = len - 2; p >= 0; --p) {
      later_carries_[i][p] = std::min(
          kFar,
          later_carries_[i][p + 1] +
              type_to_type_[l.item_sequence[i][p]][l.item_sequence[i][p + 1]]);
    }
  }
}

// Every remaining step of an item is a carry: from (next to) where the item
// sits to (next to) a workstation of the step's type, while no other item is
// carried, so the carries' shortest lengths add up. When the agent carries
// nothing, it also has to walk to some item first.
inline int Solver::LowerBound(const FactoryState& s) const {
  const FactoryLayout& l = *layout_;
  const int row = service_index_[s.agent] >= 0
                      ? service_index_[s.agent]
                      : static_cast<int>(service_.size());
  int bound = 0;
  int walk = 0;
  bool waiting = false;
  for (int i = 0; i < l.num_items; ++i) {
    const int p = FactoryState::Progress(s.items[i]);
    if (p >= l.item_length[i]) continue;
    const int t = l.item_sequence[i][p];
    if (i == s.carried) {
      bound += to_type_[row][t] + later_carries_[i][p];
      continue;
    }
    const int w = FactoryState::Location(s.items[i]);
    bound += ws_to_type_[w][t] + later_carries_[i][p];
    walk = waiting ? std::min(walk, to_ws_[row][w]) : to_ws_[row][w];
    waiting = true;
  }
  return s.carried < 0 ? bound + walk : bound;
}

int Solver::BestFirstSearch(const Factory& factory) {
  // A*: nodes are expanded in increasing moves + LowerBound, so the first
  // finished state taken out has the fewest moves. Buckets by that sum (small
  // integers); a node superseded by a shorter path to its state is skipped.
  PrepareBounds();
  nodes_.clear();
  NewGeneration();
  for (auto& b : buckets_) b.clear();
  auto push = [&](int priority, int id) {
    if (priority >= static_cast<int>(buckets_.size())) {
      buckets_.resize(priority + 1);
    }
    buckets_[priority].push_back(id);
  };
  nodes_.push_back({factory.Initial(), 0, -1, -1});
  Claim(nodes_[0].state, 0);
  push(LowerBound(nodes_[0].state), 0);
  for (size_t f = 0; f < buckets_.size(); ++f) {
    // The bucket may grow while it is read (a step of length 0).
    for (size_t b = 0; b < buckets_[f].size(); ++b) {
      const int id = buckets_[f][b];
      const Node node = nodes_[id];
      if (*Claim(node.state, id).first != id) continue;  // superseded
      if (factory.AllFinished(node.state)) return id;
      ForEachSuccessor(factory, node.state,
                       [&](const FactoryState& s, int d, int action) {
                         const int cost = node.cost + d;
                         const int priority = cost + LowerBound(s);
                         if (priority >= kFar)
                           return;  // some carry is impossible
                         const int fresh_id = static_cast<int>(nodes_.size());
                         auto [slot, fresh] = Claim(s, fresh_id);
                         if (!fresh && nodes_[*slot].cost <= cost) return;
                         *slot = fresh_id;
                         nodes_.push_back({s, cost, id, action});
                         push(priority, fresh_id);
                       });
    }
  }
  return -1;
}

absl::StatusOr<int> Solver::CheckFits(int moves) const {
  const FactoryLayout& l = *layout_;
  const int actions = moves + l.total_valid_actions;
  if (actions > l.max_steps) {
    return absl::NotFoundError(absl::StrCat("the shortest plan takes ", actions,
                                            " actions, more than max_steps ",
                                            l.max_steps));
  }
  return l.total_valid_actions * l.reward_valid + moves * l.reward_move;
}

absl::StatusOr<int> Solver::OptimalScore(const Scenario& scenario) {
  const Factory factory(*layout_, scenario);
  if (auto st = Prepare(scenario, factory); !st.ok()) return st;
  const int best = BestFirstSearch(factory);
  if (best < 0) return absl::NotFoundError("no plan finishes every item");
  return CheckFits(nodes_[best].cost);
}

absl::StatusOr<Solution> Solver::Solve(const Scenario& scenario) {
  const FactoryLayout& l = *layout_;
  const Factory factory(l, scenario);
  if (auto st = Prepare(scenario, factory); !st.ok()) return st;
  const int best = LayeredSearch(factory);
  if (best < 0) return absl::NotFoundError("no plan finishes every item");
  auto score = CheckFits(nodes_[best].cost);
  if (!score.ok()) return score.status();
  Solution sol;
  sol.moves = nodes_[best].cost;
  sol.score = *score;

  const uint64_t free = l.AllCells() & ~factory.blocked();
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
