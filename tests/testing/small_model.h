// A model of the small layout (tests/testing/small_layout.h) that succeeds on
// some of its 48 scenarios and fails on others: the `fast` learner with the
// small network, trained briefly as `scoe train --preset fast --seed 3`
// would. gtest-free: a fixture error aborts with the status.
#ifndef SCOE_TESTS_TESTING_SMALL_MODEL_H_
#define SCOE_TESTS_TESTING_SMALL_MODEL_H_

#include <cstdio>
#include <cstdlib>

#include "absl/status/status.h"
#include "common/base/rng.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "tests/testing/small_layout.h"

namespace scoe::testing {

inline void MustOk(const absl::Status& s, const char* what) {
  if (s.ok()) return;
  std::fprintf(stderr, "%s: %s\n", what, s.ToString().c_str());
  std::abort();
}

inline FactoryLayout SmallFactoryLayout() {
  Layout proto;
  MustOk(ParseTextProto(kSmallLayout, "kSmallLayout", &proto), "layout");
  auto l = LayoutFromProto(proto);
  MustOk(l.status(), "layout");
  return *std::move(l);
}

// `episodes` training episodes on random valid scenarios, the weights
// exported at model version `version`.
inline Model BrieflyTrainedSmallModel(int episodes, int64_t version = 0) {
  const FactoryLayout l = SmallFactoryLayout();
  auto config = DqnPreset("fast");
  MustOk(config.status(), "DqnPreset");
  DqnConfig overrides;
  MustOk(ParseTextProto(kSmallFastOverrides, "overrides", &overrides),
         "overrides");
  config->MergeFrom(overrides);
  auto learner = DqnLearner::Create(*config, l, 3);
  MustOk(learner.status(), "DqnLearner::Create");
  ScenarioSpace space(l);
  Rng rng = Rng::Derive(3, "train-scenarios");
  for (int i = 0; i < episodes; ++i)
    (*learner)->TrainEpisode(space.Sample(rng));
  (*learner)->set_model_version(version);
  Model m = (*learner)->ExportModel();
  m.set_version(version);
  return m;
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_SMALL_MODEL_H_
