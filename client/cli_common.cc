#include "client/cli_common.h"

#include <cstdio>

#include "absl/strings/str_cat.h"

namespace scoe::cli {

void LayoutOptions::Add(CLI::App* cmd, bool with_max_steps) {
  cmd->add_option("--layout", layout_path,
                  "Layout textproto file (default: the shipped layout)");
  if (with_max_steps) {
    cmd->add_option("--max-steps", max_steps,
                    "Episode length limit in actions, 1..10000 (default: the "
                    "layout's, 150)")
        ->check(CLI::Range(1, 10000));
  }
}

absl::StatusOr<FactoryLayout> LayoutOptions::Load() const {
  auto layout = LoadLayout(layout_path);
  if (!layout.ok()) return layout.status();
  if (max_steps != 0) {
    if (auto s = SetMaxSteps(max_steps, &*layout); !s.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("--max-steps ", max_steps, ": allowed 1 to 10000"));
    }
  }
  return layout;
}

int Fail(const absl::Status& status) {
  std::fprintf(stderr, "scoe: %s\n", std::string(status.message()).c_str());
  return kExitUsage;
}

namespace {
Runner& Selected() {
  static Runner* const selected = new Runner;
  return *selected;
}
}  // namespace

void SetRunner(CLI::App* cmd, Runner runner) {
  cmd->callback([runner = std::move(runner)]() { Selected() = runner; });
}

int RunSelected() { return Selected() ? Selected()() : kExitUsage; }

}  // namespace scoe::cli
