# vopt_plot: the pictures (sphere map, line plots, contact sheets, annotated
# views) drawn with cairo into an engine::Image. cairo stays private:
# vopt_engine does not depend on it.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
add_library(vopt_plot src/figure.cc src/line_plot.cc src/sphere_map.cc src/contact_sheet.cc src/annotate.cc)
target_include_directories(vopt_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(vopt_plot PUBLIC vopt_engine PRIVATE PkgConfig::CAIRO)
target_compile_options(vopt_plot PRIVATE -Wall -Wextra)
