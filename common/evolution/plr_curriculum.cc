#include "common/evolution/plr_curriculum.h"

#include <algorithm>
#include <cmath>

namespace scoe {

void PlrCurriculum::DrawScoring(JobState& job, Draw* draw) {
  const Curriculum& cfg = config();
  draw->rescore.assign(state_.to_rescore().begin(), state_.to_rescore().end());
  DrawEdits(job, draw);
  if (state_.decisions() == 0) {
    // The first fill: min_fill of the buffer in fresh levels, nothing
    // replayed yet.
    const int n = std::max(
        1, static_cast<int>(std::ceil(cfg.min_fill() * cfg.buffer_size())));
    for (int i = 0; i < n; ++i)
      draw->fresh.push_back(job.levels.Sample(job.train_rng));
    return;
  }
  // One coin per decision until the chunk has its replays; the fresh levels
  // are scored, never trained on (PLR-perp).
  const int64_t chunk = NextChunk(job);
  while (draw->replays < chunk) {
    if (job.curriculum_rng.Bernoulli(cfg.replay_prob())) {
      ++draw->replays;
    } else {
      draw->fresh.push_back(job.levels.Sample(job.train_rng));
    }
  }
}

bool PlrCurriculum::Update(JobState& job, const Draw& draw, Phase* next) {
  const Curriculum& cfg = config();
  // Rescored levels first, then edits, then fresh levels (each fresh level
  // is one decision of the staleness clock), then the replays.
  for (uint64_t m : draw.rescore) {
    const int at = FindLevel(state_, m);
    if (at < 0) continue;  // replaced since it was replayed
    double score = 0, ret = 0;
    if (!ScoreOf(job, m, &score, &ret)) return false;
    state_.mutable_buffer(at)->set_score(score);
    state_.mutable_buffer(at)->set_max_return(ret);
  }
  int64_t clock = state_.decisions();
  for (uint64_t m : draw.edits) {
    double score = 0, ret = 0;
    if (!ScoreOf(job, m, &score, &ret)) return false;
    InsertLevel(&state_, cfg.buffer_size(), m, score, ret, clock);
  }
  for (uint64_t m : draw.fresh) {
    double score = 0, ret = 0;
    if (!ScoreOf(job, m, &score, &ret)) return false;
    InsertLevel(&state_, cfg.buffer_size(), m, score, ret, clock);
    ++clock;
  }
  state_.clear_to_rescore();
  for (int r = 0; r < draw.replays; ++r) {
    state_.set_decisions(clock);
    const std::vector<double> p =
        ReplayDistribution(state_, cfg.temperature(), cfg.staleness());
    const int i = SampleIndex(p, job.curriculum_rng);
    state_.add_next_train(state_.buffer(i).scenario());
    state_.mutable_buffer(i)->set_last_sampled(clock);
    ++clock;
  }
  state_.set_decisions(clock);
  state_.set_next_replayed(draw.replays);
  // The first fill trains nothing: the next score phase draws the chunk.
  *next = draw.replays > 0 ? Phase::kTrain : Phase::kScore;
  return true;
}

std::unique_ptr<LevelCurriculum> MakePlrCurriculum(const JobSpec& spec) {
  return std::make_unique<PlrCurriculum>(spec);
}

}  // namespace scoe
