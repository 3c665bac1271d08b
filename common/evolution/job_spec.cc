#include "common/evolution/job_spec.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "common/base/field_checker.h"
#include "common/base/text_proto.h"
#include "common/domain/layout.h"
#include "common/evolution/curriculum.h"
#include "common/evolution/fitness.h"
#include "common/evolution/scores.h"
#include "common/learner/dqn.h"
#include "common/learner/dqn_config.h"
#include "google/protobuf/util/message_differencer.h"

namespace scoe {
std::vector<std::string> JobPresetNames() {
  return {"quick", "standard", "paper", "robust", "certified"};
}

absl::StatusOr<JobSpec> JobPreset(absl::string_view name) {
  JobSpec s;
  s.set_preset(std::string(name));
  if (name == "paper" || name == "standard") {
    auto dqn = DqnPreset(name);
    if (!dqn.ok()) return dqn.status();
    *s.mutable_dqn() = *dqn;
    s.set_episodes(10000);
    s.mutable_ga()->set_mu(500);
    s.mutable_ga()->set_generations(500);
    s.mutable_ga()->set_tournament(250);
    s.mutable_eval()->set_test_count(1000);
    s.mutable_eval()->set_snapshot_every(250);
  } else if (name == "quick") {
    // About five minutes for a SCoE job and its random baseline side by side
    // on 2 cores (scripts/main.sh): the sample-efficient `fast` learner (the
    // same in both modes, so the comparison stays fair), 1,500 episodes, a
    // small GA.
    auto dqn = DqnPreset("fast");
    if (!dqn.ok()) return dqn.status();
    *s.mutable_dqn() = *dqn;
    s.set_episodes(1500);
    s.mutable_ga()->set_mu(50);
    s.mutable_ga()->set_generations(20);
    s.mutable_ga()->set_tournament(25);
    s.mutable_eval()->set_test_count(300);
    s.mutable_eval()->set_snapshot_every(250);
    s.mutable_eval()->set_hardest_count(20);
  } else if (name == "robust") {
    // The best co-evolution of the curriculum search (docs/RESULTS.md, issue
    // 12): the `quick` job's fast learner and small GA at the paper's
    // budget, 10,000 episodes, on the 1,000-scenario test set, with regret
    // fitness, clearing at distance 4 and half of the episodes on fresh
    // random scenarios. Over 5 seeds its agents succeed on more test
    // scenarios, and fail on fewer of the 229,765, than those of the same
    // job in random mode.
    auto quick = JobPreset("quick");
    if (!quick.ok()) return quick.status();
    s = *quick;
    s.set_preset(std::string(name));
    s.set_mode("scoe");
    s.set_episodes(10000);
    s.mutable_eval()->set_test_count(1000);
    s.mutable_ga()->set_fitness("regret");
    s.mutable_ga()->set_min_distance(4);
    s.mutable_curriculum()->set_replay_fraction(0.5);
  } else if (name == "certified") {
    // The best arm of the certified-agent experiment (experiments/certified,
    // docs/RESULTS.md): `robust` with the counterexample curriculum at its
    // defaults, trained on the training half of the sealed split and
    // certified every 2,500 episodes, so that its sealed-half success is
    // measured on scenarios it never trained on.
    auto robust = JobPreset("robust");
    if (!robust.ok()) return robust.status();
    s = *robust;
    s.set_preset(std::string(name));
    s.mutable_curriculum()->set_kind("counterexample");
    s.mutable_eval()->set_sealed_split(true);
    s.mutable_eval()->set_certify_every(2500);
  } else {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown preset '", name,
        "' (allowed: ", absl::StrJoin(JobPresetNames(), ", "), ")"));
  }
  return s;
}

