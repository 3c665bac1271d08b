// ONNX import: an ONNX model (a DQN exported by `scoe export`, or by another
// framework, e.g. torch.onnx.export) checked with libonnx's checker and
// shape inference, then mapped onto the project's own network, returned as
// a scoe.Model, so that certify, suites and replays run it unchanged on the
// project's kernels. Only graphs that are the project's network can be
// mapped (docs/onnx.md): a chain from the observation [N, 5, rows, cols]
// through 1..6 ReLU conv layers (or none: an MLP), a flatten, one ReLU dense
// layer and a linear output of 6 Q-values. Anything else is refused before a
// model exists, with an error naming the node, its op and what is allowed.
// Stateless functions; safe from any thread.
#ifndef SCOE_COMMON_INTEROP_ONNX_IMPORT_H_
#define SCOE_COMMON_INTEROP_ONNX_IMPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "common/domain/layout.h"
#include "proto/dqn.pb.h"

namespace scoe {

// The ops the importer maps, in the order docs/onnx.md lists them.
inline constexpr char kOnnxAllowedOps[] =
    "Conv, Relu, Flatten, Reshape, Gemm, MatMul, Add, Constant, Identity, "
    "Transpose (of a constant)";

// The model of the serialized ONNX `bytes` on a layout: `layout` when given,
// else the layout `scoe export` stored in the file's metadata, else the
// default layout. A given layout must equal a stored one. The model's
// version and episodes come from the metadata (0 when absent).
// InvalidArgument for every refusal (a corrupt file included).
absl::StatusOr<Model> ModelFromOnnx(absl::string_view bytes,
                                    const FactoryLayout* layout = nullptr);

// Reads `path` (at most onnx_format::kMaxFileBytes) and imports it; errors
// start with "onnx '<path>': ".
absl::StatusOr<Model> ReadOnnxModel(const std::string& path,
                                    const FactoryLayout* layout = nullptr);

}  // namespace scoe

#endif  // SCOE_COMMON_INTEROP_ONNX_IMPORT_H_
