# scoe_env: the smart factory as a Python module (pybind11, Debian's
# pybind11-dev) for Debian's /usr/bin/python3 (where numpy and torch are),
# built into <build>/python/scoe_env*.so; docs/python.md. Its pytest suite
# runs from ctest with the label `python`.
pybind11_add_module(scoe_env MODULE scoe_env.cc)
target_link_libraries(scoe_env PRIVATE scoe_domain)
# The module is a shared object, so the static libraries it links are
# compiled position-independent (only these three; the binaries link them
# the same way, -fPIC costing them nothing measurable).
set_target_properties(scoe_domain scoe_base scoe_proto PROPERTIES
  POSITION_INDEPENDENT_CODE ON)

if(SCOE_BUILD_TESTS)
  add_test(NAME python.scoe_env
    COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
      ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.scoe_env PROPERTIES LABELS python TIMEOUT 300
    ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR};PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}")
  add_dependencies(scoe_env scoe)
endif()
