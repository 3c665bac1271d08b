// The rules of SPEC section 2, one hand-made case per rule (rewards,
// collisions, tie rules, pick-up/place validity, episode end, observation
// planes), and a conformance test of the Environment interface: long random
// rollouts never break an invariant.
#include "common/domain/smart_factory.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/base/rng.h"
#include "common/domain/scenario.h"
#include "common/domain/solver.h"

namespace scoe {
namespace {

FactoryLayout MustParse(const std::string& text) {
  auto l = ParseLayout(text, "test layout");
  EXPECT_TRUE(l.ok()) << l.status();
  return l.ok() ? *l : FactoryLayout();
}

// A 3x3 layout whose agent starts in the centre, boxed in by four
// workstations. They are listed west, south, east, north (W0..W3), the reverse
// of the tie order, so an index order bug cannot pass for the tie rule.
// `types` gives their types in the order north, east, south, west.
FactoryLayout Cross(const std::string& types, const std::string& items,
                    const std::string& extra = "") {
  return MustParse(
      absl::StrCat("rows: 3 cols: 3 start { x: 1 y: 1 } num_obstacles: 0\n",
                   "workstations { type: \"", std::string(1, types[3]),
                   "\" cell { x: 1 y: 0 } }\n",  // W0 west
                   "workstations { type: \"", std::string(1, types[2]),
                   "\" cell { x: 2 y: 1 } }\n",  // W1 south
                   "workstations { type: \"", std::string(1, types[1]),
                   "\" cell { x: 1 y: 2 } }\n",  // W2 east
                   "workstations { type: \"", std::string(1, types[0]),
                   "\" cell { x: 0 y: 1 } }\n",  // W3 north
                   items, extra));
}
constexpr int kWestWs = 0, kSouthWs = 1, kEastWs = 2, kNorthWs = 3;

// A 1x3 corridor: start (0,0), free (0,1), workstation A at (0,2) with one
// item to be processed once more at A.
constexpr char kCorridor[] =
    "rows: 1 cols: 3 start { x: 0 y: 0 } num_obstacles: 0\n"
    "workstations { type: \"A\" cell { x: 0 y: 2 } }\n"
    "items { start_workstation: 0 sequence: \"A\" }\n";

int Cell(const FactoryLayout& l, int x, int y) { return l.CellIndex(x, y); }

TEST(FactoryTest, InitialState) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, uint64_t{0});
  const FactoryState s = f.Initial();
  EXPECT_EQ(s.agent, Cell(l, 1, 1));
  EXPECT_EQ(s.carried, -1);
  EXPECT_EQ(s.t, 0);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(FactoryState::Progress(s.items[i]), 0);
    EXPECT_EQ(FactoryState::Location(s.items[i]), i);
  }
  EXPECT_FALSE(f.AllFinished(s));
}

TEST(FactoryTest, EachRewardOfTheLayoutIsPaid) {
  const FactoryLayout l =
      MustParse(absl::StrCat(kCorridor,
                             "rewards { move: -2 collision: -7 valid_action: "
                             "11 invalid_action: -3 }"));
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  EXPECT_EQ(f.Step(s, kPickUp).reward, -3);  // not adjacent
  EXPECT_EQ(f.Step(s, kNorth).reward, -7);   // off the grid
  EXPECT_EQ(f.Step(s, kEast).reward, -2);
  EXPECT_EQ(s.agent, 1);
  EXPECT_EQ(f.Step(s, kEast).reward, -7);  // into the workstation
  EXPECT_EQ(f.Step(s, kPickUp).reward, 11);
  const StepResult r = f.Step(s, kPlace);
  EXPECT_EQ(r.reward, 11);
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(r.done);
  EXPECT_EQ(s.t, 6);
}

TEST(FactoryTest, DefaultRewards) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  EXPECT_EQ(f.Step(s, kSouth).reward, -1);
  EXPECT_EQ(f.Step(s, kPickUp).reward, -50);
  EXPECT_EQ(f.Step(s, kPlace).reward, -50);
  s.agent = static_cast<uint8_t>(Cell(l, 1, 5));
  EXPECT_EQ(f.Step(s, kNorth).reward, -100);
  s.agent = static_cast<uint8_t>(Cell(l, 1, 4));
  EXPECT_EQ(f.Step(s, kNorth).reward, -1);  // onto (0, 4), next to W0
  EXPECT_EQ(f.Step(s, kPickUp).reward, 100);
}

