// Fuzzes scoe.LearnerState binaries (learner checkpoints, training units and
// their results) through DqnLearner::FromState. Invariants: a refusal is
// InvalidArgument with a message; an accepted state saves back to a state
// that restores to the same bytes, and the restored learner can train an
// episode (drawing minibatches from the restored replay buffer) and save
// again. Run with a malloc limit: a small corrupt state must not make the
// reader allocate without bound.
#include <cstddef>
#include <cstdint>
#include <string>

#include "common/base/rng.h"
#include "common/domain/scenario.h"
#include "common/learner/dqn.h"
#include "tests/fuzz/fuzz_check.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace scoe;
  LearnerState state;
  if (!state.ParseFromArray(data, static_cast<int>(size))) return 0;
  auto l = DqnLearner::FromState(state);
  if (!l.ok()) {
    fuzz::ExpectRefusal(l.status(), {absl::StatusCode::kInvalidArgument});
    return 0;
  }
  LearnerState saved;
  (*l)->SaveState(&saved);
  auto restored = DqnLearner::FromState(saved);
  FUZZ_CHECK(restored.ok());
  LearnerState again;
  (*restored)->SaveState(&again);
  std::string a, b;
  FUZZ_CHECK(saved.SerializeToString(&a) && again.SerializeToString(&b));
  FUZZ_CHECK(a == b);

  const ScenarioSpace space((*restored)->layout());
  Rng rng(size);
  const TrainEpisodeResult r = (*restored)->TrainEpisode(space.Sample(rng));
  FUZZ_CHECK(r.steps >= 1 && r.steps <= (*restored)->layout().max_steps);
  (*restored)->SaveState(&again);
  FUZZ_CHECK(DqnLearner::FromState(again).ok());
  return 0;
}
