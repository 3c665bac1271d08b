// What every phase and every curriculum of one job shares: the resolved
// spec and its levels, the counters and streams a checkpoint records, the
// learner and its model, the curves, the evaluation cache and the units the
// current phase has queued. A plain aggregate with the few operations all
// of its users need (queueing evaluation units, accepting their results,
// the GA fitness of cached outcomes); the Coordinator owns it, hands it to
// the phase and the curriculum that run, and saves and restores the fields
// that are the job's rather than a phase's or a curriculum's.
//
// Not thread-safe; the owning Coordinator serialises calls. Not copyable:
// the optima and the levels keep references to `layout`.
#ifndef SCOE_COMMON_EVOLUTION_JOB_STATE_H_
#define SCOE_COMMON_EVOLUTION_JOB_STATE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "absl/status/status.h"
#include "common/base/rng.h"
#include "common/domain/layout.h"
#include "common/eval/optima_cache.h"
#include "common/evolution/eval_cache.h"
#include "common/evolution/factory_levels.h"
#include "common/evolution/fitness.h"
#include "proto/job.pb.h"

namespace scoe {

struct JobState {
  // `spec` must be resolved and `layout` its layout.
  JobState(const JobSpec& spec, const FactoryLayout& layout);
  JobState(const JobState&) = delete;
  JobState& operator=(const JobState&) = delete;

  // Cuts `todo` into units of eval_unit_size at the current model version;
  // `ask`, if set, adds a request (score terms) to each.
  void EmitEvalUnits(const std::vector<uint64_t>& todo,
                     const std::function<void(EvalUnit*)>& ask);
  // Queues evaluation units for the levels whose outcome at the current
  // model version is not cached (each once; the rest count as cache hits).
  void Evaluate(const std::vector<uint64_t>& masks);
  // Takes a checked evaluation result of an outcome-only or scoring unit:
  // the outcomes into the cache, with `terms` the score terms too, and the
  // work counters.
  void AcceptEval(const EvalUnit& unit, const EvalResult& result, bool terms);
  // The GA fitness (ga.fitness) of each level, whose outcome is cached.
  // False, with `status` set, when an exact optimum it needs cannot be had.
  bool FitnessOf(const std::vector<uint64_t>& masks, std::vector<int>* out);
  // The model of the learner's online network, at model_version.
  void SetModelFromLearner();
  // A model from elsewhere (a certify job's upload): its version and
  // episodes become the job's.
  void SetModel(const Model& m);
  // Training episodes up to the next snapshot or the end of the job.
  int64_t EpisodesToSnapshot() const;
  // Records what a checkpoint taken during the phase that starts now holds.
  void MarkEntry();
  // The fields that are the job's (the counters, streams, curves, cache,
  // learner and the members the curriculum publishes).
  void Save(JobCheckpoint* out, bool with_learner) const;
  absl::Status Restore(const JobCheckpoint& cp);

  const JobSpec spec;
  const FactoryLayout layout;
  const FactoryLevels levels;
  std::unique_ptr<FitnessFunction> fitness_fn;
  // Exact optima of single levels, solved on demand, when the fitness
  // function or the curriculum's score needs them; else null.
  std::unique_ptr<SolvedOptima> optima;
  // Not OK once the job cannot go on.
  absl::Status status;

  int64_t episodes = 0;
  int64_t model_version = 0;
  int64_t next_unit_id = 1;
  // The job's level streams ("ga", "train-scenarios", "curriculum"), saved
  // whatever the curriculum: each curriculum says which it draws from.
  Rng ga_rng, train_rng, curriculum_rng;
  std::vector<CurvePoint> curve;
  std::vector<RoundPoint> rounds;
  std::vector<ScoredScenario> hardest;
  TimeBreakdown time;
  std::vector<EpisodeSummary> train_episodes;
  // The learner state (~3.5 MB) and its model, each held once and never
  // changed in place: a new version replaces the pointer, so a training unit
  // in flight, a checkpoint being written and a lease being sent share these
  // bytes instead of copying them. Never null.
  std::shared_ptr<const LearnerState> learner =
      std::make_shared<const LearnerState>();
  std::shared_ptr<const Model> model = std::make_shared<const Model>();
  // The levels the curriculum keeps (GA: its population; plr, accel, sfl:
  // the buffer's levels), in order, and the GA fitness of each against the
  // model they were last evaluated with (may be empty).
  std::vector<uint64_t> members;
  std::vector<int> fitness;
  EvalCache cache;
  // Units of the current phase not yet handed out.
  std::vector<WorkUnit> ready;

 private:
  // As they were when the current phase started.
  Rng entry_ga_rng_, entry_train_rng_, entry_curriculum_rng_;
  int64_t entry_next_unit_id_ = 1;
  TimeBreakdown entry_time_;
};

// The proto form of a stream.
void SaveRng(const Rng& rng, RngState* out);
Rng LoadRng(const RngState& r);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_JOB_STATE_H_
