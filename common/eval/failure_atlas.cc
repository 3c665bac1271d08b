#include "common/eval/failure_atlas.h"

#include <algorithm>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/eval/certify.h"
#include "common/eval/episode_trace.h"

namespace scoe {

FailureAtlas BuildFailureAtlas(const FactoryLayout& layout, nn::Network& net,
                               absl::Span<const uint64_t> masks,
                               absl::Span<const int> optima,
                               absl::Span<const EpisodeOutcome> outcomes,
                               int worst) {
  FailureAtlas atlas;
  atlas.set_rows(layout.rows);
  atlas.set_cols(layout.cols);
  std::vector<int> counts(layout.num_cells, 0);
  std::vector<int> failed;
  std::vector<int> scores;
  scores.reserve(outcomes.size());
  for (size_t i = 0; i < outcomes.size(); ++i) {
    scores.push_back(outcomes[i].score);
    if (outcomes[i].success) continue;
    failed.push_back(static_cast<int>(i));
    for (uint64_t m = masks[i]; m != 0; m &= m - 1) {
      ++counts[__builtin_ctzll(m)];
    }
  }
  atlas.set_failed(static_cast<int32_t>(failed.size()));
  atlas.mutable_obstacle_counts()->Add(counts.begin(), counts.end());

  const size_t shown = std::min<size_t>(std::max(worst, 0), failed.size());
  std::partial_sort(failed.begin(), failed.begin() + shown, failed.end(),
                    [&](int a, int b) {
                      return outcomes[a].score != outcomes[b].score
                                 ? outcomes[a].score < outcomes[b].score
                                 : a < b;
                    });
  std::sort(scores.begin(), scores.end());
  for (size_t k = 0; k < shown; ++k) {
    const int i = failed[k];
    const int rank =
        1 + static_cast<int>(std::lower_bound(scores.begin(), scores.end(),
                                              outcomes[i].score) -
                             scores.begin());
    AtlasFailure* f = atlas.add_worst();
    *f->mutable_scenario() = DescribeCertified(layout, masks[i], optima[i],
                                               outcomes[i], rank, nullptr);
    f->mutable_scenario()->set_id(i);
    for (uint64_t m = masks[i]; m != 0; m &= m - 1) {
      f->add_obstacles(__builtin_ctzll(m));
    }
    const EpisodeTrace tr = TraceGreedy(net, layout, masks[i]);
    f->mutable_path()->Add(tr.cells.begin(), tr.cells.end());
    f->set_looped(tr.looped);
    f->set_loop_start(tr.loop_start);
    std::vector<int> loop = LoopCells(tr);
    f->mutable_loop_cells()->Add(loop.begin(), loop.end());
    std::sort(loop.begin(), loop.end());
    std::vector<std::string> key;
    for (const int c : loop) {
      key.push_back(absl::StrCat(layout.CellX(c), ",", layout.CellY(c)));
    }
    f->set_loop_key(key.empty() ? "no loop" : absl::StrJoin(key, ";"));
  }
  return atlas;
}

}  // namespace scoe
