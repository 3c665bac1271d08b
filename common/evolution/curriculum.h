// What a curriculum decides, behind one interface: which levels the job
// trains on next, which levels it scores and keeps between training chunks
// (in phases of its own), and what of that a checkpoint holds. The GA
// (SPEC section 5), uniform random levels (mode random), Robust PLR, ACCEL
// and SFL are the implementations, one file each; curriculum_registry.cc
// names them. The Coordinator drives whichever the spec selects through
// this interface and names none of them.
//
// Every method runs on the Coordinator's caller's thread, serialised by it.
// A curriculum draws only from the job's streams (JobState's) and its own
// saved ones, when a phase starts (Enter, FillTraining), so a restored job
// makes the same choices.
#ifndef SCOE_COMMON_EVOLUTION_CURRICULUM_H_
#define SCOE_COMMON_EVOLUTION_CURRICULUM_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/evolution/job_state.h"
#include "common/evolution/phase.h"
#include "proto/job.pb.h"

namespace scoe {

class LevelCurriculum {
 public:
  virtual ~LevelCurriculum() = default;

  // Its own phases; GetPhase(p) is the phase object of each, After(p) where the
  // job goes once it is finished.
  virtual std::vector<Phase> phases() const = 0;
  virtual JobPhase* GetPhase(Phase p) = 0;
  virtual Phase After(Phase p, JobState& job) = 0;
  // Where the job goes after a training chunk and what follows it (snapshot,
  // certification, audit): kTrain, kFinal or one of its own phases.
  virtual Phase AfterTraining(JobState& job) = 0;

  // Whether it keeps levels (job.members) the job reports: the final
  // evaluation's hardest, the curve's diversity, the audit's buffer.
  virtual bool has_members() const { return true; }
  // Whether it needs the exact optima of single levels (job.optima).
  virtual bool needs_optima() const { return false; }

  // A new job: its initial state, from the job's seed.
  virtual void Start(JobState& job) = 0;
  // A restored job: its part of the checkpoint, checked against the spec.
  virtual absl::Status Restore(const JobCheckpoint& cp, JobState& job) = 0;
  // A phase starts: what Save writes is the state as of now.
  virtual void MarkEntry() {}
  virtual void Save(JobCheckpoint* out) const = 0;

  // The next training unit's levels.
  virtual void FillTraining(JobState& job, TrainUnit* unit) = 0;
  // The training unit's result was taken (job.episodes counts it).
  virtual void Trained(JobState& job, const TrainUnit& unit) {}
  // The training phase is over (before any snapshot).
  virtual void ChunkDone(JobState& job) {}

  // For the views: the GA's generation in the round; the level buffer of
  // plr, accel and sfl (null for the others); training episodes per round.
  virtual int generation() const { return 0; }
  virtual const CurriculumState* buffer() const { return nullptr; }
  virtual int round_episodes() const = 0;
};

// The registered name the spec selects: "random" for mode random, else
// curriculum.kind ("ga" when unset).
std::string CurriculumNameOf(const JobSpec& spec);
// Fills the defaults of `cur` (a job's curriculum fields) for the curriculum
// its kind selects ("ga" when unset) and checks them; an unknown kind is an
// error listing the allowed ones. Part of ResolveJobSpec.
absl::Status ResolveCurriculumSpec(const std::string& mode, Curriculum* cur);
// Whether any of the counterexample curriculum's fields (cex_*) is set: the
// other kinds refuse them.
bool HasCounterexampleFields(const Curriculum& c);
// Every registered name.
std::vector<std::string> CurriculumNames();
// The curriculum of a resolved spec; an unregistered name is an error
// listing the registered ones.
absl::StatusOr<std::unique_ptr<LevelCurriculum>> MakeCurriculum(
    const JobSpec& spec);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_CURRICULUM_H_
