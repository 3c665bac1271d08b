// Driving a Coordinator by hand in tests: create it or fail the test, run
// one of its units in-process (UnitRunner::Run) or fail the test, and a
// finished job's outcome, to compare two ways of running it.
#ifndef SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_
#define SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_

#include <memory>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/evolution/coordinator.h"
#include "common/runner/unit_runner.h"
#include "gtest/gtest.h"
#include "proto/job.pb.h"

namespace scoe::testing {

inline std::unique_ptr<Coordinator> MustCreateCoordinator(const JobSpec& spec) {
  auto c = Coordinator::Create(spec);
  EXPECT_TRUE(c.ok()) << c.status();
  return c.ok() ? std::move(*c) : nullptr;
}

inline UnitResult MustRun(UnitRunner& runner, const WorkUnit& unit,
                          const Model& model) {
  absl::StatusOr<UnitResult> r = runner.Run(unit, model);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? std::move(*r) : UnitResult();
}

// The job's outcome apart from wall-clock time: every curve figure, the
// hardest scenarios, the training returns, model and learner.
inline std::string Outcome(const Coordinator& c) {
  std::string out;
  for (CurvePoint p : c.curve()) {
    p.clear_train_seconds();
    p.clear_whole_space_seconds();
    absl::StrAppend(&out, p.SerializeAsString(), "|");
  }
  for (const ScoredScenario& h : c.hardest())
    absl::StrAppend(&out, h.SerializeAsString(), "|");
  for (const EpisodeSummary& e : c.train_episodes())
    absl::StrAppend(&out, e.SerializeAsString(), "|");
  return absl::StrCat(out, c.model().SerializeAsString(),
                      c.learner().SerializeAsString());
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_
