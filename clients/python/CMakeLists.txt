# scoe_client: Python stubs of every .proto, generated at build time into the
# package (clients/python/scoe_client/_gen, ignored by git) with protoc and
# the gRPC Python plugin (Debian's protobuf-compiler-grpc), and its ctest
# against a real server.
find_program(SCOE_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)
set(SCOE_PY_GEN ${CMAKE_CURRENT_SOURCE_DIR}/scoe_client/_gen)
file(GLOB SCOE_PY_PROTOS ${CMAKE_SOURCE_DIR}/proto/*.proto)
set(SCOE_PY_OUT)
foreach(proto ${SCOE_PY_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND SCOE_PY_OUT ${SCOE_PY_GEN}/proto/${name}_pb2.py)
endforeach()
list(APPEND SCOE_PY_OUT ${SCOE_PY_GEN}/proto/scoe_service_pb2_grpc.py)
add_custom_command(
  OUTPUT ${SCOE_PY_OUT}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SCOE_PY_GEN}
  COMMAND ${Protobuf_PROTOC_EXECUTABLE} --proto_path=${CMAKE_SOURCE_DIR}
    --python_out=${SCOE_PY_GEN} --grpc_python_out=${SCOE_PY_GEN}
    --plugin=protoc-gen-grpc_python=${SCOE_GRPC_PYTHON_PLUGIN} ${SCOE_PY_PROTOS}
  DEPENDS ${SCOE_PY_PROTOS}
  COMMENT "Generating the Python stubs of scoe_client")
add_custom_target(scoe_client_py ALL DEPENDS ${SCOE_PY_OUT})

if(SCOE_BUILD_TESTS)
  add_test(NAME python.scoe_client
    COMMAND /usr/bin/python3 -m unittest -v tests.test_client
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(python.scoe_client PROPERTIES TIMEOUT 180
    ENVIRONMENT "SCOE_BIN_DIR=${CMAKE_BINARY_DIR};PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}")
endif()
