#include "common/evolution/job_phases.h"

#include <utility>

#include "absl/container/flat_hash_set.h"
#include "common/eval/evaluation.h"
#include "common/evolution/ga.h"

namespace scoe {

// ---- Snapshot ----

absl::Status SnapshotPhase::Init(const JobState& job) {
  test_set_ = TestSet(job.layout, job.spec.eval().test_seed(),
                      job.spec.eval().test_count());
  auto optimum = OptimalScores(job.layout, test_set_);
  if (!optimum.ok()) return optimum.status();
  test_optimum_ = *std::move(optimum);
  return absl::OkStatus();
}

bool SnapshotPhase::Due(const JobState& job) {
  return job.episodes % job.spec.eval().snapshot_every() == 0 ||
         job.episodes >= job.spec.episodes();
}

void SnapshotPhase::Enter(JobState& job) { job.Evaluate(test_set_); }

void SnapshotPhase::Finish(JobState& job, double seconds) {
  TimeBreakdown& t = job.time;
  t.set_snapshot_seconds(t.snapshot_seconds() + seconds);
  CurvePoint p;
  p.set_episodes(job.episodes);
  p.set_train_seconds(t.train_seconds() + t.reevaluate_seconds() +
                      t.generation_seconds());
  p.set_model_version(job.model_version);
  const double n = static_cast<double>(test_set_.size());
  double score = 0, success = 0, gap = 0;
  for (size_t i = 0; i < test_set_.size(); ++i) {
    const EpisodeSummary& o = job.cache.Outcome(test_set_[i]);
    score += o.score() / n;
    success += o.success() / n;
    gap += (test_optimum_[i] - o.score()) / n;
  }
  p.set_mean_score(score);
  p.set_success_rate(success);
  p.set_mean_gap(gap);
  if (diversity_) {
    const Diversity d = MeasureDiversity(job.members);
    p.set_distinct(d.distinct);
    p.set_mean_distance(d.mean_distance);
  }
  job.curve.push_back(p);
}

// ---- Training ----

void TrainingPhase::Enter(JobState& job) {
  WorkUnit u;
  u.set_unit_id(job.next_unit_id++);
  TrainUnit* t = u.mutable_train();
  t->set_new_model_version(job.model_version + 1);
  curriculum_->FillTraining(job, t);
  job.ready.push_back(std::move(u));
}

absl::Status TrainingPhase::Accept(const WorkUnit& unit,
                                   const UnitResult& result, JobState& job) {
  Adopt(unit, result, result.train().learner(), job);
  return absl::OkStatus();
}

absl::Status TrainingPhase::AcceptTaking(const WorkUnit& unit,
                                         UnitResult& result, JobState& job) {
  // A move of a message without an arena swaps pointers: no copy.
  LearnerState learner = std::move(*result.mutable_train()->mutable_learner());
  Adopt(unit, result, std::move(learner), job);
  return absl::OkStatus();
}

void TrainingPhase::Adopt(const WorkUnit& unit, const UnitResult& result,
                          LearnerState learner, JobState& job) {
  const TrainUnit& t = unit.train();
  learner.set_model_version(t.new_model_version());
  job.learner = std::make_shared<const LearnerState>(std::move(learner));
  job.model_version = t.new_model_version();
  job.SetModelFromLearner();
  job.episodes += t.scenarios_size();
  curriculum_->Trained(job, t);
  for (const auto& e : result.train().episodes())
    job.train_episodes.push_back(e);
}

void TrainingPhase::Finish(JobState& job, double seconds) {
  job.time.set_train_seconds(job.time.train_seconds() + seconds);
  curriculum_->ChunkDone(job);
}

// ---- Final ----

void FinalPhase::Enter(JobState& job) {
  if (members_) job.Evaluate(job.members);
}

void FinalPhase::Finish(JobState& job, double seconds) {
  job.time.set_reevaluate_seconds(job.time.reevaluate_seconds() + seconds);
  if (!members_) return;
  if (!job.FitnessOf(job.members, &job.fitness)) return;
  const std::vector<int> order =
      job.levels.ops().SelectBest(job.fitness, job.members.size());
  absl::flat_hash_set<uint64_t> seen;
  for (int i : order) {
    if (static_cast<int>(job.hardest.size()) >= job.spec.eval().hardest_count())
      break;
    const uint64_t m = job.members[i];
    if (!seen.insert(m).second) continue;
    ScoredScenario s;
    s.set_scenario(m);
    s.set_fitness(job.fitness[i]);
    s.set_success(job.cache.Outcome(m).success());
    s.set_score(job.cache.Outcome(m).score());
    job.hardest.push_back(s);
  }
}

}  // namespace scoe
