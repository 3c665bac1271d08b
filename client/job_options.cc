#include "client/job_options.h"

#include <algorithm>
#include <filesystem>
#include <limits>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "common/domain/layout.h"
#include "common/evolution/job_spec.h"
#include "flags/cli_flags.h"

namespace scoe::cli {

void JobOptions::Add(CLI::App* cmd, bool with_mode_and_seed) {
  cmd->add_option("--preset", preset,
                  "quick, standard (default), paper, robust or certified");
  cmd->add_option("--config", config,
                  "JobSpec textproto; its fields override the preset");
  if (with_mode_and_seed) {
    cmd->add_option("--mode", mode, "scoe (default) or random");
    flags::AddNumber<uint64_t>(cmd, "--seed", &seed, 0,
                               std::numeric_limits<uint64_t>::max(),
                               "The job's seed, 0..2^64-1");
  }
  // The ranges are ResolveJobSpec's and ResolveDqnConfig's for the fields.
  flags::AddNumber<int64_t>(cmd, "--episodes", &episodes, 1, 10000000,
                            "Training episodes in all, 1..10000000");
  flags::AddNumber(cmd, "--mu", &mu, 2, 100000,
                   "Population size, 2..100000 (lambda follows unless the "
                   "config sets it)");
  flags::AddNumber(cmd, "--generations", &generations, 0, 100000,
                   "Generations per resume, 0..100000");
  flags::AddNumber(cmd, "--learning-rate", &learning_rate, 1e-8, 1.0,
                   "Adam learning rate, 1e-8..1");
  cmd->add_option("--loop-rule", loop_rule,
                  "dqn.loop_rule, training only: off (default), mark, cut "
                  "(a greedy cycle in a training episode becomes a terminal "
                  "failure) or explore (it is broken by a random action); "
                  "docs/learning.md, The loop rule");
  cmd->add_option("--fitness", fitness,
                  "What the GA minimises: score (default), regret or failure");
  cmd->add_option("--curriculum", curriculum_kind,
                  "curriculum.kind in mode scoe: ga (default), plr, accel, "
                  "sfl or counterexample (docs/coevolution.md, Curricula)");
  cmd->add_option("--score", score,
                  "curriculum.score of plr, accel, sfl: regret, learnability, "
                  "pvl or maxmc");
  flags::AddNumber(cmd, "--replay-fraction", &replay_fraction, 0.0, 1.0,
                   "Share of SCoE training episodes that replay the population "
                   "(the rest are fresh random scenarios), 0..1 (default 1)");
  flags::AddNumber(cmd, "--min-distance", &min_distance, 0, 2 * kMaxObstacles,
                   "Minimum distance between survivors (cells in one obstacle "
                   "set only), 0..16, at most twice the layout's obstacles "
                   "(default 0: distinct survivors)");
  flags::AddNumber(cmd, "--certify-every", &certify_every, 0, 10000000,
                   "Certify the agent on every valid scenario after the "
                   "snapshot at every multiple of this many episodes (and "
                   "the last), a multiple of the snapshot interval, "
                   "0..10000000 (default 0: off)");
  flags::AddNumber(cmd, "--audit-every", &audit_every, 0, 10000000,
                   "Audit the approximate scores (learnability, pvl, maxmc) "
                   "against exact regret on the buffer and a fixed sample "
                   "after the snapshot at every multiple of this many "
                   "episodes (and the last), a multiple of the snapshot "
                   "interval, 0..10000000 (default 0: off; writes "
                   "audit.csv)");
  cmd->add_flag("--sealed-split", sealed_split,
                "eval.sealed_split: train only on the training half of the "
                "space (a fixed hash of each scenario); the sealed half is "
                "only reported (docs/coevolution.md, The sealed split)");
  cmd->add_option("--layout", layout,
                  "Layout textproto (default: the shipped layout)");
  flags::AddNumber(cmd, "--max-steps", &max_steps, 1, 10000,
                   "Episode length limit, 1..10000");
  cmd->add_option("--name", name, "A name for the job");
}

absl::StatusOr<JobSpec> JobOptions::Build() const {
  JobSpec spec;
  if (!config.empty()) {
    auto file = ReadJobSpec(config);
    if (!file.ok()) return file.status();
    spec = *file;
  }
  if (!preset.empty()) spec.set_preset(preset);
  if (!mode.empty()) spec.set_mode(mode);
  if (seed) spec.set_seed(*seed);
  if (episodes) spec.set_episodes(*episodes);
  if (mu) {
    spec.mutable_ga()->set_mu(*mu);
    if (!spec.ga().has_lambda()) spec.mutable_ga()->set_lambda(*mu);
    if (!spec.ga().has_tournament())
      spec.mutable_ga()->set_tournament(std::max(1, *mu / 2));
  }
  if (generations) spec.mutable_ga()->set_generations(*generations);
  if (learning_rate)
    spec.mutable_dqn()->set_learning_rate(static_cast<float>(*learning_rate));
  if (!loop_rule.empty()) spec.mutable_dqn()->set_loop_rule(loop_rule);
  if (!fitness.empty()) spec.mutable_ga()->set_fitness(fitness);
  if (!curriculum_kind.empty())
    spec.mutable_curriculum()->set_kind(curriculum_kind);
  if (!score.empty()) spec.mutable_curriculum()->set_score(score);
  if (replay_fraction)
    spec.mutable_curriculum()->set_replay_fraction(*replay_fraction);
  if (min_distance) spec.mutable_ga()->set_min_distance(*min_distance);
  if (certify_every) spec.mutable_eval()->set_certify_every(*certify_every);
  if (audit_every) spec.mutable_eval()->set_audit_every(*audit_every);
  if (sealed_split) spec.mutable_eval()->set_sealed_split(true);
  if (!name.empty()) spec.set_name(name);
  if (!layout.empty() || max_steps) {
    auto l = LoadLayout(layout);
    if (!l.ok()) return l.status();
    if (max_steps) {
      if (auto s = SetMaxSteps(*max_steps, &*l); !s.ok()) return s;
    }
    *spec.mutable_layout() = l->source;
  }
  return ResolveJobSpec(spec);
}

}  // namespace scoe::cli
