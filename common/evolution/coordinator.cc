#include "common/evolution/coordinator.h"

#include <algorithm>
#include <memory>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "common/domain/split.h"
#include "common/evolution/job_spec.h"
#include "common/evolution/unit_check.h"
#include "common/learner/dqn.h"

namespace scoe {

const char* PhaseName(Phase p) {
  switch (p) {
    case Phase::kSnapshot:
      return "snapshot";
    case Phase::kTrain:
      return "train";
    case Phase::kReevaluate:
      return "reevaluate";
    case Phase::kGeneration:
      return "generation";
    case Phase::kFinal:
      return "final";
    case Phase::kDone:
      return "done";
    case Phase::kScore:
      return "score";
    case Phase::kCertify:
      return "certify";
    case Phase::kAudit:
      return "audit";
    case Phase::kCexPass:
      return "counterexample-pass";
    case Phase::kCexCheck:
      return "counterexample-check";
  }
  return "?";
}

Coordinator::Coordinator(const JobSpec& spec, const FactoryLayout& layout,
                         std::unique_ptr<LevelCurriculum> curriculum)
    : job_(std::make_unique<JobState>(spec, layout)),
      curriculum_(std::move(curriculum)),
      curriculum_name_(CurriculumNameOf(spec)),
      snapshot_(curriculum_->has_members()),
      training_(curriculum_.get()),
      final_(curriculum_->has_members()),
      certify_([this](JobState& job, const WholeSpace& space,
                      const std::vector<EpisodeOutcome>& outcomes) {
        audit_.RecordWorst1(job, space, outcomes);
      }),
      audit_(curriculum_->has_members()) {}

absl::Status Coordinator::Init(const CoordinatorOptions& options) {
  JobState& job = *job_;
  auto fitness = MakeFitness(job.spec.ga().fitness(), job.layout);
  if (!fitness.ok()) return fitness.status();
  job.fitness_fn = *std::move(fitness);
  if (job.fitness_fn->needs_optimum() || curriculum_->needs_optima()) {
    job.optima = std::make_unique<SolvedOptima>(job.layout);
  }
  // A certify job takes no snapshot: its test set is not drawn.
  if (!certify_only()) {
    if (auto s = snapshot_.Init(job); !s.ok()) return s;
  }
  if (auto s = certify_.Init(job, options.whole_space); !s.ok()) return s;
  if (certify_only()) certify_.set_worst(kCertifyJobWorst);
  audit_.Init(job);
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<Coordinator>> Coordinator::Create(
    const JobSpec& in, const CoordinatorOptions& options) {
  auto spec = ResolveJobSpec(in);
  if (!spec.ok()) return spec.status();
  auto layout = LayoutFromProto(spec->layout());
  if (!layout.ok()) return layout.status();
  auto curriculum = MakeCurriculum(*spec);
  if (!curriculum.ok()) return curriculum.status();
  std::unique_ptr<Coordinator> c(
      new Coordinator(*spec, *layout, *std::move(curriculum)));
  if (auto s = c->Init(options); !s.ok()) return s;
  JobState& job = *c->job_;
  if (c->certify_only()) {
    // The uploaded model at its own version, certified once: kCertify ->
    // kDone. The curve point is what the certification completes.
    job.SetModel(spec->certify_model());
    CurvePoint& p = job.curve.emplace_back();
    p.set_episodes(job.episodes);
    p.set_model_version(job.model_version);
    c->Enter(Phase::kCertify);
    c->Advance();
    return c;
  }
  auto learner = DqnLearner::Create(
      spec->dqn(), job.layout, Rng::Derive(spec->seed(), "learner").Next());
  if (!learner.ok()) return learner.status();
  auto state = std::make_shared<LearnerState>();
  (*learner)->SaveState(state.get());
  job.learner = std::move(state);
  job.SetModelFromLearner();
  job.ga_rng = Rng::Derive(spec->seed(), "ga");
  job.train_rng = Rng::Derive(spec->seed(), "train-scenarios");
  job.curriculum_rng = Rng::Derive(spec->seed(), "curriculum");
  c->curriculum_->Start(job);
  c->Enter(Phase::kSnapshot);
  c->Advance();
  return c;
}

absl::StatusOr<std::unique_ptr<Coordinator>> Coordinator::Restore(
    const JobCheckpoint& cp, const CoordinatorOptions& options) {
  auto spec = ResolveJobSpec(cp.spec());
  if (!spec.ok()) return spec.status();
  auto layout = LayoutFromProto(spec->layout());
  if (!layout.ok()) return layout.status();
  auto curriculum = MakeCurriculum(*spec);
  if (!curriculum.ok()) return curriculum.status();
  const Phase phase = static_cast<Phase>(cp.phase());
  const std::vector<Phase> own = (*curriculum)->phases();
  // Every phase but the ones each job has is some curriculum's.
  const bool curriculum_phase =
      phase != Phase::kSnapshot && phase != Phase::kTrain &&
      phase != Phase::kFinal && phase != Phase::kDone &&
      phase != Phase::kCertify && phase != Phase::kAudit;
  if (cp.phase() < 0 || cp.phase() > kLastPhase ||
      (phase == Phase::kCertify && spec->eval().certify_every() <= 0) ||
      (phase == Phase::kAudit && spec->eval().audit_every() <= 0) ||
      (curriculum_phase &&
       std::find(own.begin(), own.end(), phase) == own.end())) {
    return absl::InvalidArgumentError(
        absl::StrCat("checkpoint.phase: ", cp.phase(),
                     " (not a phase of this job: ", CurriculumNameOf(*spec),
                     ", certify_every ", spec->eval().certify_every(),
                     ", audit_every ", spec->eval().audit_every(), ")"));
  }
  std::unique_ptr<Coordinator> c(
      new Coordinator(*spec, *layout, *std::move(curriculum)));
  if (auto s = c->Init(options); !s.ok()) return s;
  JobState& job = *c->job_;
  if (auto s = job.Restore(cp); !s.ok()) return s;
  if (auto s = c->curriculum_->Restore(cp, job); !s.ok()) return s;
  c->certify_.Restore(cp);
  c->audit_.Restore(cp);
  if (c->certify_only()) {
    if (phase != Phase::kCertify || job.curve.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "checkpoint.phase: ", cp.phase(), " with ", job.curve.size(),
          " curve points (a certify job is restored in phase certify)"));
    }
    job.SetModel(spec->certify_model());
  } else {
    if (job.learner->online_size() == 0) {
      return absl::InvalidArgumentError("checkpoint.learner: missing");
    }
    job.SetModelFromLearner();
  }
  c->Enter(phase);
  c->Advance();
  return c;
}

