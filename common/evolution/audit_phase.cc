#include "common/evolution/audit_phase.h"

#include <cmath>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "common/evolution/audit.h"

namespace scoe {
namespace {

// The rollouts of learnability when the curriculum does not resolve them
// (the GA, mode random): ResolveCurriculum's defaults.
constexpr int kAuditRollouts = 8;
constexpr double kAuditRolloutEpsilon = 0.1;

std::vector<uint64_t> Distinct(const std::vector<uint64_t>& masks) {
  absl::flat_hash_set<uint64_t> seen;
  std::vector<uint64_t> out;
  for (uint64_t m : masks) {
    if (seen.insert(m).second) out.push_back(m);
  }
  return out;
}

}  // namespace

bool AuditPhase::Due(const JobState& job) {
  const int64_t every = job.spec.eval().audit_every();
  return every > 0 &&
         (job.episodes % every == 0 || job.episodes >= job.spec.episodes());
}

void AuditPhase::Init(const JobState& job) {
  if (job.spec.eval().audit_every() <= 0) return;
  enabled_ = true;
  Rng rng = Rng::Derive(job.spec.seed(), "audit");
  std::vector<uint64_t> draws;
  draws.reserve(job.spec.eval().audit_sample());
  for (int i = 0; i < job.spec.eval().audit_sample(); ++i) {
    draws.push_back(job.levels.Sample(rng));
  }
  sample_ = Distinct(draws);
}

void AuditPhase::Enter(JobState& job) {
  terms_.clear();
  buffer_.clear();
  if (members_) buffer_ = Distinct(job.members);
  std::vector<uint64_t> all = buffer_;
  all.insert(all.end(), sample_.begin(), sample_.end());
  const std::vector<uint64_t> todo = Distinct(all);
  Curriculum terms = job.spec.curriculum();
  if (!terms.has_rollouts()) terms.set_rollouts(kAuditRollouts);
  if (!terms.has_rollout_epsilon())
    terms.set_rollout_epsilon(kAuditRolloutEpsilon);
  const uint64_t rollout_seed =
      Rng::Derive(job.spec.seed(), "audit-rollouts",
                  static_cast<uint64_t>(job.model_version))
          .Next();
  job.EmitEvalUnits(todo, [&](EvalUnit* e) {
    RequestScoreTerms(ScoreKind::kLearnability, terms, job.spec.dqn(),
                      rollout_seed, e);
    RequestScoreTerms(ScoreKind::kPvl, terms, job.spec.dqn(), rollout_seed, e);
  });
}

absl::Status AuditPhase::Accept(const WorkUnit& u, const UnitResult& r,
                                JobState& job) {
  const EvalUnit& unit = u.eval();
  const EvalResult& result = r.eval();
  for (int i = 0; i < unit.scenarios_size(); ++i) {
    ScoreInputs& in = terms_[unit.scenarios(i)];
    in.outcome = result.outcomes(i);
    in.rollouts = unit.rollouts();
    in.rollout_successes = result.rollout_successes(i);
    in.pvl = result.pvl(i);
    in.mean_value = result.mean_value(i);
    in.greedy_return = result.greedy_return(i);
  }
  job.time.set_audit_evaluations(job.time.audit_evaluations() +
                                 unit.scenarios_size());
  return absl::OkStatus();
}

void AuditPhase::Finish(JobState& job, double seconds) {
  job.time.set_audit_seconds(job.time.audit_seconds() + seconds);
  if (optima_ == nullptr) optima_ = std::make_unique<SolvedOptima>(job.layout);
  const double share = job.spec.eval().audit_top_share();
  auto compare = [&](const char* set, const std::vector<uint64_t>& masks) {
    std::vector<double> regret, learnability, pvl, maxmc;
    for (uint64_t m : masks) {
      // A scenario without a plan within max_steps has no exact regret to
      // compare with: it is left out (the row's count says how many were
      // compared).
      auto optimum = optima_->Get(m);
      if (!optimum.ok()) continue;
      const ScoreInputs& in = terms_.at(m);
      regret.push_back(Regret(in.outcome, *optimum));
      learnability.push_back(Learnability(in.rollout_successes, in.rollouts));
      pvl.push_back(in.pvl);
      // R_max is the greedy episode's own return, as for a fresh level.
      maxmc.push_back(MaxMc(in.greedy_return, in.mean_value));
    }
    if (regret.empty()) return;
    const int n = static_cast<int>(regret.size());
    const int k = TopK(n, share);
    const std::pair<const char*, const std::vector<double>*> scores[] = {
        {"learnability", &learnability}, {"pvl", &pvl}, {"maxmc", &maxmc}};
    for (const auto& [name, values] : scores) {
      AuditRow row;
      row.set_episodes(job.episodes);
      row.set_model_version(job.model_version);
      row.set_set(set);
      row.set_score(name);
      row.set_scenarios(n);
      row.set_k(k);
      const double rho = Spearman(*values, regret);
      if (!std::isnan(rho)) row.set_spearman(rho);
      row.set_top_overlap(TopOverlap(*values, regret, k));
      rows_.push_back(std::move(row));
    }
  };
  compare("buffer", buffer_);
  compare("sample", sample_);
  terms_.clear();
  buffer_.clear();
}

void AuditPhase::RecordWorst1(
    JobState& job, const WholeSpace& space,
    const std::vector<EpisodeOutcome>& outcomes) const {
  if (!enabled_ || !members_) return;
  const std::vector<uint64_t> members = Distinct(job.members);
  auto check =
      CheckHardest(job.layout, space.masks, space.optima, outcomes, members);
  // Every member is a valid scenario, so of the space; a failure here would
  // be a bug, and the audit must not stop the job over it.
  if (!check.ok()) return;
  int in_worst = 0;
  for (const EpisodeOutcome& o : outcomes) {
    in_worst += o.score <= check->worst1_threshold();
  }
  CurvePoint& p = job.curve.back();
  p.set_worst1_scenarios(in_worst);
  p.set_worst1_held(check->in_worst1());
  p.set_worst1_members(static_cast<int>(members.size()));
}

void AuditPhase::Save(JobCheckpoint* out) const {
  for (const auto& a : rows_) *out->add_audit() = a;
}

void AuditPhase::Restore(const JobCheckpoint& cp) {
  rows_.assign(cp.audit().begin(), cp.audit().end());
}

}  // namespace scoe
