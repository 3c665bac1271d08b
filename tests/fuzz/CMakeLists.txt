# libFuzzer targets, one per parser (configured with -DSCOE_FUZZ=ON and clang;
# the whole build is then instrumented with ASan + UBSan, see the top-level
# CMakeLists.txt). tests/fuzz/run_fuzz.sh builds and runs them for the `fuzz`
# ctest label of the normal build.
set(SCOE_FUZZ_TARGETS scenario actions layout job_spec suite model learner_state hub
  sweep hardest optima_cache onnx)
set(fuzz_scenario_src scenario_fuzz.cc)
set(fuzz_actions_src plan_fuzz.cc)
set(fuzz_layout_src layout_fuzz.cc)
set(fuzz_job_spec_src job_spec_fuzz.cc)
set(fuzz_suite_src suite_fuzz.cc)
set(fuzz_model_src model_fuzz.cc)
set(fuzz_learner_state_src learner_state_fuzz.cc)
set(fuzz_hub_src hub_fuzz.cc)
set(fuzz_sweep_src sweep_fuzz.cc)
set(fuzz_hardest_src hardest_fuzz.cc)
set(fuzz_optima_cache_src optima_cache_fuzz.cc)
set(fuzz_onnx_src onnx_fuzz.cc)
add_custom_target(scoe_fuzz_all)
foreach(t ${SCOE_FUZZ_TARGETS})
  add_executable(fuzz_${t} ${fuzz_${t}_src})
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  if(t STREQUAL "hub")
    target_link_libraries(fuzz_${t} PRIVATE scoe_fuzz_hub)
  elseif(t STREQUAL "onnx")
    target_link_libraries(fuzz_${t} PRIVATE scoe_interop)
  else()
    target_link_libraries(fuzz_${t} PRIVATE scoe_experiment)
  endif()
  add_dependencies(scoe_fuzz_all fuzz_${t})
endforeach()
# The Hub (its parts and its metrics) without the gRPC services.
find_package(prometheus-cpp CONFIG REQUIRED)
include(${CMAKE_SOURCE_DIR}/server/hub_sources.cmake)
add_library(scoe_fuzz_hub ${SCOE_HUB_SOURCES})
target_link_libraries(scoe_fuzz_hub PUBLIC scoe_experiment scoe_rpc absl::synchronization
  prometheus-cpp::core)