void Coordinator::Save(JobCheckpoint* out, bool with_learner) const {
  out->Clear();
  job_->Save(out, with_learner);
  out->set_phase(static_cast<int>(phase_));
  curriculum_->Save(out);
  certify_.Save(out);
  audit_.Save(out);
}

const CurriculumState& Coordinator::curriculum_state() const {
  const CurriculumState* b = curriculum_->buffer();
  return b != nullptr ? *b : CurriculumState::default_instance();
}

JobPhase* Coordinator::PhaseOf(Phase p) {
  switch (p) {
    case Phase::kSnapshot:
      return &snapshot_;
    case Phase::kTrain:
      return &training_;
    case Phase::kFinal:
      return &final_;
    case Phase::kCertify:
      return &certify_;
    case Phase::kAudit:
      return &audit_;
    case Phase::kDone:
      return nullptr;
    default:
      return curriculum_->GetPhase(p);
  }
}

void Coordinator::Enter(Phase p) {
  phase_ = p;
  ++boundaries_;
  phase_start_ = absl::Now();
  job_->MarkEntry();
  curriculum_->MarkEntry();
  job_->ready.clear();
  pending_.clear();
  if (JobPhase* phase = PhaseOf(p); phase != nullptr) phase->Enter(*job_);
  CheckSealedSplit();
}

