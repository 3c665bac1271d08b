# nn_bench: single-thread micro-benchmarks of common/nn (see nn_bench.cc),
# with the core's peak FMA rate measured by per-instruction-set files.
add_executable(nn_bench nn_bench.cc peak_fma_avx2.cc peak_fma_avx512.cc)
set_source_files_properties(peak_fma_avx512.cc PROPERTIES
  COMPILE_OPTIONS "-mavx512f;-mfma;-Wno-maybe-uninitialized")
set_source_files_properties(peak_fma_avx2.cc PROPERTIES
  COMPILE_OPTIONS "-mavx2;-mfma;-mno-avx512f")
target_link_libraries(nn_bench PRIVATE scoe_nn benchmark::benchmark)
