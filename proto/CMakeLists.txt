# The generated protobuf/gRPC code is its own target, gonio_proto, with the small format helpers
# (text-format parsing with line numbers, validation that names the bad field, defaults).
set(GONIO_PROTOS
  ${CMAKE_CURRENT_SOURCE_DIR}/gonio/material.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/gonio/sampling.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/gonio/capture.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/gonio/service.proto)

set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${GEN_DIR}/gonio)
set(GEN_SRCS)
foreach(p ${GONIO_PROTOS})
  get_filename_component(base ${p} NAME_WE)
  list(APPEND GEN_SRCS ${GEN_DIR}/gonio/${base}.pb.cc ${GEN_DIR}/gonio/${base}.grpc.pb.cc)
endforeach()
add_custom_command(
  OUTPUT ${GEN_SRCS}
  COMMAND protobuf::protoc
    --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
    --cpp_out=${GEN_DIR}
    --grpc_out=${GEN_DIR}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${GONIO_PROTOS}
  DEPENDS ${GONIO_PROTOS}
  COMMENT "protoc: gonio protos")

add_library(gonio_proto
  ${GEN_SRCS}
  material_io.cpp
  optical_constants.cpp
  optical_constants_library.cpp
  plan.cpp
  channel.cpp
  unknown_fields.cpp)
add_library(gonio::proto ALIAS gonio_proto)
target_include_directories(gonio_proto PUBLIC ${GEN_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include
                                       PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gonio_proto PUBLIC protobuf::libprotobuf gRPC::grpc++ absl::status absl::statusor absl::strings)
