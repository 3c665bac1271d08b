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
#include "proto/dqn.pb.h"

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

// `--model FILE` (a scoe.Model) or `--onnx FILE` (an ONNX model, mapped onto
// the project's network by common/interop/onnx_import.h): the agent a command
// plays. Exactly one is required unless `required` is false.
struct ModelOptions {
  std::string model_path;
  std::string onnx_path;
  void Add(CLI::App* cmd, bool required = true);
  bool given() const { return !model_path.empty() || !onnx_path.empty(); }
  // The file named, for messages and reports.
  const std::string& path() const {
    return onnx_path.empty() ? model_path : onnx_path;
  }
  // An ONNX file plays on `layout` when given, else on the layout stored in
  // it, else on the default layout (ModelFromOnnx).
  absl::StatusOr<Model> Load(const FactoryLayout* layout = nullptr) const;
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
void AddExportCommands(CLI::App& app);
void AddSweepCommands(CLI::App& app);
void AddImitateCommands(CLI::App& app);

}  // namespace scoe::cli

#endif  // SCOE_CLIENT_CLI_COMMON_H_
