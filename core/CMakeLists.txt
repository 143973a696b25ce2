# The scene core: scenes, timesteps, steering and fair scheduling over one
# engine; no transport (docs/design.md "Scene core").
add_library(vopt_core
  src/scene_core.cc
  src/scene_land.cc
  src/scene_queries.cc
  src/scene_settings.cc
  src/scene_state.cc
  src/steering.cc
  src/paced_sink.cc
  src/detail/engine_turns.cc
  src/detail/state_codec.cc
  src/detail/state_dir.cc
  src/detail/strand.cc
  src/detail/value_histogram.cc
  src/detail/view_cache.cc)
target_include_directories(vopt_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vopt_core PUBLIC vopt_engine vopt_model PRIVATE Threads::Threads)
target_compile_options(vopt_core PRIVATE -Wall -Wextra)