struct CollisionCase {
  int x, y, action;
  const char* what;
};

TEST(FactoryTest, EveryKindOfCollisionLeavesTheAgentInPlace) {
  const FactoryLayout& l = DefaultLayout();
  const uint64_t obstacles = 1ULL << Cell(l, 1, 2);
  const Factory f(l, obstacles);
  const CollisionCase cases[] = {
      {0, 1, kNorth, "off the grid, north"},
      {1, 7, kEast, "off the grid, east"},
      {6, 1, kSouth, "off the grid, south"},
      {1, 0, kWest, "off the grid, west"},
      {1, 1, kEast, "into an obstacle"},
      {1, 5, kNorth, "into W0 from the south"},
      {3, 1, kWest, "into W1 from the east"},
      {2, 4, kSouth, "into W2 from the north"},
      {6, 3, kWest, "into W3 from the east"},
      {4, 7, kSouth, "into W4 from the north"},
  };
  for (const CollisionCase& c : cases) {
    FactoryState s = f.Initial();
    s.agent = static_cast<uint8_t>(Cell(l, c.x, c.y));
    const FactoryState before = s;
    const StepResult r = f.Step(s, c.action);
    EXPECT_EQ(r.reward, -100) << c.what;
    EXPECT_FALSE(r.done) << c.what;
    EXPECT_EQ(s.agent, before.agent) << c.what;
    EXPECT_EQ(s.items, before.items) << c.what;
    EXPECT_EQ(s.t, before.t + 1) << c.what;
  }
}

TEST(FactoryTest, MovesInEachDirection) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, uint64_t{0});
  const int expected[4][2] = {
      {1, 2}, {2, 3}, {3, 2}, {2, 1}};  // N E S W of (2,2)
  for (int a = 0; a < 4; ++a) {
    FactoryState s = f.Initial();
    s.agent = static_cast<uint8_t>(Cell(l, 2, 2));
    EXPECT_EQ(f.Step(s, a).reward, -1) << a;
    EXPECT_EQ(s.agent, Cell(l, expected[a][0], expected[a][1]))
        << "action " << kActionLetters[a];
  }
}

TEST(FactoryTest, PickUpTieOrderIsNorthEastSouthWest) {
  // Items on every side but north; all types A, so each place goes north.
  const FactoryLayout l =
      Cross("AAAA",
            "items { start_workstation: 0 sequence: \"A\" }\n"
            "items { start_workstation: 1 sequence: \"A\" }\n"
            "items { start_workstation: 2 sequence: \"A\" }\n");
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  const int order[] = {2, 1, 0};  // east (W2), south (W1), west (W0)
  for (int k = 0; k < 3; ++k) {
    ASSERT_EQ(f.Step(s, kPickUp).reward, 100);
    EXPECT_EQ(s.carried, order[k]) << k;
    const StepResult r = f.Step(s, kPlace);
    ASSERT_EQ(r.reward, 100);
    EXPECT_EQ(FactoryState::Location(s.items[order[k]]), kNorthWs);
    EXPECT_EQ(r.success, k == 2);
  }
  // North first: an item there beats the others.
  const FactoryLayout l2 =
      Cross("AAAA",
            "items { start_workstation: 0 sequence: \"A\" }\n"
            "items { start_workstation: 3 sequence: \"A\" }\n");
  const Factory f2(l2, uint64_t{0});
  FactoryState s2 = f2.Initial();
  ASSERT_EQ(f2.Step(s2, kPickUp).reward, 100);
  EXPECT_EQ(s2.carried, 1);
}

TEST(FactoryTest, PickUpTakesTheLowestItemIndexAtTheWorkstation) {
  const FactoryLayout l =
      Cross("AAAA",
            "items { start_workstation: 0 sequence: \"A\" }\n"
            "items { start_workstation: 3 sequence: \"A\" }\n"
            "items { start_workstation: 3 sequence: \"A\" }\n");
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  ASSERT_EQ(f.Step(s, kPickUp).reward, 100);
  EXPECT_EQ(s.carried, 1);
  ASSERT_EQ(f.Step(s, kPlace).reward, 100);  // item 1 finished at north
  ASSERT_EQ(f.Step(s, kPickUp).reward, 100);
  EXPECT_EQ(s.carried, 2);  // item 1 is finished, so item 2
  ASSERT_EQ(f.Step(s, kPlace).reward, 100);
  ASSERT_EQ(f.Step(s, kPickUp).reward, 100);
  EXPECT_EQ(s.carried, 0);  // north holds only finished items now
}

