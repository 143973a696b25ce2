# The model: the plain types every layer shares above the engine (a scene's
# settings, a steering answer's move). No core, no gRPC: the client library
# and the wire conversion link this instead of the scene core.
add_library(vopt_model src/scene_settings.cc src/steering_table.cc)
target_include_directories(vopt_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vopt_model PUBLIC vopt_engine)
target_compile_options(vopt_model PRIVATE -Wall -Wextra)
