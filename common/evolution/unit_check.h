// The checks a completed unit's result must pass before a job accepts it: a
// pure function of the unit as issued, the result as received and the
// layout, so the Coordinator, a test and a fuzz target call the same code.
// A result that passes is consistent with its unit (one outcome per
// scenario, the score terms the unit asked for, a learner state of the
// unit's network that trained exactly the unit's episodes) and possible in
// the layout (scores and steps within their bounds, a failure lasting
// max_steps); it says nothing of whether the numbers are the right ones,
// which the numerics fingerprint and determinism tests cover.
#ifndef SCOE_COMMON_EVOLUTION_UNIT_CHECK_H_
#define SCOE_COMMON_EVOLUTION_UNIT_CHECK_H_

#include "absl/status/status.h"
#include "common/domain/layout.h"
#include "proto/job.pb.h"

namespace scoe {

// OK, or InvalidArgument naming the unit, what is wrong and what is allowed.
absl::Status CheckUnitResult(const WorkUnit& unit, const UnitResult& result,
                             const FactoryLayout& layout);
// The same for a training unit issued without its learner state (the server
// sends the job's shared one alongside): `learner` is the state the unit
// continues, in place of unit.train().learner().
absl::Status CheckUnitResult(const WorkUnit& unit, const LearnerState& learner,
                             const UnitResult& result,
                             const FactoryLayout& layout);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_UNIT_CHECK_H_
