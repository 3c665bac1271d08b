// Shared pieces of the `scoe` command line: options every command takes, and
// the exit-code convention (0 ok, 1 a negative answer such as an invalid
// scenario or a failed job, 2 malformed input or a runtime error).
#ifndef SCOE_CLIENT_CLI_COMMON_H_
#define SCOE_CLIENT_CLI_COMMON_H_

#include <functional>
#include <optional>
#include <string>

#include "CLI/CLI.hpp"
#include "absl/status/statusor.h"
#include "common/domain/layout.h"

namespace scoe::cli {

inline constexpr int kExitNo = 1;
inline constexpr int kExitUsage = 2;

// `--layout FILE` and `--max-steps N`.
struct LayoutOptions {
  std::string layout_path;
  std::optional<int> max_steps;  // not given: the layout's own
  void Add(CLI::App* cmd, bool with_max_steps = true);
  absl::StatusOr<FactoryLayout> Load() const;
};

// Prints "scoe: <message>" to stderr and returns kExitUsage.
int Fail(const absl::Status& status);

// Each command's body runs after parsing and returns the exit code.
using Runner = std::function<int()>;
void SetRunner(CLI::App* cmd, Runner runner);
// Runs the command that parsing selected.
int RunSelected();

void AddDomainCommands(CLI::App& app);
void AddLearnCommands(CLI::App& app);
void AddRunCommands(CLI::App& app);
void AddSuiteCommands(CLI::App& app);
void AddCertifyCommands(CLI::App& app);
void AddSweepCommands(CLI::App& app);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_CLI_COMMON_H_
