// ONNX export: a scoe.Model as an ONNX model (opset 13, IR 7) that
// libonnx's checker accepts and other runtimes read: the input
// "observation" [N, 5, rows, cols] (N symbolic), Conv + Relu per conv layer,
// Flatten, Gemm + Relu, Gemm to "q_values" [N, 6]; weights as float
// initializers in the layouts ONNX uses (conv [out][in][kh][kw], dense
// [units][in] with transB = 1). The layout, version and episodes go into
// metadata_props, so ModelFromOnnx gives back the same model, parameter
// for parameter (every conversion is a permutation). Stateless.
#ifndef SCOE_COMMON_INTEROP_ONNX_EXPORT_H_
#define SCOE_COMMON_INTEROP_ONNX_EXPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "proto/dqn.pb.h"

namespace scoe {

// The serialized ONNX model of `model`. InvalidArgument when the model is not
// a valid one (its layout, network or parameter count); Internal when
// libonnx's checker refuses the result (a bug here).
absl::StatusOr<std::string> ModelToOnnx(const Model& model);

}  // namespace scoe

#endif  // SCOE_COMMON_INTEROP_ONNX_EXPORT_H_
