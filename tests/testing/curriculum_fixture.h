// Driving one curriculum through its interface (common/evolution/
// curriculum.h) without a Coordinator: a JobState for a resolved spec with
// the job's streams as Coordinator::Create draws them, and answers to a
// phase's evaluation units made up by the test (a score per level), so a
// test decides what the curriculum sees.
#ifndef SCOE_TESTS_TESTING_CURRICULUM_FIXTURE_H_
#define SCOE_TESTS_TESTING_CURRICULUM_FIXTURE_H_

#include <functional>
#include <memory>
#include <utility>

#include "common/domain/layout.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/fitness.h"
#include "common/evolution/job_spec.h"
#include "common/evolution/job_state.h"
#include "gtest/gtest.h"

namespace scoe::testing {

// Both null (and a test failure) when the spec does not resolve.
struct CurriculumUnderTest {
  std::unique_ptr<JobState> job;
  std::unique_ptr<LevelCurriculum> curriculum;
};

inline CurriculumUnderTest MakeCurriculumUnderTest(const JobSpec& in) {
  CurriculumUnderTest out;
  auto spec = ResolveJobSpec(in);
  EXPECT_TRUE(spec.ok()) << spec.status();
  if (!spec.ok()) return out;
  auto layout = LayoutFromProto(spec->layout());
  EXPECT_TRUE(layout.ok()) << layout.status();
  if (!layout.ok()) return out;
  out.job = std::make_unique<JobState>(*spec, *layout);
  JobState& job = *out.job;
  job.fitness_fn = *MakeFitness(spec->ga().fitness(), job.layout);
  auto c = MakeCurriculum(*spec);
  EXPECT_TRUE(c.ok()) << c.status();
  if (!c.ok()) return out;
  out.curriculum = *std::move(c);
  if (job.fitness_fn->needs_optimum() || out.curriculum->needs_optima()) {
    job.optima = std::make_unique<SolvedOptima>(job.layout);
  }
  job.ga_rng = Rng::Derive(spec->seed(), "ga");
  job.train_rng = Rng::Derive(spec->seed(), "train-scenarios");
  job.curriculum_rng = Rng::Derive(spec->seed(), "curriculum");
  return out;
}

// Answers every queued unit of `phase` through Accept, with `score(level)`
// as each greedy episode's score (success, 10 steps) and, when the unit asks
// for them, every rollout a success and pvl = the score; then finishes the
// phase.
inline void AnswerPhase(JobPhase& phase, JobState& job,
                        const std::function<int(uint64_t)>& score) {
  std::vector<WorkUnit> units = std::move(job.ready);
  job.ready.clear();
  for (const WorkUnit& u : units) {
    ASSERT_TRUE(u.has_eval());
    UnitResult r;
    r.set_unit_id(u.unit_id());
    EvalResult* e = r.mutable_eval();
    for (uint64_t m : u.eval().scenarios()) {
      EpisodeSummary* o = e->add_outcomes();
      o->set_score(score(m));
      o->set_success(true);
      o->set_steps(10);
      if (u.eval().rollouts() > 0)
        e->add_rollout_successes(u.eval().rollouts());
      if (u.eval().value_terms()) {
        e->add_pvl(score(m));
        e->add_mean_value(0);
        e->add_greedy_return(0);
      }
    }
    ASSERT_TRUE(phase.Accept(u, r, job).ok());
  }
  phase.Finish(job, 0);
}

}  // namespace scoe::testing

#endif  // SCOE_TESTS_TESTING_CURRICULUM_FIXTURE_H_
