# The PyTorch example (label `pytorch`, Debian's python3-torch): trains the
# small DQN of dqn.py through scoe_env, exports it to ONNX and judges it with
# `scoe certify --onnx` and `scoe suite run --onnx` (README, "Certify your own
# agent"). It uses both cores (certify's threads), about 5 to 9 minutes; its files go to
# <build>/examples/pytorch/out.
add_test(NAME pytorch.example
  COMMAND ${Python_EXECUTABLE} -m pytest -q -s -p no:cacheprovider
    ${CMAKE_CURRENT_SOURCE_DIR}/test_example.py)
set_tests_properties(pytorch.example PROPERTIES LABELS pytorch TIMEOUT 900 PROCESSORS 2
  ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR};SCOE_EXAMPLE_OUT=${CMAKE_CURRENT_BINARY_DIR}/out;PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}")
