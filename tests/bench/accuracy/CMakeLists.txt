# The accuracy study (issue 5): `accuracy_study` regenerates docs/accuracy/;
# `accuracy_study --quick` (about a minute) is registered as a ctest.
if(TARGET vopt_plot)
  add_executable(accuracy_study accuracy_study.cc knob_report.cc strategy_study.cc gpu_cases.cc issue12_study.cc metric_study.cc preference_kit.cc)
  target_link_libraries(accuracy_study PRIVATE vopt_plot vopt_engine vopt_io Threads::Threads)
  target_include_directories(accuracy_study PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/client/examples)
  target_compile_definitions(accuracy_study PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}"
                                                    VOPT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_test(NAME accuracy_study_quick
           COMMAND accuracy_study --quick --out ${CMAKE_CURRENT_BINARY_DIR}/quick)
  set_tests_properties(accuracy_study_quick PROPERTIES LABELS "stress" TIMEOUT 300)
  # Issue 12's case set at smoke scale (32^3 volumes, 32^2 images): shard 1 of
  # 2 of two volumes' groups (3 cases), two strategies, one timed run; ~10 s.
  add_test(NAME accuracy_study_issue12_smoke
           COMMAND accuracy_study --cases issue12 --quick --volumes "hydrogen,bent" --sizes 32 --shard 1/2
                   --strategies "default (this,F256+P48@64^2" --reps 1 --out ${CMAKE_CURRENT_BINARY_DIR}/issue12-quick)
  set_tests_properties(accuracy_study_issue12_smoke PROPERTIES TIMEOUT 60 FIXTURES_SETUP issue12_csv)
  add_test(NAME accuracy_study_issue12_merge
           COMMAND accuracy_study --merge ${CMAKE_CURRENT_BINARY_DIR}/issue12-quick/issue12-cpu-shard1of2.csv
                   --out ${CMAKE_CURRENT_BINARY_DIR}/issue12-quick)
  set_tests_properties(accuracy_study_issue12_merge PROPERTIES TIMEOUT 30 FIXTURES_REQUIRED issue12_csv)
  add_test(NAME accuracy_study_metrics_smoke
           COMMAND accuracy_study --cases metrics --quick --volumes orbiting --out ${CMAKE_CURRENT_BINARY_DIR}/metrics-quick)
  set_tests_properties(accuracy_study_metrics_smoke PROPERTIES TIMEOUT 120)
endif()
