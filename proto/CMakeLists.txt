# Generated C++ for every persisted and wire format.
file(GLOB SCOE_PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/*.proto)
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