TEST(FactoryTest, PlaceTieOrderIsNorthEastSouthWest) {
  struct Case {
    const char* types;  // N E S W
    int expected_ws;
  };
  // The item starts north (type A) and needs a B next.
  const Case cases[] = {{"BBBB", kNorthWs},
                        {"ABBB", kEastWs},
                        {"ACBB", kSouthWs},
                        {"ACCB", kWestWs}};
  for (const Case& c : cases) {
    const FactoryLayout l =
        Cross(c.types, "items { start_workstation: 3 sequence: \"B\" }\n");
    const Factory f(l, uint64_t{0});
    FactoryState s = f.Initial();
    ASSERT_EQ(f.Step(s, kPickUp).reward, 100) << c.types;
    ASSERT_EQ(f.Step(s, kPlace).reward, 100) << c.types;
    EXPECT_EQ(FactoryState::Location(s.items[0]), c.expected_ws) << c.types;
    EXPECT_EQ(FactoryState::Progress(s.items[0]), 1);
  }
}

TEST(FactoryTest, ThreeStepItemIsCarriedThroughItsSequence) {
  // Types N=B, E=A, S=C, W=D; the item starts west and needs B, A, C.
  const FactoryLayout l =
      Cross("BACD",
            "items { start_workstation: 0 sequence: [\"B\", \"A\", \"C\"] }\n");
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  const int stations[] = {kNorthWs, kEastWs, kSouthWs};
  for (int k = 0; k < 3; ++k) {
    const StepResult pick = f.Step(s, kPickUp);
    ASSERT_EQ(pick.reward, 100) << k;
    EXPECT_EQ(s.carried, 0);
    EXPECT_FALSE(pick.done);
    EXPECT_EQ(f.Step(s, kPickUp).reward, -50) << "carrying already";
    const StepResult place = f.Step(s, kPlace);
    ASSERT_EQ(place.reward, 100) << k;
    EXPECT_EQ(s.carried, -1);
    EXPECT_EQ(FactoryState::Progress(s.items[0]), k + 1);
    EXPECT_EQ(FactoryState::Location(s.items[0]), stations[k]);
    EXPECT_EQ(place.success, k == 2);
    EXPECT_EQ(place.done, k == 2);
  }
  EXPECT_TRUE(f.AllFinished(s));
}

// A walk through the default layout exercising each pick-up/place validity
// rule; every step's reward, carried item and cell are checked.
TEST(FactoryTest, PickUpAndPlaceValidity) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  struct Expect {
    int action, reward, carried, x, y;
    const char* why;
  };
  const Expect walk[] = {
      {kPickUp, -50, -1, 1, 1, "not adjacent to any workstation"},
      {kPlace, -50, -1, 1, 1, "carrying nothing"},
      {kEast, -1, -1, 1, 2, ""},
      {kEast, -1, -1, 1, 3, ""},
      {kEast, -1, -1, 1, 4, ""},
      {kNorth, -1, -1, 0, 4, "next to W0 (east)"},
      {kPickUp, 100, 0, 0, 4, "I0 from W0"},
      {kPickUp, -50, 0, 0, 4, "carrying already"},
      {kPlace, -50, 0, 0, 4, "wrong type: I0 needs C, W0 is A"},
      {kSouth, -1, 0, 1, 4, ""},
      {kPlace, -50, 0, 1, 4, "not adjacent to a C"},
      {kSouth, -1, 0, 2, 4, "next to W2 (south)"},
      {kPlace, 100, -1, 2, 4, "I0 finished at W2"},
      {kNorth, -1, -1, 1, 4, ""},
      {kNorth, -1, -1, 0, 4, ""},
      {kPickUp, -50, -1, 0, 4, "nothing left at W0"},
      {kSouth, -1, -1, 1, 4, ""},
      {kSouth, -1, -1, 2, 4, ""},
      {kPickUp, 100, 2, 2, 4, "I2, not the finished I0"},
      {kPlace, -50, 2, 2, 4, "I2 needs B, W2 is C"},
      {kWest, -1, 2, 2, 3, ""},
      {kWest, -1, 2, 2, 2, ""},
      {kWest, -1, 2, 2, 1, ""},
      {kWest, -1, 2, 2, 0, "next to W1 (south)"},
      {kPlace, 100, -1, 2, 0, "I2 step 1 at W1 (B)"},
      {kPickUp, 100, 1, 2, 0, "lowest index at W1: I1 before I2"},
  };
  for (const Expect& e : walk) {
    const StepResult r = f.Step(s, e.action);
    EXPECT_EQ(r.reward, e.reward) << e.why << " at t=" << s.t;
    EXPECT_EQ(s.carried, e.carried) << e.why << " at t=" << s.t;
    EXPECT_EQ(s.agent, Cell(l, e.x, e.y)) << e.why << " at t=" << s.t;
    EXPECT_FALSE(r.done);
  }
  EXPECT_EQ(FactoryState::Progress(s.items[0]), 1);
  EXPECT_EQ(FactoryState::Location(s.items[0]), 2);
  EXPECT_EQ(FactoryState::Progress(s.items[2]), 1);
  EXPECT_EQ(FactoryState::Location(s.items[2]), 1);
}

