# vopt_client: the C++ client library and its C API.
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
add_library(vopt_client client.cc push.cc async_pusher.cc c_api.cc)
target_include_directories(vopt_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../include PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vopt_client PUBLIC vopt_model vopt_engine vopt_io PRIVATE vopt_wire vopt_proto gRPC::grpc++ Threads::Threads)
target_compile_options(vopt_client PRIVATE -Wall -Wextra)
