# The PyTorch example (label `pytorch`, Debian's python3-torch): trains the
# small DQN of dqn.py through scoe_env, exports it to ONNX and judges it with
# `scoe certify --onnx` and `scoe suite run --onnx` (README, "Certify your own
# agent"). Both cores (certify's threads); 4 min 56 s of CPU, most of it
# training on one core (12 min 35 s of wall time measured at load 5 to 8.6,
# hence the long timeout). Its files go to <build>/examples/pytorch/out.
add_test(NAME pytorch.example
  COMMAND ${Python_EXECUTABLE} -m pytest -q -s -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/test_example.py)
set_tests_properties(pytorch.example PROPERTIES LABELS pytorch TIMEOUT 1800 PROCESSORS 2
  ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR};SCOE_EXAMPLE_OUT=${CMAKE_CURRENT_BINARY_DIR}/out;PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}")