TEST(FactoryTest, InvalidActionsChangeNothingButTime) {
  const FactoryLayout& l = DefaultLayout();
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  s.agent = static_cast<uint8_t>(Cell(l, 0, 4));
  ASSERT_EQ(f.Step(s, kPickUp).reward, 100);
  FactoryState before = s;
  ASSERT_EQ(f.Step(s, kPlace).reward, -50);
  before.t++;
  EXPECT_EQ(s, before);
  ASSERT_EQ(f.Step(s, kPickUp).reward, -50);
  before.t++;
  EXPECT_EQ(s, before);
}

TEST(FactoryTest, SuccessEndsTheEpisode) {
  const FactoryLayout l = MustParse(kCorridor);
  SmartFactoryEnv env(l, Scenario{});
  EXPECT_FALSE(env.Step(kEast).done);
  EXPECT_FALSE(env.Step(kPickUp).done);
  EXPECT_FALSE(env.done());
  const StepResult r = env.Step(kPlace);
  EXPECT_TRUE(r.done);
  EXPECT_TRUE(r.success);
  EXPECT_TRUE(env.done());
  env.Reset();
  EXPECT_FALSE(env.done());
  EXPECT_EQ(env.state(), env.factory().Initial());
}

TEST(FactoryTest, SuccessOnTheLastAllowedStepIsSuccess) {
  const FactoryLayout l = MustParse(absl::StrCat(kCorridor, "max_steps: 3"));
  const Factory f(l, uint64_t{0});
  FactoryState s = f.Initial();
  f.Step(s, kEast);
  f.Step(s, kPickUp);
  const StepResult r = f.Step(s, kPlace);
  EXPECT_TRUE(r.done);
  EXPECT_TRUE(r.success);
}

TEST(FactoryTest, MaxStepsTruncates) {
  const FactoryLayout& l = DefaultLayout();
  SmartFactoryEnv env(l, Scenario{});
  for (int t = 1; t < 150; ++t) {
    const StepResult r = env.Step(t % 2 == 0 ? kNorth : kSouth);
    ASSERT_FALSE(r.done) << t;
  }
  const StepResult r = env.Step(kPickUp);
  EXPECT_TRUE(r.done);
  EXPECT_FALSE(r.success);
  EXPECT_TRUE(env.done());
  EXPECT_EQ(env.state().t, 150);

  const FactoryLayout short_layout =
      MustParse(absl::StrCat(kCorridor, "max_steps: 2"));
  const Factory f(short_layout, uint64_t{0});
  FactoryState s = f.Initial();
  EXPECT_FALSE(f.Step(s, kEast).done);
  const StepResult last = f.Step(s, kPickUp);  // valid, but time is up
  EXPECT_EQ(last.reward, 100);
  EXPECT_TRUE(last.done);
  EXPECT_FALSE(last.success);
}

