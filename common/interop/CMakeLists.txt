#scoe_interop : the project's models in other formats. ONNX import (a graph
#checked with Debian 's libonnx and mapped onto the project' s network, so
#everything downstream runs on its own kernels) and export(opset 13).
add_library(scoe_interop onnx_export.cc onnx_import.cc)
    target_link_libraries(scoe_interop PUBLIC scoe_learner scoe_base onnx
                              onnx_proto absl::flat_hash_map)
