// A tiny job on the small layout (48 valid scenarios) and the loop that
// drives its coordinator unit by unit in this process, for the tests of the
// phases that follow a snapshot (certify, audit).
#ifndef SCOE_TESTS_TESTING_SMALL_JOB_H_
#define SCOE_TESTS_TESTING_SMALL_JOB_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/evolution/coordinator.h"
#include "common/runner/unit_runner.h"
#include "google/protobuf/text_format.h"
#include "gtest/gtest.h"
#include "tests/testing/coordinator_driving.h"
#include "tests/testing/small_layout.h"

namespace scoe {

// mu 4, G 2, snapshots every 4 of 12 episodes on the small layout, a tiny
// network; `extra` (a JobSpec textproto) is merged over it.
inline JobSpec SmallJob(const std::string& mode, const std::string& extra) {
  JobSpec s;
  const std::string text = absl::StrCat(
      "mode: '", mode,
      "' seed: 3 episodes: 12 eval_unit_size: 6 "
      "ga { mu: 4 generations: 2 tournament: 2 migration_rate: 0.5 } "
      "eval { snapshot_every: 4 test_count: 20 hardest_count: 3 "
      "certify_unit_size: 5 } "
      "dqn { network { conv_layers: 1 filters: 8 padding: 'same' "
      "dense_units: 16 } replay_capacity: 2000 warmup: 20 train_every: 1 "
      "learning_rate: 0.01 batch_size: 8 "
      "target_sync: 50 } layout { ",
      kSmallLayout, " }");
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(text, &s)) << text;
  JobSpec more;
  EXPECT_TRUE(google::protobuf::TextFormat::ParseFromString(extra, &more))
      << extra;
  s.MergeFrom(more);
  return s;
}

// Completes the units of `c` batch by batch until it is done (or `batches`
// batches were run); `seen` gets the phase name of each batch.
inline void Drive(Coordinator& c, std::vector<std::string>* seen = nullptr,
                  int batches = 1 << 30) {
  UnitRunner runner;
  for (int b = 0; b < batches && !c.done(); ++b) {
    const std::vector<WorkUnit> units = c.TakeUnits();
    ASSERT_FALSE(units.empty()) << c.status();
    if (seen) seen->push_back(Coordinator::PhaseName(c.phase()));
    const Model model = c.model();
    for (const WorkUnit& u : units) {
      ASSERT_TRUE(c.Complete(testing::MustRun(runner, u, model)).ok());
    }
  }
}

// Runs `spec` for `batches` batches, which must leave it in `phase`;
// completes `completed` of that phase's units, saves a checkpoint, passes it
// through its wire bytes and restores it: the restored coordinator, driven
// to the end (null, with a test failure, if any step fails).
inline std::unique_ptr<Coordinator> FinishAfterARestore(
    const JobSpec& spec, int batches, Coordinator::Phase phase, int completed) {
  auto c = testing::MustCreateCoordinator(spec);
  if (c == nullptr) return nullptr;
  Drive(*c, nullptr, batches);
  EXPECT_EQ(c->phase(), phase);
  const std::vector<WorkUnit> units = c->TakeUnits();
  EXPECT_GE(static_cast<int>(units.size()), completed + 1);
  UnitRunner runner;
  for (int k = 0; k < completed && k < static_cast<int>(units.size()); ++k) {
    EXPECT_TRUE(
        c->Complete(testing::MustRun(runner, units[k], c->model())).ok());
  }
  JobCheckpoint cp, wire;
  c->Save(&cp);
  c.reset();
  EXPECT_TRUE(wire.ParseFromString(cp.SerializeAsString()));
  EXPECT_EQ(wire.phase(), static_cast<int>(phase));
  auto restored = Coordinator::Restore(wire);
  EXPECT_TRUE(restored.ok()) << restored.status();
  if (!restored.ok()) return nullptr;
  Drive(**restored);
  EXPECT_TRUE((*restored)->done());
  return std::move(*restored);
}

}  // namespace scoe

#endif  // SCOE_TESTS_TESTING_SMALL_JOB_H_
