# vopt-server: transport and lifecycle around the engine.
find_package(spdlog REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(OpenSSL REQUIRED)  # libcrypto: SHA-256 of --acl tokens

add_library(vopt_server_lib
  src/auth.cc
  src/core_convert.cc
  src/health.cc
  src/held_uploads.cc
  src/idle_watch.cc
  src/metrics.cc
  src/latency_recorder.cc
  src/push_reactor.cc
  src/reflection_v1.cc
  src/server.cc
  src/service.cc
  src/status_map.cc
  src/startup_checks.cc
  src/push_staging.cc)
target_include_directories(vopt_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vopt_server_lib
  PUBLIC vopt_core vopt_engine gRPC::grpc++
  PRIVATE vopt_wire vopt_io prometheus-cpp::core prometheus-cpp::pull spdlog::spdlog
          OpenSSL::Crypto Threads::Threads)
target_compile_options(vopt_server_lib PRIVATE -Wall -Wextra)

# The MPI service (vopt/server/mpi_server.h, `vopt-server --mpi`): rank 0
# serves over the MPI engine, every rank takes brick pushes; internals in
# src/mpi/.
if(VOPT_HAVE_MPI)
  add_library(vopt_server_mpi
    src/mpi/brick_ledger.cc
    src/mpi/brick_stage.cc
    src/mpi/leader_engine.cc
    src/mpi_server.cc)
  target_include_directories(vopt_server_mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(vopt_server_mpi PUBLIC vopt_server_lib vopt_engine_mpi PRIVATE spdlog::spdlog Threads::Threads)
  target_compile_options(vopt_server_mpi PRIVATE -Wall -Wextra)
endif()

add_executable(vopt-server src/main.cc)
find_package(CLI11 CONFIG REQUIRED)
target_link_libraries(vopt-server PRIVATE vopt_server_lib spdlog::spdlog CLI11::CLI11 Threads::Threads)
if(VOPT_HAVE_MPI)
  target_link_libraries(vopt-server PRIVATE vopt_server_mpi)
  target_compile_definitions(vopt-server PRIVATE VOPT_HAVE_MPI=1)
endif()
install(TARGETS vopt-server RUNTIME DESTINATION bin)
