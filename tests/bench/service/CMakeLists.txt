# Service benchmark: push throughput and per-call overhead over loopback.
add_executable(service_bench service_bench.cc remote_bench.cc)
target_link_libraries(service_bench PRIVATE vopt_server_lib vopt_client Threads::Threads)
# --engine cuda|cpu starts this build's vopt-server in another process
# (--server-bin overrides the path, e.g. on the device machine).
target_link_libraries(service_bench PRIVATE vopt_engine vopt_wire)
target_compile_definitions(service_bench PRIVATE VOPT_SERVER_BIN="$<TARGET_FILE:vopt-server>")
add_dependencies(service_bench vopt-server)
target_include_directories(service_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
# The steering at the simulation's pace: an AsyncPusher at several rates,
# watchers on the scene (tests/bench/service/pace_bench.cc).
add_executable(pace_bench pace_bench.cc)
target_link_libraries(pace_bench PRIVATE vopt_server_lib vopt_client vopt_engine Threads::Threads)
target_include_directories(pace_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
# Load and abuse (issue 36): header-only pushes, one client's full queue, a
# large render and a 48-client mix, each against the other clients' evals
# (tests/bench/service/abuse_bench.cc; --server-bin runs an executable).
find_package(spdlog REQUIRED)  # to quiet the in-process server's event lines
add_executable(abuse_bench abuse_bench.cc)
target_link_libraries(abuse_bench PRIVATE vopt_server_lib vopt_client vopt_engine vopt_proto spdlog::spdlog Threads::Threads)
target_include_directories(abuse_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
