# scoe_nn: the DQN's network, Adam and loss (float32, one thread), on this
# project's own GEMM kernels. One build holds all three kernel paths: each
# micro-kernel file gets its instruction set's flags (after the build's
# -march, so they win) and the path is picked at run time (numerics.h).
add_library(scoe_nn
  adam.cc
  gemm.cc
  layers.cc
  loss.cc
  microkernel_avx2.cc
  microkernel_avx512.cc
  microkernel_generic.cc
  network.cc
  numerics.cc
)
set_source_files_properties(microkernel_avx512.cc PROPERTIES
  COMPILE_OPTIONS "-mavx512f;-mfma;-Wno-maybe-uninitialized")
set_source_files_properties(microkernel_avx2.cc PROPERTIES
  COMPILE_OPTIONS "-mavx2;-mfma;-mno-avx512f")
# sqrt without errno (v >= 0 always), so the loop vectorises; sqrt and
# division stay correctly rounded, so the bits do not change.
set_source_files_properties(adam.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno")
target_link_libraries(scoe_nn PUBLIC
  Eigen3::Eigen
  absl::status
  absl::statusor
  absl::span
  absl::strings
  absl::str_format
  absl::raw_logging_internal
)
