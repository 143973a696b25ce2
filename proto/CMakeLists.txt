# The only place protoc runs; generated code lives in the build tree.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

add_library(vopt_proto
  ${CMAKE_CURRENT_SOURCE_DIR}/vopt/v1/view_optimiser.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/health/v1/health.proto
  ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1/reflection.proto)
set(VOPT_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${VOPT_PROTO_OUT})
protobuf_generate(TARGET vopt_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} ${Protobuf_INCLUDE_DIRS}
  PROTOC_OUT_DIR ${VOPT_PROTO_OUT})
protobuf_generate(TARGET vopt_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=\$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR} ${Protobuf_INCLUDE_DIRS}
  PROTOC_OUT_DIR ${VOPT_PROTO_OUT})
target_include_directories(vopt_proto PUBLIC ${VOPT_PROTO_OUT})
target_link_libraries(vopt_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
set_target_properties(vopt_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

# For the Python interop test and tools.
set(VOPT_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "vopt .proto root")

# Wire helpers shared by the server and the client library: proto <-> engine
# conversion (the CRC-32C of PushTimestep is the engine's, vopt/engine/crc32c.h).
add_library(vopt_wire src/convert.cc)
target_include_directories(vopt_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vopt_wire PUBLIC vopt_proto vopt_model vopt_engine vopt_io)
target_compile_options(vopt_wire PRIVATE -Wall -Wextra)
