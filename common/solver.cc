#include "common/solver.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "common/smart_factory.h"

namespace scoe {
namespace {

constexpr int kUnreached = std::numeric_limits<int16_t>::max();

// Packs the item state (carried item, item bytes) and the agent cell.
uint64_t Key(const FactoryState& s, int num_items) {
  uint64_t k = static_cast<uint64_t>(s.agent) |
               static_cast<uint64_t>(static_cast<uint8_t>(s.carried + 1)) << 6;
  for (int i = 0; i < num_items; ++i) {
    k |= static_cast<uint64_t>(s.items[i] & 63) << (10 + 6 * i);
  }
  return k;
}

struct Node {
  FactoryState state;
  int cost;    // moves so far
  int parent;  // index into the node list, -1 for the root
  int action;  // the pick-up or place done at state.agent
};

}  // namespace

std::string FormatPlan(const std::vector<int>& plan) {
  std::string out;
  for (size_t i = 0; i < plan.size(); ++i) {
    if (i > 0) out += ',';
    out += kActionLetters[plan[i]];
  }
  return out;
}

Solver::Solver(const FactoryLayout& layout) : layout_(&layout), space_(layout) {}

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

  // Service cells: free, reachable cells next to a workstation.
  const uint64_t reach = space_.Reachable(factory.obstacles());
  uint64_t adjacent = 0;
  for (int w = 0; w < l.num_workstations; ++w) adjacent |= l.ws_adjacent[w];
  std::vector<int> service;
  for (uint64_t m = reach & adjacent; m != 0; m &= m - 1) {
    service.push_back(__builtin_ctzll(m));
  }
  const int ns = static_cast<int>(service.size());
  // dist[j][c]: grid distance from cell c to service cell j (BFS from j).
  std::vector<std::array<int16_t, kMaxCells>> dist(ns);
  for (int j = 0; j < ns; ++j) {
    auto& d = dist[j];
    d.fill(kUnreached);
    int queue[kMaxCells];
    int head = 0, tail = 0;
    d[service[j]] = 0;
    queue[tail++] = service[j];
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
  std::vector<Node> nodes;
  nodes.push_back({factory.Initial(), 0, -1, -1});
  std::vector<int> layer = {0}, next;
  absl::flat_hash_map<uint64_t, int> index;
  for (int k = 0; k < l.total_valid_actions; ++k) {
    next.clear();
    index.clear();
    for (int id : layer) {
      const Node node = nodes[id];
      for (int j = 0; j < ns; ++j) {
        const int d = dist[j][node.state.agent];
        if (d == kUnreached) continue;
        FactoryState s = node.state;
        s.agent = static_cast<uint8_t>(service[j]);
        const bool picking = s.carried < 0;
        if (!(picking ? factory.TryPickUp(s) : factory.TryPlace(s))) continue;
        const int cost = node.cost + d;
        auto [it, inserted] = index.try_emplace(Key(s, l.num_items),
                                                static_cast<int>(nodes.size()));
        if (inserted) {
          nodes.push_back({s, cost, id, picking ? kPickUp : kPlace});
          next.push_back(it->second);
        } else if (cost < nodes[it->second].cost) {
          nodes[it->second] = {s, cost, id, picking ? kPickUp : kPlace};
        }
      }
    }
    layer.swap(next);
    if (layer.empty()) break;
  }
  int best = -1;
  for (int id : layer) {
    if (factory.AllFinished(nodes[id].state) &&
        (best < 0 || nodes[id].cost < nodes[best].cost)) {
      best = id;
    }
  }
  if (best < 0) {
    return absl::NotFoundError("no plan finishes every item");
  }
  Solution sol;
  sol.moves = nodes[best].cost;
  const int actions = sol.moves + l.total_valid_actions;
  if (actions > l.max_steps) {
    return absl::NotFoundError(absl::StrCat("the shortest plan takes ", actions,
                                            " actions, more than max_steps ",
                                            l.max_steps));
  }
  sol.score = l.total_valid_actions * l.reward_valid + sol.moves * l.reward_move;
  if (!want_plan) return sol;

  std::vector<int> chain;
  for (int id = best; nodes[id].parent >= 0; id = nodes[id].parent) {
    chain.push_back(id);
  }
  std::reverse(chain.begin(), chain.end());
  int cell = l.start;
  for (int id : chain) {
    const int target = nodes[id].state.agent;
    const int j = static_cast<int>(
        std::find(service.begin(), service.end(), target) - service.begin());
    while (cell != target) {  // descend the BFS distances, ties N, E, S, W
      for (int k = 0; k < 4; ++k) {
        const int n = l.neighbour[cell][k];
        if (n >= 0 && ((free >> n) & 1) && dist[j][n] == dist[j][cell] - 1) {
          sol.plan.push_back(k);
          cell = n;
          break;
        }
      }
    }
    sol.plan.push_back(nodes[id].action);
  }
  return sol;
}

}  // namespace scoe
