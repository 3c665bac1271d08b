# SCoE: scenario co-evolution for reinforcement learning. One build for
# everything: the libraries, the three binaries, tests and benchmarks.
cmake_minimum_required(VERSION 3.20)
project(scoe CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SCOE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SCOE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# The Python client's generated stubs (clients/python); off in the image.
option(SCOE_BUILD_PYTHON_CLIENT "Generate the scoe_client Python stubs" ON)
# The Python environment scoe_env (python/, docs/python.md) and the PyTorch
# example (examples/pytorch/), built when Debian's pybind11-dev is found.
option(SCOE_BUILD_PYTHON_ENV "Build the scoe_env Python module (pybind11)" ON)
# The libFuzzer targets (tests/fuzz/), with everything built under
# AddressSanitizer and UndefinedBehaviorSanitizer. Needs clang. The `fuzz`
# ctest label of a normal build configures such a build in <build>/fuzz.
option(SCOE_FUZZ "Build only the libFuzzer targets, instrumented (clang)" OFF)
# native: the build machine's instruction set (fastest here); portable: x86-64-v3
# (AVX2 + FMA), for images that run on other machines.
set(SCOE_ARCH "native" CACHE STRING "Instruction set: native or portable")
set_property(CACHE SCOE_ARCH PROPERTY STRINGS native portable)

if(SCOE_ARCH STREQUAL "native")
  add_compile_options(-march=native)
elseif(SCOE_ARCH STREQUAL "portable")
  add_compile_options(-march=x86-64-v3)
else()
  message(FATAL_ERROR "SCOE_ARCH must be 'native' or 'portable', got '${SCOE_ARCH}'")
endif()
# No contraction of a * b + c into an FMA behind the code's back: whether the
# compiler fuses depends on -march and on what it vectorises, so results
# would depend on the build. The network's kernels call fma explicitly.
add_compile_options(-ffp-contract=off)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
if(SCOE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SCOE_FUZZ needs clang (CXX=clang++), got ${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Asserts stay on; every sanitizer finding aborts, so libFuzzer saves it.
  set(CMAKE_CXX_FLAGS_RELEASE "-O1 -g")
  set(SCOE_SANITIZERS -fsanitize=address,undefined -fno-sanitize-recover=all
    -fno-omit-frame-pointer)
  add_compile_options(${SCOE_SANITIZERS} -fsanitize=fuzzer-no-link)
  add_link_options(${SCOE_SANITIZERS})
  set(SCOE_BUILD_TESTS OFF)
  set(SCOE_BUILD_BENCHMARKS OFF)
endif()

find_package(Threads REQUIRED)
find_package(absl REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CLI11 CONFIG REQUIRED)
# Debian's libonnx (1.12): the ONNX protobuf, checker and shape inference.
find_package(ONNX CONFIG REQUIRED)

include_directories(${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR})

add_subdirectory(proto)
add_subdirectory(common)
add_subdirectory(rpc)
add_subdirectory(flags)
add_subdirectory(client)
if(EXISTS ${CMAKE_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_SOURCE_DIR}/worker/CMakeLists.txt)
  add_subdirectory(worker)
endif()

# The simulated evaluators the load test and the capacity bench share.
if((SCOE_BUILD_TESTS OR SCOE_BUILD_BENCHMARKS) AND
   EXISTS ${CMAKE_SOURCE_DIR}/tests/testing/CMakeLists.txt)
  add_subdirectory(tests/testing)
endif()
if(SCOE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(SCOE_BUILD_TESTS)
  enable_testing()
endif()
if(SCOE_BUILD_PYTHON_CLIENT)
  add_subdirectory(clients/python)
endif()
if(SCOE_BUILD_PYTHON_ENV AND NOT SCOE_FUZZ)
  # Debian's interpreter, where python3-numpy and python3-torch install.
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python COMPONENTS Interpreter Development.Module)
  if(Python_FOUND)
    find_package(pybind11 CONFIG)
  endif()
  if(Python_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
    if(SCOE_BUILD_TESTS)
      add_subdirectory(examples/pytorch)
    endif()
  else()
    message(STATUS "Python headers or pybind11 not found (Debian's python3-dev, "
      "pybind11-dev): scoe_env not built")
  endif()
endif()
if(SCOE_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
  add_subdirectory(analysis)
endif()
if(SCOE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
