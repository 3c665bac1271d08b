// Driving a Coordinator by hand in tests: create it or fail the test, and run
// one of its units in-process (UnitRunner::Run) or fail the test.
#ifndef SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_
#define SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_

#include <memory>
#include <utility>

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

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_COORDINATOR_DRIVING_H_