TEST(FactoryDeathTest, StepAfterTheEndAborts) {
  const FactoryLayout l = MustParse(absl::StrCat(kCorridor, "max_steps: 1"));
  SmartFactoryEnv env(l, Scenario{});
  env.Step(kEast);
  ASSERT_TRUE(env.done());
  EXPECT_DEATH(env.Step(kEast), "Step after the episode ended");
}

TEST(FactoryTest, SetStateRecomputesDone) {
  const FactoryLayout& l = DefaultLayout();
  SmartFactoryEnv env(l, Scenario{});
  FactoryState s = env.factory().Initial();
  s.t = 150;
  env.set_state(s);
  EXPECT_TRUE(env.done());
  s.t = 10;
  env.set_state(s);
  EXPECT_FALSE(env.done());
}

// --- Observation ---------------------------------------------------------

class ObservationTest : public ::testing::Test {
 protected:
  ObservationTest()
      : l_(DefaultLayout()),
        scenario_(*ParseScenario(l_, "2,6;4,4;5,1;6,6")),
        env_(l_, scenario_),
        obs_(env_.observation_size(), -1.0f) {}

  float At(int plane, int x, int y) {
    return obs_[plane * 56 + l_.CellIndex(x, y)];
  }
  float Sum(int plane) {
    float s = 0;
    for (int c = 0; c < 56; ++c) s += obs_[plane * 56 + c];
    return s;
  }
  void Observe() { env_.WriteObservation(absl::MakeSpan(obs_)); }
  void Run(const std::string& actions) {
    for (char a : actions) {
      ASSERT_NE(env_.Step(static_cast<int>(std::string(kActionLetters).find(a)))
                    .reward,
                -100)
          << a;
    }
    Observe();
  }

  const FactoryLayout& l_;
  Scenario scenario_;
  SmartFactoryEnv env_;
  std::vector<float> obs_;
};

TEST_F(ObservationTest, Shape) {
  EXPECT_EQ(env_.observation_shape(), (std::array<int, 3>{5, 7, 8}));
  EXPECT_EQ(env_.observation_size(), 280);
  EXPECT_EQ(env_.num_actions(), 6);
}

TEST_F(ObservationTest, InitialPlanes) {
  Observe();
  // Plane 1: the agent, one-hot.
  EXPECT_EQ(Sum(0), 1);
  EXPECT_EQ(At(0, 1, 1), 1);
  // Plane 2: the obstacles.
  EXPECT_EQ(Sum(1), 4);
  for (auto [x, y] : {std::pair{2, 6}, {4, 4}, {5, 1}, {6, 6}})
    EXPECT_EQ(At(1, x, y), 1);
  // Plane 3: the workstations.
  EXPECT_EQ(Sum(2), 5);
  for (int w = 0; w < 5; ++w) EXPECT_EQ(obs_[2 * 56 + l_.ws_cell[w]], 1) << w;
  // Plane 4: one item to pick at each workstation.
  EXPECT_EQ(Sum(3), 5);
  for (int w = 0; w < 5; ++w) EXPECT_EQ(obs_[3 * 56 + l_.ws_cell[w]], 1) << w;
  // Plane 5: zero, nothing carried.
  EXPECT_EQ(Sum(4), 0);
  for (float v : obs_) EXPECT_TRUE(v == 0 || v == 1);
}

TEST_F(ObservationTest, PlanesFollowTheItems) {
  Run("EEEN");
  EXPECT_EQ(At(0, 0, 4), 1);
  EXPECT_EQ(At(0, 1, 1), 0);
  Run("P");  // carrying I0, which needs C: only W2 (3, 4)
  EXPECT_EQ(At(3, 0, 5), 0) << "the carried item is not counted";
  EXPECT_EQ(Sum(3), 4);
  EXPECT_EQ(Sum(4), 1);
  EXPECT_EQ(At(4, 3, 4), 1);
  Run("SSD");  // I0 finished at W2, next to I2
  EXPECT_EQ(At(3, 3, 4), 1) << "a finished item is not counted";
  EXPECT_EQ(Sum(4), 0);
  Run("P");  // carrying I2, which needs B: W1 (3, 0) and W4 (5, 7)
  EXPECT_EQ(At(3, 3, 4), 0);
  EXPECT_EQ(Sum(4), 2);
  EXPECT_EQ(At(4, 3, 0), 1);
  EXPECT_EQ(At(4, 5, 7), 1);
  Run("WWWWD");  // I2 placed at W1, where I1 sits: two items to pick there
  EXPECT_EQ(At(3, 3, 0), 2);
  EXPECT_EQ(Sum(3), 4);
  EXPECT_EQ(Sum(4), 0);
  Run("P");  // I1 (lowest index) picked: one left; I1 needs A: W0 and W3
  EXPECT_EQ(At(3, 3, 0), 1);
  EXPECT_EQ(At(4, 0, 5), 1);
  EXPECT_EQ(At(4, 6, 2), 1);
  EXPECT_EQ(Sum(4), 2);
  // Planes 2 and 3 never change.
  EXPECT_EQ(Sum(1), 4);
  EXPECT_EQ(Sum(2), 5);
}

