// Robust PLR (PLR-perp; Jiang et al. 2021): a buffer of the
// highest-scoring levels seen; each decision either replays a buffer level
// drawn by rank and staleness (trained on, then rescored) or scores a fresh
// level for insertion without training on it. ACCEL (accel_curriculum.cc)
// adds edits of the replayed levels as candidates.
#ifndef SCOE_COMMON_EVOLUTION_PLR_CURRICULUM_H_
#define SCOE_COMMON_EVOLUTION_PLR_CURRICULUM_H_

#include <memory>

#include "common/evolution/buffer_curriculum.h"

namespace scoe {

class PlrCurriculum : public BufferCurriculum {
 public:
  explicit PlrCurriculum(const JobSpec& spec)
      : BufferCurriculum(spec, "accel-edits") {}

 protected:
  // ACCEL: the edits of the levels being rescored, drawn from the buffer's
  // own stream; plain PLR makes none.
  virtual void DrawEdits(JobState& job, Draw* draw) {}

 private:
  void DrawScoring(JobState& job, Draw* draw) final;
  bool Update(JobState& job, const Draw& draw, Phase* next) final;
  bool rescores() const final { return true; }
};

std::unique_ptr<LevelCurriculum> MakePlrCurriculum(const JobSpec& spec);

}  // namespace scoe

#endif  // SCOE_COMMON_EVOLUTION_PLR_CURRICULUM_H_