namespace {

// Mode certify: the fields the model decides, and the ones it cannot have.
// The model itself is checked once the layout is resolved.
absl::Status ResolveCertifyJob(const JobSpec& overrides, JobSpec* s) {
  if (!s->certify_onnx().empty()) {
    return absl::InvalidArgumentError(
        "certify_onnx: not imported (the server's JobService imports an ONNX "
        "upload into certify_model)");
  }
  if (!s->has_certify_model()) {
    return absl::InvalidArgumentError(
        "certify_model: missing (mode certify certifies an uploaded model)");
  }
  const Model& m = s->certify_model();
  if (m.ByteSizeLong() > kMaxCertifyUploadBytes) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "certify_model: %d bytes (at most %d, kMaxCertifyUploadBytes)",
        m.ByteSizeLong(), kMaxCertifyUploadBytes));
  }
  if (m.version() < 0 || m.episodes() < 0) {
    return absl::InvalidArgumentError(
        absl::StrFormat("certify_model: version %d, episodes %d (allowed 0 "
                        "or more)",
                        m.version(), m.episodes()));
  }
  if (overrides.has_episodes() && overrides.episodes() != m.episodes()) {
    return absl::InvalidArgumentError(
        "episodes: set in a certify job (it trains nothing; the model's "
        "episodes are reported)");
  }
  EvalProtocol* ev = s->mutable_eval();
  if (ev->audit_every() > 0) {
    return absl::InvalidArgumentError(
        "eval.audit_every: set in a certify job (it has no buffer to audit)");
  }
  s->set_episodes(m.episodes());
  ev->set_certify_every(ev->snapshot_every());
  if (!s->has_layout()) *s->mutable_layout() = m.layout();
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<JobSpec> ResolveJobSpec(const JobSpec& overrides) {
  auto base =
      JobPreset(overrides.preset().empty() ? "standard" : overrides.preset());
  if (!base.ok()) return base.status();
  JobSpec s = *base;
  s.MergeFrom(overrides);
  if (!s.has_mode()) s.set_mode("scoe");
  if (!s.has_seed()) s.set_seed(1);
  if (!s.has_episodes()) s.set_episodes(10000);
  if (!s.has_eval_unit_size()) s.set_eval_unit_size(500);
  GaConfig* ga = s.mutable_ga();
  if (!ga->has_mu()) ga->set_mu(500);
  if (!ga->has_lambda()) ga->set_lambda(ga->mu());
  if (!ga->has_generations()) ga->set_generations(500);
  if (!ga->has_tournament()) ga->set_tournament(250);
  // A preset's or the default tournament is capped at mu (job.proto); an
  // explicit one is validated as given.
  if (!overrides.ga().has_tournament() && ga->tournament() > ga->mu()) {
    ga->set_tournament(ga->mu());
  }
  if (!ga->has_mutation_rate()) ga->set_mutation_rate(0.01);
  if (!ga->has_migration_rate()) ga->set_migration_rate(0.03);
  if (!ga->has_distinct()) ga->set_distinct(true);
  if (!ga->has_fitness()) ga->set_fitness("score");
  if (!ga->has_min_distance()) ga->set_min_distance(0);
  Curriculum* cur = s.mutable_curriculum();
  if (!cur->has_replay_fraction()) cur->set_replay_fraction(1.0);
  if (!cur->has_population_share()) cur->set_population_share(1.0);
  EvalProtocol* ev = s.mutable_eval();
  if (!ev->has_test_seed()) ev->set_test_seed(12345);
  if (!ev->has_test_count()) ev->set_test_count(1000);
  if (!ev->has_snapshot_every()) ev->set_snapshot_every(250);
  if (!ev->has_hardest_count()) ev->set_hardest_count(100);

  if (s.mode() != "scoe" && s.mode() != "random" && s.mode() != "certify") {
    return absl::InvalidArgumentError(absl::StrCat(
        "mode: '", s.mode(), "' (allowed: scoe, random, certify)"));
  }
  const bool certify_job = s.mode() == "certify";
  if (!certify_job && (s.has_certify_model() || !s.certify_onnx().empty())) {
    return absl::InvalidArgumentError(
        absl::StrCat("certify_model: set in a job of mode '", s.mode(),
                     "' (only mode certify takes a model)"));
  }
  if (certify_job) {
    if (auto st = ResolveCertifyJob(overrides, &s); !st.ok()) return st;
  }
  FieldChecker check;
  // A name is shown in lists and pages; a big one only costs memory and disk
  // (the server keeps every job's spec).
  if (s.name().size() > kMaxJobNameBytes) {
    check.Add(absl::InvalidArgumentError(absl::StrFormat(
        "name: %d bytes (at most %d)", s.name().size(), kMaxJobNameBytes)));
  }
  if (!certify_job) check.Range("episodes", s.episodes(), 1, 1e7);
  check.Range("eval_unit_size", s.eval_unit_size(), 1, 10000);
  check.Range("ga.mu", ga->mu(), 2, 100000);
  check.Range("ga.lambda", ga->lambda(), 1, 100000);
  check.Range("ga.generations", ga->generations(), 0, 100000);
  check.Range("ga.tournament", ga->tournament(), 1, ga->mu());
  check.Range("ga.mutation_rate", ga->mutation_rate(), 0, 1);
  check.Range("ga.migration_rate", ga->migration_rate(), 0, 1);
  check.Range("curriculum.replay_fraction", cur->replay_fraction(), 0, 1);
  if (!(cur->population_share() > 0 && cur->population_share() <= 1)) {
    check.Add(absl::InvalidArgumentError(absl::StrFormat(
        "curriculum.population_share: %g is out of range (allowed more than 0, "
        "up to 1)",
        cur->population_share())));
  }
  check.Range("eval.test_count", ev->test_count(), 1, 100000);
  check.Range("eval.snapshot_every", ev->snapshot_every(), 1, 1e7);
  check.Range("eval.hardest_count", ev->hardest_count(), 0, 100000);
  // Unset stays unset (off), so the resolved spec of a job without it keeps
  // its bytes.
  // The cadence of certify_every and audit_every: 0 = off, or a multiple of
  // snapshot_every.
  auto every = [&](const char* field, bool has, int value) {
    if (has && ev->snapshot_every() >= 1 &&
        (value < 0 || value > 1e7 || value % ev->snapshot_every() != 0)) {
      check.Add(absl::InvalidArgumentError(absl::StrFormat(
          "eval.%s: %d is out of range (allowed 0 = off, or a multiple of "
          "eval.snapshot_every %d up to 10000000)",
          field, value, ev->snapshot_every())));
    }
  };
  every("certify_every", ev->has_certify_every(), ev->certify_every());
  if (ev->has_certify_unit_size()) {
    check.Range("eval.certify_unit_size", ev->certify_unit_size(), 1, 100000);
  }
  every("audit_every", ev->has_audit_every(), ev->audit_every());
  if (ev->audit_every() > 0) {
    // Resolved only for jobs that audit, so every other job's resolved spec
    // keeps its bytes.
    if (!ev->has_audit_sample()) ev->set_audit_sample(1000);
    if (!ev->has_audit_top_share()) ev->set_audit_top_share(0.1);
  }
  if (ev->has_audit_sample() &&
      (ev->audit_sample() < 1 || ev->audit_sample() > 1000000)) {
    check.Add(absl::InvalidArgumentError(absl::StrFormat(
        "eval.audit_sample: %d is out of range (allowed 1 to 1000000)",
        ev->audit_sample())));
  }
  if (ev->has_audit_top_share() &&
      !(ev->audit_top_share() > 0 && ev->audit_top_share() <= 1)) {
    check.Add(absl::InvalidArgumentError(absl::StrFormat(
        "eval.audit_top_share: %g is out of range (allowed more than 0, up "
        "to 1)",
        ev->audit_top_share())));
  }
  if (!check.status().ok()) return check.status();

  if (certify_job) {
    // The model's own layout: a given one must be the same (it was set from
    // the model by ResolveCertifyJob when absent).
    auto own = LayoutFromProto(s.certify_model().layout());
    if (!own.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("certify_model.layout: ", own.status().message()));
    }
    auto given = LayoutFromProto(s.layout());
    if (!given.ok()) return given.status();
    if (!google::protobuf::util::MessageDifferencer::Equals(own->source,
                                                            given->source)) {
      return absl::InvalidArgumentError(
          "layout: not the layout of certify_model (a model is certified on "
          "its own layout; leave out layout)");
    }
    if (auto net = NetworkFromModel(s.certify_model(), *own); !net.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("certify_model: ", net.status().message()));
    }
  }
  if (!s.has_layout()) *s.mutable_layout() = DefaultLayout().source;
  auto layout = LayoutFromProto(s.layout());
  if (!layout.ok()) return layout.status();
  *s.mutable_layout() = layout->source;

  if (auto f = MakeFitness(ga->fitness(), *layout); !f.ok()) return f.status();
  const int max_distance = 2 * layout->num_obstacles;
  if (ga->min_distance() < 0 || ga->min_distance() > max_distance) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ga.min_distance: %d is out of range (allowed 0 to %d: twice the "
        "layout's %d obstacles)",
        ga->min_distance(), max_distance, layout->num_obstacles));
  }
  if (ga->min_distance() > 0 && !ga->distinct()) {
    return absl::InvalidArgumentError(absl::StrFormat(
        "ga.min_distance: %d keeps survivors apart, which needs ga.distinct "
        "(set ga.distinct: true, or ga.min_distance: 0 for plain truncation)",
        ga->min_distance()));
  }

  // A certify job runs no curriculum: resolved as mode random's (which
  // takes none).
  if (auto st = ResolveCurriculumSpec(certify_job ? "random" : s.mode(), cur);
      !st.ok()) {
    return st;
  }

  auto dqn = ResolveDqnConfig(s.dqn());
  if (!dqn.ok()) return dqn.status();
  *s.mutable_dqn() = *dqn;
  return s;
}

absl::StatusOr<JobSpec> ReadJobSpec(const std::string& path) {
  JobSpec spec;
  if (auto s = ReadTextProto(path, &spec); !s.ok()) return s;
  return spec;
}

}  // namespace scoe
