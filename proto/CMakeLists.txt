# Generated C++ for every persisted and wire format.
file(GLOB SCOE_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
# The service protos also get gRPC stubs; they live in scoe_grpc below.
list(REMOVE_ITEM SCOE_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/scoe_service.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/health.proto ${CMAKE_CURRENT_SOURCE_DIR}/lab.proto)
set(SCOE_PROTO_SRCS)
set(SCOE_PROTO_HDRS)
foreach(proto ${SCOE_PROTOS})
  get_filename_component(name ${proto} NAME_WE)
  set(src ${CMAKE_BINARY_DIR}/proto/${name}.pb.cc)
  set(hdr ${CMAKE_BINARY_DIR}/proto/${name}.pb.h)
  add_custom_command(
    OUTPUT ${src} ${hdr}
    COMMAND ${Protobuf_PROTOC_EXECUTABLE}
      --proto_path=${CMAKE_SOURCE_DIR} --cpp_out=${CMAKE_BINARY_DIR} ${proto}
    DEPENDS ${proto})
  list(APPEND SCOE_PROTO_SRCS ${src})
  list(APPEND SCOE_PROTO_HDRS ${hdr})
endforeach()
add_library(scoe_proto ${SCOE_PROTO_SRCS} ${SCOE_PROTO_HDRS})
target_link_libraries(scoe_proto PUBLIC protobuf::libprotobuf)
# protoc's files each define the same file-local names (schemas, ...), so
# they never share a unity source (the image builds the rest as one).
set_target_properties(scoe_proto PROPERTIES UNITY_BUILD OFF)

# The wire protocol (scoe.v1) and the standard health protocol
# (grpc.health.v1): messages and gRPC stubs. The transport code around them
# is in rpc/. lab.proto (the Lab's JSON API) has no service but imports
# scoe_service.proto, so it is built here too.
set(SCOE_SVC_OUT)
foreach(name scoe_service health lab)
  set(out
    ${CMAKE_BINARY_DIR}/proto/${name}.pb.cc ${CMAKE_BINARY_DIR}/proto/${name}.pb.h
    ${CMAKE_BINARY_DIR}/proto/${name}.grpc.pb.cc ${CMAKE_BINARY_DIR}/proto/${name}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND ${Protobuf_PROTOC_EXECUTABLE}
      --proto_path=${CMAKE_SOURCE_DIR} --cpp_out=${CMAKE_BINARY_DIR}
      --grpc_out=${CMAKE_BINARY_DIR}
      --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
      ${CMAKE_CURRENT_SOURCE_DIR}/${name}.proto
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}.proto gRPC::grpc_cpp_plugin)
  list(APPEND SCOE_SVC_OUT ${out})
endforeach()
add_library(scoe_grpc ${SCOE_SVC_OUT})
target_link_libraries(scoe_grpc PUBLIC scoe_proto gRPC::grpc++)
set_target_properties(scoe_grpc PROPERTIES UNITY_BUILD OFF)