// --- Conformance of the Environment interface ----------------------------

// The observation computed from the state by the definition of SPEC.
std::vector<float> ReferenceObservation(const FactoryLayout& l,
                                        uint64_t obstacles,
                                        const FactoryState& s) {
  const int n = l.num_cells;
  std::vector<float> o(5 * n, 0.0f);
  o[s.agent] = 1;
  for (int c = 0; c < n; ++c) {
    if ((obstacles >> c) & 1) o[n + c] = 1;
    const int w = l.ws_at[c];
    if (w < 0) continue;
    o[2 * n + c] = 1;
    for (int i = 0; i < l.num_items; ++i) {
      if (i != s.carried && FactoryState::Location(s.items[i]) == w &&
          FactoryState::Progress(s.items[i]) < l.item_length[i]) {
        o[3 * n + c] += 1;
      }
    }
    if (s.carried >= 0 &&
        l.ws_type[w] == l.item_sequence[s.carried][FactoryState::Progress(
                            s.items[s.carried])]) {
      o[4 * n + c] = 1;
    }
  }
  return o;
}

// Checks one transition against the rules; returns false on the first failure.
void CheckTransition(const Factory& f, const FactoryState& before, int action,
                     const StepResult& r, const FactoryState& after) {
  const FactoryLayout& l = f.layout();
  ASSERT_EQ(after.t, before.t + 1);
  const std::set<float> allowed = {
      static_cast<float>(l.reward_move), static_cast<float>(l.reward_collision),
      static_cast<float>(l.reward_valid), static_cast<float>(l.reward_invalid)};
  ASSERT_TRUE(allowed.count(r.reward)) << r.reward;
  FactoryState unchanged = before;
  unchanged.t = after.t;
  if (action < kPickUp) {
    const int n = l.neighbour[before.agent][action];
    const bool open = n >= 0 && !((f.blocked() >> n) & 1);
    ASSERT_EQ(r.reward, open ? l.reward_move : l.reward_collision);
    if (open) unchanged.agent = static_cast<uint8_t>(n);
    ASSERT_EQ(after, unchanged);
  } else if (r.reward == l.reward_invalid) {
    ASSERT_EQ(after, unchanged);
  } else {
    ASSERT_EQ(r.reward, l.reward_valid);
    ASSERT_EQ(after.agent, before.agent);
    if (action == kPickUp) {
      ASSERT_EQ(before.carried, -1);
      ASSERT_GE(after.carried, 0);
      ASSERT_EQ(after.items, before.items);
      const uint8_t item = after.items[after.carried];
      ASSERT_LT(FactoryState::Progress(item), l.item_length[after.carried]);
      ASSERT_TRUE((l.ws_adjacent[FactoryState::Location(item)] >> after.agent) &
                  1);
    } else {
      ASSERT_GE(before.carried, 0);
      ASSERT_EQ(after.carried, -1);
      const int i = before.carried;
      ASSERT_EQ(FactoryState::Progress(after.items[i]),
                FactoryState::Progress(before.items[i]) + 1);
      const int w = FactoryState::Location(after.items[i]);
      ASSERT_TRUE((l.ws_adjacent[w] >> after.agent) & 1);
      for (int j = 0; j < l.num_items; ++j) {
        if (j != i) {
          ASSERT_EQ(after.items[j], before.items[j]);
        }
      }
    }
  }
}