void Coordinator::CheckSealedSplit() {
  JobState& job = *job_;
  if (!job.spec.eval().sealed_split()) return;
  // The phases whose units decide what the job learns from: training and the
  // curriculum's own (scoring, selection). The others only report.
  const std::vector<Phase> own = curriculum_->phases();
  if (phase_ != Phase::kTrain &&
      std::find(own.begin(), own.end(), phase_) == own.end()) {
    return;
  }
  for (const WorkUnit& u : job.ready) {
    const auto& levels =
        u.has_train() ? u.train().scenarios() : u.eval().scenarios();
    for (uint64_t m : levels) {
      if (HalfOf(m) == Half::kTraining) continue;
      job.status = absl::InternalError(absl::StrCat(
          "eval.sealed_split: the ", PhaseName(phase_), " phase of curriculum ",
          curriculum_name_, " queued the sealed-half scenario ",
          job.levels.Format(m),
          "; a job with the sealed split trains and scores only on the "
          "training half"));
      job.ready.clear();
      return;
    }
  }
}

Phase Coordinator::Next(Phase p) {
  JobState& job = *job_;
  if (certify_only()) return Phase::kDone;
  switch (p) {
    case Phase::kSnapshot:
      if (CertifyPhase::Due(job)) return Phase::kCertify;
      [[fallthrough]];
    case Phase::kCertify:
      if (AuditPhase::Due(job)) return Phase::kAudit;
      return curriculum_->AfterTraining(job);
    case Phase::kAudit:
      return curriculum_->AfterTraining(job);
    case Phase::kTrain:
      if (SnapshotPhase::Due(job)) return Phase::kSnapshot;
      return curriculum_->AfterTraining(job);
    case Phase::kFinal:
    case Phase::kDone:
      return Phase::kDone;
    default:
      return curriculum_->After(p, job);
  }
}

void Coordinator::Advance() {
  while (phase_ != Phase::kDone && job_->status.ok() && job_->ready.empty() &&
         pending_.empty()) {
    const double seconds = absl::ToDoubleSeconds(absl::Now() - phase_start_);
    PhaseOf(phase_)->Finish(*job_, seconds);
    if (!job_->status.ok()) return;
    Enter(Next(phase_));
  }
}

std::vector<SharedUnit> Coordinator::TakeSharedUnits() {
  std::vector<SharedUnit> out;
  for (WorkUnit& u : job_->ready) {
    pending_.emplace(u.unit_id(), u);
    std::shared_ptr<const LearnerState> learner;
    if (u.has_train()) learner = job_->learner;
    out.push_back({std::move(u), std::move(learner)});
  }
  job_->ready.clear();
  return out;
}

std::vector<WorkUnit> Coordinator::TakeUnits() {
  std::vector<WorkUnit> out;
  for (SharedUnit& s : TakeSharedUnits()) {
    if (s.learner != nullptr)
      *s.unit.mutable_train()->mutable_learner() = *s.learner;
    out.push_back(std::move(s.unit));
  }
  return out;
}

absl::Status Coordinator::Complete(const UnitResult& r) {
  return CompleteUnit(r, nullptr);
}

absl::Status Coordinator::Complete(UnitResult&& r) {
  return CompleteUnit(r, &r);
}

absl::Status Coordinator::CompleteUnit(const UnitResult& r,
                                       UnitResult* taking) {
  auto it = pending_.find(r.unit_id());
  if (it == pending_.end()) {
    return absl::NotFoundError(
        absl::StrCat("unit ", r.unit_id(),
                     " is not outstanding (already completed, from an "
                     "earlier phase, or never issued)"));
  }
  const WorkUnit& unit = it->second;
  // A pending training unit continues the job's current learner state.
  if (auto s = unit.has_train()
                   ? CheckUnitResult(unit, *job_->learner, r, job_->layout)
                   : CheckUnitResult(unit, r, job_->layout);
      !s.ok()) {
    return s;
  }
  absl::Status accepted =
      taking != nullptr && phase_ == Phase::kTrain && unit.has_train()
          ? training_.AcceptTaking(unit, *taking, *job_)
          : PhaseOf(phase_)->Accept(unit, r, *job_);
  if (!accepted.ok()) return accepted;
  pending_.erase(it);
  Advance();
  return absl::OkStatus();
}

}  // namespace scoe
