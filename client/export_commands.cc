// `scoe export`: a model as an ONNX file (common/interop/onnx_export.h),
// which `scoe certify --onnx` and other ONNX runtimes read.
#include <cstdio>
#include <memory>
#include <string>

#include "absl/strings/str_cat.h"
#include "client/cli_common.h"
#include "common/base/text_proto.h"
#include "common/interop/onnx_export.h"

namespace scoe::cli {
namespace {

struct ExportArgs {
  std::string model;
  std::string onnx;
};

int RunExport(const ExportArgs& a) {
  Model model;
  if (auto s = ReadBinaryProto(a.model, &model); !s.ok()) return Fail(s);
  auto bytes = ModelToOnnx(model);
  if (!bytes.ok()) {
    return Fail(absl::Status(
        bytes.status().code(),
        absl::StrCat("model '", a.model, "': ", bytes.status().message())));
  }
  if (auto s = WriteFileAtomic(a.onnx, *bytes); !s.ok()) return Fail(s);
  std::printf("onnx: %s (%zu bytes, opset 13, %d parameters)\n", a.onnx.c_str(),
              bytes->size(), model.params_size());
  return 0;
}

}  // namespace

void AddExportCommands(CLI::App& app) {
  auto a = std::make_shared<ExportArgs>();
  auto* cmd = app.add_subcommand(
      "export",
      "Write a model as ONNX (opset 13; input observation [N, 5, rows, cols], "
      "output q_values [N, 6]; docs/onnx.md)");
  cmd->add_option("--model", a->model, "Model file (scoe.Model)")->required();
  cmd->add_option("--onnx", a->onnx, "Where to write the ONNX file")
      ->required();
  SetRunner(cmd, [a]() { return RunExport(*a); });
}

}  // namespace scoe::cli
