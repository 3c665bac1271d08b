// ACCEL (Parker-Holder et al. 2022): Robust PLR whose score phase also
// scores curriculum.edits random edits of every level it rescores, each
// inserted like a fresh level when it scores high enough.
#include <memory>

#include "common/evolution/plr_curriculum.h"

namespace scoe {
namespace {

class AccelCurriculum final : public PlrCurriculum {
 public:
  using PlrCurriculum::PlrCurriculum;

 private:
  void DrawEdits(JobState& job, Draw* draw) override {
    Rng rng = LoadRng(state_.rng());
    for (uint64_t m : draw->rescore) {
      const uint64_t edited = job.levels.Mutate(m, config().edits(), rng);
      if (edited != m) draw->edits.push_back(edited);
    }
    SaveRng(rng, state_.mutable_rng());
  }
};

}  // namespace

std::unique_ptr<LevelCurriculum> MakeAccelCurriculum(const JobSpec& spec) {
  return std::make_unique<AccelCurriculum>(spec);
}

}  // namespace scoe
