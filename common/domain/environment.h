// A small interface for one episode of a domain: reset, observe, step. The
// smart factory implements it (SmartFactoryEnv) and the domain's conformance
// tests and benchmarks drive it through it. What it is not, today: the seam
// of the rest of the system. The learner, the evaluator, the coordinator and
// certify take the factory's types (FactoryLayout, Scenario, the compact
// FactoryState in the replay buffer, the solver's optimum), so a second
// domain would need those to be abstracted too; that is future work
// (docs/domain.md, "The domain seam"). Environments know nothing of threads;
// one instance is used by one thread at a time.
#ifndef SCOE_COMMON_DOMAIN_ENVIRONMENT_H_
#define SCOE_COMMON_DOMAIN_ENVIRONMENT_H_

#include <array>

#include "absl/types/span.h"

namespace scoe {

struct StepResult {
  float reward = 0;
  bool done = false;     // the episode ended with this step
  bool success = false;  // ... and it ended because the task is finished
};

class Environment {
 public:
  virtual ~Environment() = default;
  virtual int num_actions() const = 0;
  // Observation planes as {channels, height, width}, written channel-major.
  virtual std::array<int, 3> observation_shape() const = 0;
  int observation_size() const {
    const auto s = observation_shape();
    return s[0] * s[1] * s[2];
  }
  virtual void Reset() = 0;
  // Applies `action` in [0, num_actions()); must not be called once done().
  virtual StepResult Step(int action) = 0;
  virtual bool done() const = 0;
  // Writes the current observation into `out` (observation_size() floats).
  virtual void WriteObservation(absl::Span<float> out) const = 0;
};

}  // namespace scoe

#endif  // SCOE_COMMON_DOMAIN_ENVIRONMENT_H_
