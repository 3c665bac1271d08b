// A small layout and a small learner for the certification tests: few enough
// valid scenarios (48) that a naive per-scenario loop is instant, and a
// learner that succeeds on some of them after a few hundred episodes.
#ifndef SCOE_TESTS_TESTING_SMALL_LAYOUT_H_
#define SCOE_TESTS_TESTING_SMALL_LAYOUT_H_

namespace scoe {

// 3x5, two obstacles, two items over three workstations; with max_steps 12
// some valid scenarios have no plan that fits.
inline constexpr char kSmallLayout[] =
    "rows: 3 cols: 5 start { x: 1 y: 1 } num_obstacles: 2 max_steps: 30\n"
    "workstations { type: 'A' cell { x: 0 y: 0 } }\n"
    "workstations { type: 'B' cell { x: 2 y: 4 } }\n"
    "workstations { type: 'B' cell { x: 0 y: 3 } }\n"
    "items { start_workstation: 0 sequence: 'B' }\n"
    "items { start_workstation: 1 sequence: 'A' }\n";

// DqnConfig fields over the `fast` preset: a small network.
inline constexpr char kSmallFastOverrides[] =
    "network { conv_layers: 1 filters: 16 padding: 'same' dense_units: 32 }\n"
    "epsilon_decay_actions: 3000 warmup: 200\n";

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_SMALL_LAYOUT_H_