void CheckState(const Factory& f, const FactoryState& s) {
  const FactoryLayout& l = f.layout();
  ASSERT_LT(s.agent, l.num_cells);
  ASSERT_FALSE((f.blocked() >> s.agent) & 1) << "agent on a blocked cell";
  ASSERT_GE(s.carried, -1);
  ASSERT_LT(s.carried, l.num_items);
  ASSERT_LE(s.t, l.max_steps);
  for (int i = 0; i < l.num_items; ++i) {
    const int p = FactoryState::Progress(s.items[i]);
    const int w = FactoryState::Location(s.items[i]);
    ASSERT_LE(p, l.item_length[i]);
    ASSERT_LT(w, l.num_workstations);
    if (p == 0) {
      ASSERT_EQ(w, l.item_start[i]);
    } else {
      ASSERT_EQ(l.ws_type[w], l.item_sequence[i][p - 1]) << "item " << i;
    }
    if (i == s.carried) {
      ASSERT_LT(p, l.item_length[i]);
    }
  }
}

TEST(EnvironmentConformanceTest, RandomRolloutsKeepEveryInvariant) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  Solver solver(l);
  Rng rng = Rng::Derive(1, "conformance");
  int64_t steps = 0, successes = 0, episodes = 0;
  for (int sc = 0; sc < 60; ++sc) {
    const Scenario scenario = space.Sample(rng);
    auto sol = solver.Solve(scenario);
    ASSERT_TRUE(sol.ok()) << sol.status();
    SmartFactoryEnv env(l, scenario);
    Environment& e = env;
    const Factory& f = env.factory();
    std::vector<float> obs(e.observation_size());
    for (int ep = 0; ep < 6; ++ep) {
      e.Reset();
      // 0: uniform actions; 1: mostly pick-up/place; 2: the optimal plan with
      // random detours.
      const int kind = ep % 3;
      size_t next_plan = 0;
      int score = 0;
      bool done = false;
      while (!done) {
        int action;
        if (kind == 0) {
          action = static_cast<int>(rng.Uniform(kNumActions));
        } else if (kind == 1) {
          action = rng.Bernoulli(0.4)
                       ? kPickUp + static_cast<int>(rng.Uniform(2))
                       : static_cast<int>(rng.Uniform(4));
        } else if (next_plan < sol->plan.size() && !rng.Bernoulli(0.02)) {
          action = sol->plan[next_plan++];
        } else {
          action = static_cast<int>(rng.Uniform(kNumActions));
        }
        const FactoryState before = env.state();
        const StepResult r = e.Step(action);
        const FactoryState& after = env.state();
        ++steps;
        score += static_cast<int>(r.reward);
        CheckTransition(f, before, action, r, after);
        CheckState(f, after);
        ASSERT_EQ(r.success, f.AllFinished(after));
        ASSERT_EQ(r.done, r.success || after.t == l.max_steps);
        ASSERT_EQ(e.done(), r.done);
        e.WriteObservation(absl::MakeSpan(obs));
        ASSERT_EQ(obs, ReferenceObservation(l, f.obstacles(), after))
            << "t=" << after.t;
        if (HasFatalFailure()) return;
        done = r.done;
        if (r.success) ++successes;
      }
      ++episodes;
      // No episode beats the exact optimum.
      ASSERT_LE(score, sol->score);
    }
  }
  EXPECT_EQ(episodes, 360);
  EXPECT_GT(steps, 30000);
  EXPECT_GT(successes, 20)
      << "the plan-following episodes should mostly succeed";
}

TEST(EnvironmentConformanceTest, OptimalPlanSucceedsExactlyAtItsLastAction) {
  const FactoryLayout& l = DefaultLayout();
  ScenarioSpace space(l);
  Solver solver(l);
  Rng rng = Rng::Derive(2, "conformance-plan");
  for (int sc = 0; sc < 200; ++sc) {
    const Scenario scenario = space.Sample(rng);
    auto sol = solver.Solve(scenario);
    ASSERT_TRUE(sol.ok());
    SmartFactoryEnv env(l, scenario);
    int score = 0;
    for (size_t k = 0; k < sol->plan.size(); ++k) {
      const StepResult r = env.Step(sol->plan[k]);
      score += static_cast<int>(r.reward);
      ASSERT_EQ(r.done, k + 1 == sol->plan.size())
          << FormatScenario(l, scenario);
      ASSERT_EQ(r.success, r.done);
    }
    EXPECT_EQ(score, sol->score);
  }
}

}  // namespace
}  // namespace scoe
