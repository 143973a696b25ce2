# Service benchmark: push throughput and per-call overhead over loopback.
add_executable(service_bench service_bench.cc)
target_link_libraries(service_bench PRIVATE vopt_server_lib vopt_client Threads::Threads)
