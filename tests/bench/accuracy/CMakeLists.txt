# The accuracy study (issue 5): `accuracy_study` regenerates docs/accuracy/;
# `accuracy_study --quick` (about a minute) is registered as a ctest.
if(TARGET vopt_plot)
  add_executable(accuracy_study accuracy_study.cc strategy_study.cc)
  target_link_libraries(accuracy_study PRIVATE vopt_plot vopt_engine vopt_io Threads::Threads)
  target_include_directories(accuracy_study PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(accuracy_study PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}"
                                                    VOPT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME accuracy_study_quick
           COMMAND accuracy_study --quick --out ${CMAKE_CURRENT_BINARY_DIR}/quick)
  set_tests_properties(accuracy_study_quick PROPERTIES LABELS "stress" TIMEOUT 300)
endif()
