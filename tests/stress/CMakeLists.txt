# Numerical stress suite (issue 5) and the reference/presets unit tests.
# vopt_add_test resolves sources against this folder.
vopt_add_test(stress_test SOURCES stress_test.cc LIBS vopt_engine LABELS stress)
if(TARGET stress_test)
  target_include_directories(stress_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
endif()
vopt_add_test(reference_test SOURCES reference_test.cc LIBS vopt_engine vopt_cli_lib LABELS stress)
if(TARGET reference_test)
  target_include_directories(reference_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
endif()
vopt_add_test(big_count_test SOURCES big_count_test.cc LIBS vopt_engine LABELS slow)
# The axis-view spike of nearest binning with centred samples, and its
# absence under linear binning with R2 offsets (a few seconds).
vopt_add_test(stability_test SOURCES stability_test.cc LIBS vopt_engine LABELS stress)
if(TARGET stability_test)
  target_include_directories(stability_test PRIVATE ${CMAKE_SOURCE_DIR}/tests)
endif()
