// What the ONNX importer and exporter agree on: the names, opset and
// metadata keys of the graphs `scoe export` writes, which the importer reads
// back (docs/onnx.md describes the format for other producers).
#ifndef SCOE_COMMON_INTEROP_ONNX_FORMAT_H_
#define SCOE_COMMON_INTEROP_ONNX_FORMAT_H_

#include <cstdint>

namespace scoe::onnx_format {

// The opset of exported graphs (IR version 7 is opset 13's).
inline constexpr int64_t kExportOpset = 13;
inline constexpr int64_t kExportIrVersion = 7;
// Opsets of the default domain the importer reads: 9 (the oldest whose Gemm,
// Conv and Flatten the mapping covers) to 17 (the newest libonnx 1.12 knows).
inline constexpr int64_t kMinOpset = 9;
inline constexpr int64_t kMaxOpset = 17;

inline constexpr char kInputName[] = "observation";
inline constexpr char kOutputName[] = "q_values";
inline constexpr char kBatchDim[] = "N";

// metadata_props written by `scoe export`: the layout (a scoe.Layout
// textproto) the model was trained on, its version and training episodes.
inline constexpr char kLayoutKey[] = "scoe.layout";
inline constexpr char kVersionKey[] = "scoe.model_version";
inline constexpr char kEpisodesKey[] = "scoe.episodes";

// Largest ONNX file the importer reads (the largest project network,
// 6 x 512-filter 7x7 conv layers and a 4096-unit dense layer on a 64-cell
// grid, is about 800 MB).
inline constexpr int64_t kMaxFileBytes = int64_t{1} << 30;

}  // namespace scoe::onnx_format

#endif  // SCOE_COMMON_INTEROP_ONNX_FORMAT_H_
