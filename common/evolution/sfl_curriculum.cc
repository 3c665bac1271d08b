// SFL, sampling for learnability (Rutherford et al. 2024): every
// sfl_refresh_every episodes, sfl_samples fresh levels are scored and the
// sfl_keep best replace the buffer; each training episode then comes from
// the buffer with probability sfl_buffer_fraction (uniformly), else is a
// fresh level.
#include <algorithm>
#include <memory>

#include "common/evolution/buffer_curriculum.h"

namespace scoe {
namespace {

class SflCurriculum final : public BufferCurriculum {
 public:
  explicit SflCurriculum(const JobSpec& spec)
      : BufferCurriculum(spec, "sfl-samples") {}

 private:
  int64_t NextChunk(const JobState& job) const override {
    int64_t chunk =
        std::min<int64_t>(job.EpisodesToSnapshot(), config().chunk_episodes());
    chunk = std::min<int64_t>(
        chunk,
        state_.last_refresh() + config().sfl_refresh_every() - job.episodes);
    return std::max<int64_t>(chunk, 1);
  }
  bool rescores() const override { return false; }

  void DrawScoring(JobState& job, Draw* draw) override {
    if (state_.last_refresh() >= 0 &&
        job.episodes - state_.last_refresh() < config().sfl_refresh_every()) {
      return;
    }
    Rng rng = LoadRng(state_.rng());
    for (int i = 0; i < config().sfl_samples(); ++i)
      draw->fresh.push_back(job.levels.Sample(rng));
    SaveRng(rng, state_.mutable_rng());
  }

  bool Update(JobState& job, const Draw& draw, Phase* next) override {
    const Curriculum& cfg = config();
    if (!draw.fresh.empty()) {
      // The buffer is replaced: a sample's R_max is its own return.
      state_.clear_buffer();
      std::vector<double> scores;
      for (uint64_t m : draw.fresh) {
        double score = 0, ret = 0;
        if (!ScoreOf(job, m, &score, &ret)) return false;
        scores.push_back(score);
      }
      for (CurriculumLevel& l : TopLevels(draw.fresh, scores, cfg.sfl_keep())) {
        *state_.add_buffer() = std::move(l);
      }
      state_.set_last_refresh(job.episodes);
    }
    const int64_t chunk = NextChunk(job);
    int replayed = 0;
    for (int64_t i = 0; i < chunk; ++i) {
      if (job.curriculum_rng.Bernoulli(cfg.sfl_buffer_fraction()) &&
          state_.buffer_size() > 0) {
        state_.add_next_train(
            state_.buffer(job.curriculum_rng.Uniform(state_.buffer_size()))
                .scenario());
        ++replayed;
      } else {
        state_.add_next_train(job.levels.Sample(job.train_rng));
      }
    }
    state_.set_next_replayed(replayed);
    *next = Phase::kTrain;
    return true;
  }
};

}  // namespace

std::unique_ptr<LevelCurriculum> MakeSflCurriculum(const JobSpec& spec) {
  return std::make_unique<SflCurriculum>(spec);
}

}  // namespace scoe
