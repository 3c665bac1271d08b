// The coordinator's audit (eval.audit_every; docs/coevolution.md, "The
// audit"): at a due snapshot, the buffer (GA: population) and the fixed
// sample are scored with every term in evaluation units, and learnability,
// pvl and maxmc are each compared with exact regret. Observation only: its
// units draw their rollouts from the stream "audit-rollouts", its terms and
// optima live in their own maps, and its counters in TimeBreakdown's audit
// fields, so nothing the job trains on or reports elsewhere moves.
#include <cmath>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "common/eval/certify.h"
#include "common/evolution/audit.h"
#include "common/evolution/coordinator.h"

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

bool Coordinator::AuditDue() const {
  const int64_t every = spec_.eval().audit_every();
  return every > 0 && (episodes_ % every == 0 || episodes_ >= spec_.episodes());
}

void Coordinator::AfterSnapshot() {
  if (AuditDue()) {
    Enter(Phase::kAudit);
  } else {
    NextAfterTraining();
  }
}

void Coordinator::DrawAuditSample() {
  Rng rng = Rng::Derive(spec_.seed(), "audit");
  std::vector<uint64_t> draws;
  draws.reserve(spec_.eval().audit_sample());
  for (int i = 0; i < spec_.eval().audit_sample(); ++i) {
    draws.push_back(space_->Sample(rng).Mask());
  }
  audit_sample_ = Distinct(draws);
}

void Coordinator::QueueAudit() {
  audit_terms_.clear();
  audit_buffer_.clear();
  if (scoe_mode_) audit_buffer_ = Distinct(population_);
  std::vector<uint64_t> all = audit_buffer_;
  all.insert(all.end(), audit_sample_.begin(), audit_sample_.end());
  const std::vector<uint64_t> todo = Distinct(all);
  Curriculum terms = spec_.curriculum();
  if (!terms.has_rollouts()) terms.set_rollouts(kAuditRollouts);
  if (!terms.has_rollout_epsilon())
    terms.set_rollout_epsilon(kAuditRolloutEpsilon);
  const uint64_t rollout_seed =
      Rng::Derive(spec_.seed(), "audit-rollouts",
                  static_cast<uint64_t>(model_version_))
          .Next();
  EmitEvalUnits(todo, [&](EvalUnit* e) {
    RequestScoreTerms(ScoreKind::kLearnability, terms, spec_.dqn(),
                      rollout_seed, e);
    RequestScoreTerms(ScoreKind::kPvl, terms, spec_.dqn(), rollout_seed, e);
  });
}

void Coordinator::CompleteAudit(const EvalUnit& unit,
                                const EvalResult& result) {
  for (int i = 0; i < unit.scenarios_size(); ++i) {
    ScoreInputs& in = audit_terms_[unit.scenarios(i)];
    in.outcome = result.outcomes(i);
    in.rollouts = unit.rollouts();
    in.rollout_successes = result.rollout_successes(i);
    in.pvl = result.pvl(i);
    in.mean_value = result.mean_value(i);
    in.greedy_return = result.greedy_return(i);
  }
  time_.set_audit_evaluations(time_.audit_evaluations() +
                              unit.scenarios_size());
}

void Coordinator::FinishAudit(double seconds) {
  time_.set_audit_seconds(time_.audit_seconds() + seconds);
  if (audit_optima_ == nullptr) {
    audit_optima_ = std::make_unique<SolvedOptima>(layout_);
  }
  const double share = spec_.eval().audit_top_share();
  auto compare = [&](const char* set, const std::vector<uint64_t>& masks) {
    std::vector<double> regret, learnability, pvl, maxmc;
    for (uint64_t m : masks) {
      // A scenario without a plan within max_steps has no exact regret to
      // compare with: it is left out (the row's count says how many were
      // compared).
      auto optimum = audit_optima_->Get(m);
      if (!optimum.ok()) continue;
      const ScoreInputs& in = audit_terms_.at(m);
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
      row.set_episodes(episodes_);
      row.set_model_version(model_version_);
      row.set_set(set);
      row.set_score(name);
      row.set_scenarios(n);
      row.set_k(k);
      const double rho = Spearman(*values, regret);
      if (!std::isnan(rho)) row.set_spearman(rho);
      row.set_top_overlap(TopOverlap(*values, regret, k));
      audit_.push_back(std::move(row));
    }
  };
  compare("buffer", audit_buffer_);
  compare("sample", audit_sample_);
  audit_terms_.clear();
  audit_buffer_.clear();
}

void Coordinator::RecordWorst1(const std::vector<EpisodeOutcome>& outcomes) {
  const std::vector<uint64_t> members = Distinct(population_);
  auto check = CheckHardest(layout_, whole_space_->masks, whole_space_->optima,
                            outcomes, members);
  // Every member is a valid scenario, so of the space; a failure here would
  // be a bug, and the audit must not stop the job over it.
  if (!check.ok()) return;
  int in_worst = 0;
  for (const EpisodeOutcome& o : outcomes) {
    in_worst += o.score <= check->worst1_threshold();
  }
  CurvePoint& p = curve_.back();
  p.set_worst1_scenarios(in_worst);
  p.set_worst1_held(check->in_worst1());
  p.set_worst1_members(static_cast<int>(members.size()));
}

}  // namespace scoe
