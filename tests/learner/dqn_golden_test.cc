// Golden test: short `standard` and `paper` training runs on the default
// layout must give the same model bytes as before the learner options of
// issue 9 existed (every option off). A deliberate change of the arithmetic
// itself may update the constants; say so in the commit. Last updated for
// the fixed-order kernels of issue 11, whose bytes are the same on the
// AVX-512, AVX2 and plain paths (checked with SCOE_NN_KERNELS).
#include <cstdint>
#include <cstdio>
#include <string>

#include "common/domain/layout.h"
#include "common/domain/scenario.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "gtest/gtest.h"
#include "tests/testing/golden_hash.h"

namespace scoe {
namespace {

// 14 episodes from seed 5: about 2,000 actions, so a few hundred gradient
// steps after the 1,000-transition warm-up, one target copy at most.
uint64_t ModelHash(const std::string& preset, bool parallel) {
  auto config = DqnPreset(preset);
  EXPECT_TRUE(config.ok()) << config.status();
  auto learner = DqnLearner::Create(*config, DefaultLayout(), 5);
  EXPECT_TRUE(learner.ok()) << learner.status();
  (*learner)->set_parallel(parallel);
  ScenarioSpace space(DefaultLayout());
  Rng rng = Rng::Derive(5, "golden-scenarios");
  for (int e = 0; e < 14; ++e) (*learner)->TrainEpisode(space.Sample(rng));
  EXPECT_GT((*learner)->gradient_steps(), 100);
  const uint64_t h = GoldenHash((*learner)->ExportModel().SerializeAsString());
  std::printf("[ info ] %s: %llu gradient steps, model hash 0x%016llx\n",
              preset.c_str(),
              static_cast<unsigned long long>((*learner)->gradient_steps()),
              static_cast<unsigned long long>(h));
  return h;
}

TEST(DqnGoldenTest, StandardModelBytesUnchanged) {
  EXPECT_EQ(ModelHash("standard", false), 0xbfa6b4e13ae578ffull);
}

TEST(DqnGoldenTest, PaperModelBytesUnchanged) {
  EXPECT_EQ(ModelHash("paper", true), 0x9fa9cd182a0aa2c7ull);
}

}  // namespace
}  // namespace scoe
