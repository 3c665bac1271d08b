#include "client/job_options.h"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>

#include "absl/strings/str_cat.h"
#include "common/job_spec.h"
#include "common/layout.h"

namespace scoe::cli {

void JobOptions::Add(CLI::App* cmd, bool with_mode_and_seed) {
  cmd->add_option("--preset", preset, "quick, standard (default) or paper");
  cmd->add_option("--config", config,
                  "JobSpec textproto; its fields override the preset");
  if (with_mode_and_seed) {
    cmd->add_option("--mode", mode, "scoe (default) or random");
    cmd->add_option("--seed", seed, "The job's seed")
        ->each([this](const std::string&) { seed_set = true; });
  }
  cmd->add_option("--episodes", episodes, "Training episodes in all");
  cmd->add_option("--mu", mu,
                  "Population size (lambda follows unless the config sets it)");
  cmd->add_option("--generations", generations, "Generations per resume")
      ->each([this](const std::string&) { generations_set = true; });
  cmd->add_option("--learning-rate", learning_rate, "Adam learning rate");
  cmd->add_option("--layout", layout,
                  "Layout textproto (default: the shipped layout)");
  cmd->add_option("--max-steps", max_steps, "Episode length limit, 1..10000")
      ->check(CLI::Range(1, 10000));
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
  if (seed_set) spec.set_seed(seed);
  if (episodes != 0) spec.set_episodes(episodes);
  if (mu != 0) {
    spec.mutable_ga()->set_mu(mu);
    if (!spec.ga().has_lambda()) spec.mutable_ga()->set_lambda(mu);
    if (!spec.ga().has_tournament())
      spec.mutable_ga()->set_tournament(std::max(1, mu / 2));
  }
  if (generations_set) spec.mutable_ga()->set_generations(generations);
  if (learning_rate != 0)
    spec.mutable_dqn()->set_learning_rate(static_cast<float>(learning_rate));
  if (!name.empty()) spec.set_name(name);
  if (!layout.empty() || max_steps != 0) {
    auto l = LoadLayout(layout);
    if (!l.ok()) return l.status();
    if (max_steps != 0) {
      if (auto s = SetMaxSteps(max_steps, &*l); !s.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("--max-steps ", max_steps, ": allowed 1 to 10000"));
      }
    }
    *spec.mutable_layout() = l->source;
  }
  return ResolveJobSpec(spec);
}

absl::Status MakeDirs(const std::string& path) {
  std::string cur;
  for (size_t i = 0; i <= path.size(); ++i) {
    if (i == path.size() || path[i] == '/') {
      if (!cur.empty() && ::mkdir(cur.c_str(), 0755) != 0 && errno != EEXIST) {
        return absl::PermissionDeniedError(
            absl::StrCat("cannot create '", cur, "': ", std::strerror(errno)));
      }
    }
    if (i < path.size()) cur += path[i];
  }
  return absl::OkStatus();
}

}  // namespace scoe::cli
