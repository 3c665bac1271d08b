#include "client/cli_common.h"

#include <cstdio>

#include "absl/strings/str_cat.h"
#include "common/base/text_proto.h"
#include "common/interop/onnx_import.h"
#include "flags/cli_flags.h"

namespace scoe::cli {

void LayoutOptions::Add(CLI::App* cmd, bool with_max_steps) {
  cmd->add_option("--layout", layout_path,
                  "Layout textproto file (default: the shipped layout)");
  if (with_max_steps) {
    flags::AddNumber(cmd, "--max-steps", &max_steps, 1, 10000,
                     "Episode length limit in actions, 1..10000 (default: the "
                     "layout's, 150)");
  }
}

absl::StatusOr<FactoryLayout> LayoutOptions::Load() const {
  auto layout = LoadLayout(layout_path);
  if (!layout.ok()) return layout.status();
  if (max_steps.has_value()) {
    // The flag's range is SetMaxSteps's, so this only fails on a bug.
    if (auto s = SetMaxSteps(*max_steps, &*layout); !s.ok()) return s;
  }
  return layout;
}

void ModelOptions::Add(CLI::App* cmd, bool required) {
  CLI::Option_group* agent =
      cmd->add_option_group("agent", required ? "The agent (exactly one)"
                                              : "The agent (at most one)");
  agent->add_option("--model", model_path, "Model file (scoe.Model)");
  agent->add_option(
      "--onnx", onnx_path,
      "ONNX model file instead (from `scoe export` or e.g. torch.onnx.export; "
      "mapped onto the project's network, see docs/onnx.md)");
  if (required) {
    agent->require_option(1);
  } else {
    agent->require_option(0, 1);
  }
}

absl::StatusOr<Model> ModelOptions::Load(const FactoryLayout* layout) const {
  if (!onnx_path.empty()) return ReadOnnxModel(onnx_path, layout);
  Model model;
  if (auto s = ReadBinaryProto(model_path, &model); !s.ok()) return s;
  return model;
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
