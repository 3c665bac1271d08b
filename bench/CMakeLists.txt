add_executable(domain_bench domain_bench.cc)
target_link_libraries(domain_bench PRIVATE scoe_domain benchmark::benchmark)

add_executable(eval_bench eval_bench.cc)
target_link_libraries(eval_bench PRIVATE scoe_learn benchmark::benchmark)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/nn/CMakeLists.txt)
  add_subdirectory(nn)
endif()
