// The unit runner (common/runner/unit_runner.h), what a worker does with a
// unit: its network cache must not confuse the models of two jobs.
#include "common/runner/unit_runner.h"

#include "common/domain/layout.h"
#include "common/eval/evaluation.h"
#include "common/learner/dqn.h"
#include "gtest/gtest.h"

namespace scoe {
namespace {

// Model versions repeat across jobs: a runner that evaluated one job's
// version 0 must not reuse that network for another job's version 0.
TEST(UnitRunnerCacheTest, SameVersionOtherWeightsIsNotReused) {
  const FactoryLayout& l = DefaultLayout();
  auto a = DqnLearner::Create(DqnConfig(), l, 1);
  auto b = DqnLearner::Create(DqnConfig(), l, 2);
  ASSERT_TRUE(a.ok() && b.ok());
  const Model ma = (*a)->ExportModel(), mb = (*b)->ExportModel();
  ASSERT_EQ(ma.version(), mb.version());
  EvalUnit unit;
  unit.set_model_version(ma.version());
  for (uint64_t m : TestSet(l, 3, 64)) unit.add_scenarios(m);
  UnitRunner shared, fresh;
  auto ra = shared.RunEval(unit, ma);
  auto rb = shared.RunEval(unit, mb);
  auto rb_fresh = fresh.RunEval(unit, mb);
  ASSERT_TRUE(ra.ok() && rb.ok() && rb_fresh.ok());
  EXPECT_NE(ra->SerializeAsString(), rb_fresh->SerializeAsString())
      << "the two models must play differently for this test to mean anything";
  EXPECT_EQ(rb->SerializeAsString(), rb_fresh->SerializeAsString());
}

}  // namespace
}  // namespace scoe
