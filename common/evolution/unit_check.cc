#include "common/evolution/unit_check.h"

#include <cmath>
#include <cstdint>

#include "absl/strings/str_cat.h"
#include "common/evolution/fitness.h"

namespace scoe {
namespace {

absl::Status CheckEval(int64_t id, const EvalUnit& e, const EvalResult& er,
                       const FactoryLayout& layout) {
  const int n = e.scenarios_size();
  if (er.outcomes_size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("unit ", id, ": ", er.outcomes_size(), " outcomes for ", n,
                     " scenarios"));
  }
  const ScoreBounds bounds = ScoreBoundsOf(layout);
  for (int i = 0; i < n; ++i) {
    const EpisodeSummary& o = er.outcomes(i);
    if (o.steps() < 1 || o.steps() > layout.max_steps ||
        o.score() > bounds.hi || o.score() < bounds.lo ||
        (!o.success() && o.steps() != layout.max_steps)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", id, ": outcome ", i, " (score ", o.score(), ", steps ",
          o.steps(), ", success ", o.success(), ") is impossible (score in ",
          bounds.lo, "..", bounds.hi, ", steps 1..", layout.max_steps,
          ", a failure lasts max_steps)"));
    }
  }
  if ((e.rollouts() > 0 ? er.rollout_successes_size() != n
                        : er.rollout_successes_size() != 0) ||
      (e.value_terms()
           ? er.pvl_size() != n || er.mean_value_size() != n ||
                 er.greedy_return_size() != n
           : er.pvl_size() + er.mean_value_size() + er.greedy_return_size() !=
                 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unit ", id, ": the score terms (", er.rollout_successes_size(),
        " rollout counts, ", er.pvl_size(), " pvl) do not match the unit's ", n,
        " scenarios and its request"));
  }
  for (int i = 0; i < er.rollout_successes_size(); ++i) {
    if (er.rollout_successes(i) < 0 || er.rollout_successes(i) > e.rollouts()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", id, ": rollout_successes ", i, " is ",
          er.rollout_successes(i), " (allowed 0..", e.rollouts(), ")"));
    }
  }
  for (int i = 0; i < er.pvl_size(); ++i) {
    if (!(er.pvl(i) >= 0) || !std::isfinite(er.pvl(i)) ||
        !std::isfinite(er.mean_value(i)) ||
        !std::isfinite(er.greedy_return(i))) {
      return absl::InvalidArgumentError(
          absl::StrCat("unit ", id, ": value terms of scenario ", i,
                       " are not finite (or pvl is negative)"));
    }
  }
  return absl::OkStatus();
}

absl::Status CheckTrain(int64_t id, const TrainUnit& t, const LearnerState& in,
                        const TrainResult& r) {
  const LearnerState& l = r.learner();
  if (r.episodes_size() != t.scenarios_size() ||
      l.episodes() != in.episodes() + t.scenarios_size() ||
      l.online_size() != in.online_size() ||
      l.target_size() != in.online_size() ||
      l.adam_m_size() != in.online_size() ||
      l.adam_v_size() != in.online_size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unit ", id, ": the learner state does not match the unit (",
        r.episodes_size(), " episodes reported for ", t.scenarios_size(),
        ", learner episodes ", l.episodes(), ", expected ",
        in.episodes() + t.scenarios_size(), ")"));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status CheckUnitResult(const WorkUnit& unit, const UnitResult& result,
                             const FactoryLayout& layout) {
  return CheckUnitResult(unit, unit.train().learner(), result, layout);
}

absl::Status CheckUnitResult(const WorkUnit& unit, const LearnerState& learner,
                             const UnitResult& result,
                             const FactoryLayout& layout) {
  const int64_t id = result.unit_id();
  if (unit.has_eval()) {
    if (!result.has_eval()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unit ", id, " is an evaluation unit; the result is not"));
    }
    return CheckEval(id, unit.eval(), result.eval(), layout);
  }
  if (!result.has_train()) {
    return absl::InvalidArgumentError(
        absl::StrCat("unit ", id, " is a training unit; the result is not"));
  }
  return CheckTrain(id, unit.train(), learner, result.train());
}

}  // namespace scoe
