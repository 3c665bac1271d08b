// Uniform random levels (mode random, the paper's baseline): every training
// episode on a fresh level from the job's train stream; no phases of its
// own and no levels kept.
#include <memory>

#include "common/evolution/curriculum.h"

namespace scoe {
namespace {

class RandomCurriculum final : public LevelCurriculum {
 public:
  std::vector<Phase> phases() const override { return {}; }
  JobPhase* GetPhase(Phase) override { return nullptr; }
  Phase After(Phase, JobState&) override { return Phase::kTrain; }
  Phase AfterTraining(JobState& job) override {
    return job.episodes >= job.spec.episodes() ? Phase::kFinal : Phase::kTrain;
  }
  bool has_members() const override { return false; }

  void Start(JobState&) override {}
  absl::Status Restore(const JobCheckpoint&, JobState&) override {
    return absl::OkStatus();
  }
  void Save(JobCheckpoint*) const override {}

  void FillTraining(JobState& job, TrainUnit* t) override {
    const int64_t chunk = job.EpisodesToSnapshot();
    for (int64_t i = 0; i < chunk; ++i) {
      t->add_scenarios(job.levels.Sample(job.train_rng));
    }
  }
  int round_episodes() const override { return 0; }
};

}  // namespace

std::unique_ptr<LevelCurriculum> MakeRandomCurriculum(const JobSpec&) {
  return std::make_unique<RandomCurriculum>();
}

}  // namespace scoe
