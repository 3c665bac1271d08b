#include "common/evolution/certify_phase.h"

#include <optional>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "common/domain/scenario_index.h"
#include "common/eval/failure_atlas.h"
#include "common/eval/optima_cache.h"
#include "common/eval/shared_space.h"
#include "common/learner/dqn.h"

namespace scoe {

WholeSpaceProvider DefaultWholeSpace() {
  return [](const FactoryLayout& layout) {
    return SharedWholeSpace(layout, DefaultCacheDir());
  };
}

absl::Status CertifyPhase::Init(const JobState& job,
                                const WholeSpaceProvider& provider) {
  if (job.spec.eval().certify_every() <= 0) return absl::OkStatus();
  auto whole = provider(job.layout);
  if (!whole.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat("eval.certify_every: ", whole.status().message()));
  }
  space_ = *std::move(whole);
  return absl::OkStatus();
}

bool CertifyPhase::Due(const JobState& job) {
  const int64_t every = job.spec.eval().certify_every();
  return every > 0 &&
         (job.episodes % every == 0 || job.episodes >= job.spec.episodes());
}

void CertifyPhase::Enter(JobState& job) {
  run_.emplace(space_->masks, CertifyUnitSize(job.spec.eval()),
               job.model_version, &job.next_unit_id, &job.ready);
}

absl::Status CertifyPhase::Accept(const WorkUnit& unit,
                                  const UnitResult& result, JobState& job) {
  return run_->Add(unit.unit_id(), result.eval(), "certify");
}

void CertifyPhase::Finish(JobState& job, double seconds) {
  // The listed scenarios carry their ids, as `scoe certify` prints them.
  std::optional<ScenarioIndex> index;
  if (worst_ > 0) {
    index.emplace(ScenarioIndex::FromEnumeration(job.layout, space_->masks));
  }
  const CertifyReport r =
      run_->reducer().Report(job.layout, space_->masks, space_->optima, worst_,
                             index ? &*index : nullptr);
  last_ = r;
  last_.set_model_version(job.model_version);
  last_.set_model_episodes(job.episodes);
  // The atlas plays the worst failures again with the certified model: a
  // bounded cost (kAtlasWorst short episodes) beside the space's reduction.
  if (auto net = NetworkFromModel(*job.model, job.layout); net.ok()) {
    *last_.mutable_atlas() =
        BuildFailureAtlas(job.layout, *net, space_->masks, space_->optima,
                          run_->reducer().outcomes(), kAtlasWorst);
  }
  CurvePoint& p = job.curve.back();
  p.set_whole_space_success_rate(r.success_rate());
  p.set_whole_space_failed(r.failed());
  p.set_whole_space_mean_score(r.score().mean());
  p.set_whole_space_mean_gap(r.gap().mean());
  p.set_whole_space_loop_cuts(r.loop_cuts());
  p.set_whole_space_seconds(seconds);
  // The split's figures for jobs with the sealed split (the others' curve
  // points keep their bytes).
  if (job.spec.eval().sealed_split()) {
    const SplitReport& split = r.split();
    p.set_training_half_success_rate(split.training().success_rate());
    p.set_training_half_failed(split.training().failed());
    p.set_sealed_success_rate(split.sealed().success_rate());
    p.set_sealed_failed(split.sealed().failed());
    // The curriculum's share of the agent's true failures: of its distinct
    // levels, how many fail now.
    const std::vector<EpisodeOutcome>& o = run_->reducer().outcomes();
    absl::flat_hash_set<uint64_t> failing;
    for (size_t i = 0; i < o.size(); ++i) {
      if (!o[i].success) failing.insert(space_->masks[i]);
    }
    const absl::flat_hash_set<uint64_t> members(job.members.begin(),
                                                job.members.end());
    int held = 0;
    for (uint64_t m : members) held += failing.contains(m);
    p.set_members_failing(held);
  }
  if (listener_) listener_(job, *space_, run_->reducer().outcomes());
  run_.reset();
}

void CertifyPhase::Save(JobCheckpoint* out) const {
  if (last_.scenarios() > 0) *out->mutable_last_certify() = last_;
}

}  // namespace scoe
