# The CLI: one command set over two backends. Local mode always; remote mode
# when the service (gRPC) is built.
find_package(CLI11 CONFIG REQUIRED)
add_library(vopt_cli_lib
  flags.cc
  output.cc
  local_backend.cc
  commands.cc
  report.cc
  options_doc.cc)
target_include_directories(vopt_cli_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vopt_cli_lib PUBLIC vopt_core vopt_engine vopt_io vopt_plot CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(vopt_cli_lib PRIVATE -Wall -Wextra)

add_executable(vopt main.cc)
target_link_libraries(vopt PRIVATE vopt_cli_lib)
target_compile_options(vopt PRIVATE -Wall -Wextra)
if(VOPT_BUILD_SERVICE AND TARGET vopt_client)
  target_sources(vopt PRIVATE remote_backend.cc remote_commands.cc)
  target_compile_definitions(vopt PRIVATE VOPT_WITH_REMOTE=1 VOPT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  target_link_libraries(vopt PRIVATE vopt_client)
endif()
