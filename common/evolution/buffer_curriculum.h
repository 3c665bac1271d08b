// What the level-buffer curricula (plr, accel, sfl; docs/coevolution.md,
// "Curricula") share: a buffer of scored levels (CurriculumState, whose
// start-of-phase copy a checkpoint holds), a score phase before each
// training chunk that scores levels with curriculum.score in evaluation
// units, and chunks of at most curriculum.chunk_episodes episodes that
// the score phase chose. Each curriculum says which levels its score phase
// scores and how the scores change the buffer and choose the next chunk;
// the buffer's rules are in level_buffer.h.
#ifndef SCOE_COMMON_EVOLUTION_BUFFER_CURRICULUM_H_
#define SCOE_COMMON_EVOLUTION_BUFFER_CURRICULUM_H_

#include <cstdint>
#include <vector>

#include "common/evolution/curriculum.h"
#include "common/evolution/level_buffer.h"
#include "common/evolution/scores.h"

namespace scoe {

class BufferCurriculum : public LevelCurriculum {
 public:
  // `spec` must be resolved with a buffer curriculum; `rng_stream` names the
  // stream of the buffer's own draws (CurriculumState.rng).
  BufferCurriculum(const JobSpec& spec, const char* rng_stream);

  std::vector<Phase> phases() const final { return {Phase::kScore}; }
  JobPhase* GetPhase(Phase p) final {
    return p == Phase::kScore ? &score_ : nullptr;
  }
  Phase After(Phase p, JobState& job) final { return after_score_; }
  Phase AfterTraining(JobState& job) final {
    return job.episodes >= job.spec.episodes() ? Phase::kFinal : Phase::kScore;
  }
  bool needs_optima() const final { return NeedsOptimum(score_kind_); }

  void Start(JobState& job) final;
  absl::Status Restore(const JobCheckpoint& cp, JobState& job) final;
  void MarkEntry() final { entry_state_ = state_; }
  void Save(JobCheckpoint* out) const final;

  void FillTraining(JobState& job, TrainUnit* t) final;
  // The chunk's round point; a rescoring curriculum remembers its levels.
  void ChunkDone(JobState& job) final;

  const CurriculumState* buffer() const final { return &state_; }
  int round_episodes() const final { return 0; }

 protected:
  // The levels the score phase about to start scores: rescored buffer
  // levels first, then edits, then fresh ones; and how many replays the
  // chunk will take.
  struct Draw {
    std::vector<uint64_t> rescore, edits, fresh;
    int replays = 0;
  };
  virtual void DrawScoring(JobState& job, Draw* draw) = 0;
  // Once scored: the buffer updated and state_.next_train chosen. Returns
  // the next phase (kTrain, or kScore when nothing is to be trained yet).
  // False, with job.status set, when an optimum is missing.
  virtual bool Update(JobState& job, const Draw& draw, Phase* next) = 0;
  // Whether the levels of a chunk are rescored after it (plr, accel).
  virtual bool rescores() const = 0;
  // The most training episodes the next chunk may take (always >= 1).
  virtual int64_t NextChunk(const JobState& job) const;

  // The score of a scored `level` for the curriculum; R_max of maxmc is the
  // buffer's if it holds the level. False, with job.status set, when an
  // exact optimum it needs cannot be had.
  bool ScoreOf(JobState& job, uint64_t level, double* score, double* ret);
  // job.members from the buffer.
  void SyncMembers(JobState& job) const;

  const Curriculum& config() const { return config_; }
  CurriculumState state_;

 private:
  class ScorePhase final : public EvaluationPhase {
   public:
    explicit ScorePhase(BufferCurriculum* c)
        : EvaluationPhase(/*terms=*/true), c_(c) {}
    void Enter(JobState& job) override;
    void Finish(JobState& job, double seconds) override;

   private:
    BufferCurriculum* c_;
  };
  // Queues scoring units for the levels whose terms at this model version
  // are not known yet.
  void QueueScoring(JobState& job, const std::vector<uint64_t>& levels);

  const Curriculum config_;
  const ScoreKind score_kind_;
  const char* rng_stream_;
  CurriculumState entry_state_;
  Draw draw_;
  Phase after_score_ = Phase::kTrain;
  ScorePhase score_;
};

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_BUFFER_CURRICULUM_H_
