find_package(GTest REQUIRED)
include(GoogleTest)

# Tests read the repository's data/ (volumes and TF, attribution in
# data/README.md); VOPT_TEST_DATA overrides it at run time (e.g. a copy
# carried to a GPU machine beside the binaries).
set(VOPT_DATA_DIR "${CMAKE_SOURCE_DIR}/data" CACHE PATH "Test volumes")

# vopt_add_test(NAME SOURCES... LIBS libs... [LABELS labels...])
function(vopt_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  foreach(src IN LISTS T_SOURCES)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
      return()  # an area whose tests are not written yet
    endif()
  endforeach()
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main Threads::Threads)
  target_compile_definitions(${name} PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}")
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  set(props "")
  if(T_LABELS)
    # One label: CMake 3.25's gtest_discover_tests flattens a list-valued
    # property, so a second label would become a property name.
    list(LENGTH T_LABELS n_labels)
    if(n_labels GREATER 1)
      message(FATAL_ERROR "vopt_add_test(${name}): one label only, got ${T_LABELS}")
    endif()
    set(props PROPERTIES LABELS ${T_LABELS})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 ${props})
endfunction()

vopt_add_test(kernels_test SOURCES kernels_test.cc kernels_estimator_test.cc LIBS vopt_engine)
vopt_add_test(mi_test SOURCES mi_test.cc LIBS vopt_engine)
vopt_add_test(view_metrics_test SOURCES view_metrics_test.cc LIBS vopt_engine)
vopt_add_test(engine_test SOURCES engine_test.cc LIBS vopt_engine vopt_io)
vopt_add_test(optimiser_test SOURCES optimiser_test.cc answer_confidence_test.cc top_views_test.cc LIBS vopt_engine vopt_io)
vopt_add_test(search_strategy_test SOURCES search_strategy_test.cc LIBS vopt_engine)
vopt_add_test(search_budget_test SOURCES search_budget_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(option_table_test SOURCES option_table_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(scene_core_test SOURCES scene_core_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(steering_pace_test SOURCES steering_pace_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(paced_sink_test SOURCES paced_sink_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(scene_settings_test SOURCES scene_settings_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(scene_state_test SOURCES scene_state_test.cc LIBS vopt_core vopt_engine)
vopt_add_test(golden_test SOURCES golden_test.cc LIBS vopt_engine vopt_io nlohmann_json::nlohmann_json)
if(TARGET golden_test)
  target_compile_definitions(golden_test PRIVATE VOPT_GOLDEN_JSON="${CMAKE_CURRENT_SOURCE_DIR}/golden/expected.json")
endif()
# The golden numbers are what the independent reference computes (numpy).
if(EXISTS /usr/bin/python3)
  add_test(NAME golden_reference_reproduces
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/golden/reference.py ${VOPT_DATA_DIR}
                   ${CMAKE_CURRENT_SOURCE_DIR}/golden/expected.json --check)
endif()
# deploy/Dockerfile installs what scripts/install_deps.sh installs, and its
# runtime stage the libraries the build links (a grep-level check).
if(EXISTS /usr/bin/python3)
  add_test(NAME deploy_lists_in_step
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/deploy_test.py ${CMAKE_SOURCE_DIR})
endif()
# The house's function length: no function over 120 lines (a brace-matching scan).
if(EXISTS /usr/bin/python3)
  add_test(NAME functions_fit_120_lines
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/function_length_test.py ${CMAKE_SOURCE_DIR}
                   engine core server model proto client)
endif()
# The preference kit's agreement script (docs/preference.md) on made-up rankings.
if(EXISTS /usr/bin/python3)
  add_test(NAME preference_agreement
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/preference_agreement_test.py ${CMAKE_SOURCE_DIR})
endif()
vopt_add_test(tf_io_test SOURCES tf_io_test.cc LIBS vopt_io)
# tf_io_test's reference colours are what this script computes from
# ParaView's formulas.
if(EXISTS /usr/bin/python3)
  add_test(NAME paraview_tf_reference_reproduces
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/golden/paraview_tf_reference.py
                   --check ${CMAKE_CURRENT_SOURCE_DIR}/tf_io_test.cc)
endif()
vopt_add_test(plot_test SOURCES plot_test.cc contact_sheet_test.cc LIBS vopt_plot vopt_io)
# File formats (volumes, transfer functions, PNG): the shipped data, files the
# tests write, the small files committed under data/formats (see its
# README.md) and, where VTK's Python module is installed (python3-paraview or
# python3-vtk9), files VTK writes at run time.
if(EXISTS /usr/bin/python3)
  set(VOPT_TEST_PYTHON /usr/bin/python3)
else()
  set(VOPT_TEST_PYTHON python3)
endif()
foreach(t io_test io_errors_test tf_file_test png_test io_nrrd_test io_vti_test io_metaimage_test)
  vopt_add_test(${t} SOURCES ${t}.cc LIBS vopt_io ZLIB::ZLIB)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE VOPT_TEST_FILES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                               VOPT_TEST_PYTHON="${VOPT_TEST_PYTHON}")
  endif()
endforeach()
target_compile_definitions(io_errors_test PRIVATE VOPT_FUZZ_CORPUS_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus")
# The conformance suite: CPU instantiation for CI, CUDA instantiation (label gpu).
vopt_add_test(conformance_test SOURCES conformance_test.cc conformance_work_test.cc conformance_estimator_test.cc conformance_metric_test.cc LIBS vopt_engine vopt_io)
vopt_add_test(conformance_gpu_test SOURCES conformance_test.cc conformance_work_test.cc conformance_estimator_test.cc conformance_metric_test.cc LIBS vopt_engine vopt_io LABELS gpu)
if(TARGET conformance_gpu_test)
  target_compile_definitions(conformance_gpu_test PRIVATE VOPT_CONFORMANCE_GPU=1)
endif()
# The same suite on gpu_bench's build of the CUDA engine, whose kernel variant
# VOPT_CUDA_HIST/BLOCK/ORDER choose (tests/bench/run_gpu.sh VARIANTS=1).
if(TARGET vopt_engine_cuda_variants)
  vopt_add_test(conformance_gpu_variants_test SOURCES conformance_test.cc conformance_work_test.cc conformance_estimator_test.cc conformance_metric_test.cc
                LIBS vopt_engine_cuda_variants vopt_engine vopt_io LABELS gpu)
  target_compile_definitions(conformance_gpu_variants_test PRIVATE VOPT_CONFORMANCE_GPU=1
                             VOPT_CONFORMANCE_CUDA_VARIANTS=1)
endif()
# The CLI as a user runs it (VOPT_CLI_PATH: this build's vopt; the source
# tree and the format samples for the tests that read them).
function(vopt_add_cli_test name)
  vopt_add_test(${name} SOURCES ${name}.cc LIBS vopt_engine vopt_io nlohmann_json::nlohmann_json)
  if(TARGET ${name} AND TARGET vopt)
    target_compile_definitions(${name} PRIVATE VOPT_CLI_PATH="$<TARGET_FILE:vopt>" VOPT_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                               VOPT_TEST_FILES_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/formats")
    add_dependencies(${name} vopt)
  endif()
endfunction()
vopt_add_cli_test(cli_test)
# Issue 38's CLI items (a scientist's first day): --deg, flat landscapes, the
# ambiguous .vti, the MI's image and estimator, "not converged", hidden data.
vopt_add_cli_test(cli_first_day_test)
# The search flags and docs/interface.md's table from the option table.
vopt_add_cli_test(cli_options_test)
# docs/spec.md §2's camera terms checked with a real VTK: vopt render's
# eye/focal point/view-up/view angle given to a vtkCamera, the silhouettes
# compared. Needs VTK's Python module (python3-paraview or python3-vtk9) and numpy (exit 77 = skipped, with the reason)
# and a display: without $DISPLAY it starts an Xvfb of its own (-displayfd).
if(TARGET vopt)
  add_test(NAME vtk_camera_test COMMAND ${VOPT_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/vtk_camera_test.py
           $<TARGET_FILE:vopt>)
  # One X test at a time (each starts its own Xvfb; a loaded CI run refused X connections when two overlapped).
  set_tests_properties(vtk_camera_test PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 RESOURCE_LOCK x_display)
endif()
if(VOPT_BUILD_SERVICE)
  vopt_add_test(crc32c_test SOURCES crc32c_test.cc LIBS vopt_engine)
  vopt_add_test(service_test SOURCES service_test.cc service_options_test.cc service_security_test.cc service_faults_test.cc LIBS vopt_server_lib vopt_client vopt_proto vopt_wire)
  # remote_backend.cc: the CLI's explanation of a remote failure (built into vopt itself, not vopt_cli_lib).
  vopt_add_test(drain_test SOURCES drain_test.cc ../client/cli/remote_backend.cc
                LIBS vopt_server_lib vopt_client vopt_proto vopt_cli_lib)
  vopt_add_test(c_api_tls_test SOURCES c_api_tls_test.cc LIBS vopt_server_lib vopt_client)
  vopt_add_test(best_n_service_test SOURCES best_n_service_test.cc LIBS vopt_server_lib vopt_client)
  vopt_add_test(metric_service_test SOURCES metric_service_test.cc LIBS vopt_server_lib vopt_client)
  vopt_add_test(option_wire_test SOURCES option_wire_test.cc LIBS vopt_server_lib vopt_client vopt_proto vopt_wire)
  vopt_add_test(steering_table_test SOURCES steering_table_test.cc LIBS vopt_core vopt_wire vopt_proto)
  vopt_add_test(scene_memory_test SOURCES scene_memory_test.cc LIBS vopt_server_lib vopt_client)
  vopt_add_test(steering_service_test SOURCES steering_service_test.cc LIBS vopt_server_lib vopt_client)
  vopt_add_test(load_test SOURCES load_test.cc LIBS vopt_server_lib vopt_client)
  if(TARGET vopt)
    vopt_add_test(push_kill_test SOURCES push_kill_test.cc LIBS vopt_server_lib vopt_client vopt_proto vopt_io)
    target_compile_definitions(push_kill_test PRIVATE VOPT_CLI_PATH="$<TARGET_FILE:vopt>")
    add_dependencies(push_kill_test vopt)
    # Issue 38's CLI items in remote mode.
    vopt_add_test(cli_first_day_remote_test SOURCES cli_first_day_remote_test.cc
                  LIBS vopt_server_lib vopt_client vopt_io nlohmann_json::nlohmann_json)
    target_compile_definitions(cli_first_day_remote_test PRIVATE VOPT_CLI_PATH="$<TARGET_FILE:vopt>")
    add_dependencies(cli_first_day_remote_test vopt)
  endif()
  # /metrics (--metrics-listen) and reflection v1; runs the vopt-server
  # executable for the exit on a taken metrics port.
  vopt_add_test(metrics_test SOURCES metrics_test.cc LIBS vopt_server_lib vopt_client vopt_proto)
  if(TARGET metrics_test AND TARGET vopt-server)
    target_compile_definitions(metrics_test PRIVATE VOPT_SERVER_PATH="$<TARGET_FILE:vopt-server>")
    add_dependencies(metrics_test vopt-server)
  endif()
  # Resumable pushes: a push broken by a cutting proxy continues from the
  # offset the server holds.
  vopt_add_test(push_resume_test SOURCES push_resume_test.cc LIBS vopt_server_lib vopt_client vopt_proto)
  # --state-dir through SIGKILLs: a vopt-server process killed at random
  # points through a series of pushes (docs/service.md "Durable state").
  vopt_add_test(durable_server_test SOURCES durable_server_test.cc LIBS vopt_client vopt_core vopt_engine)
  if(TARGET durable_server_test AND TARGET vopt-server)
    target_compile_definitions(durable_server_test PRIVATE VOPT_SERVER_PATH="$<TARGET_FILE:vopt-server>")
    add_dependencies(durable_server_test vopt-server)
  endif()
  # Issue 36 against a vopt-server process: an open --listen needs a token,
  # mutual TLS or --insecure-open; malformed PEMs are named; a .step of
  # another scene is skipped; steps do not go backwards; header-only pushes
  # take no memory and are bounded by the staging budget.
  vopt_add_test(server_safety_test SOURCES server_safety_test.cc LIBS vopt_server_lib vopt_client vopt_proto)
  if(TARGET server_safety_test AND TARGET vopt-server)
    target_compile_definitions(server_safety_test PRIVATE VOPT_SERVER_PATH="$<TARGET_FILE:vopt-server>")
    add_dependencies(server_safety_test vopt-server)
  endif()
  # Issue 36's fair shares against a vopt-server process: one client's full
  # queue does not refuse another client's query; pushes arriving back to
  # back leave another scene's queries their engine turns.
  vopt_add_test(fair_share_test SOURCES fair_share_test.cc LIBS vopt_server_lib vopt_client)
  if(TARGET fair_share_test AND TARGET vopt-server)
    target_compile_definitions(fair_share_test PRIVATE VOPT_SERVER_PATH="$<TARGET_FILE:vopt-server>")
    add_dependencies(fair_share_test vopt-server)
  endif()
  # The C API compiled as C, and the Python interop test, each against a
  # vopt-server started by tests/python/run_with_server.py.
  # Debian's python3 carries python3-grpcio; a python3 earlier on PATH (pyenv)
  # may not.
  # (a variable of its own, so other areas' Python3 lookups are untouched).
  if(EXISTS /usr/bin/python3)
    set(VOPT_SERVICE_PYTHON /usr/bin/python3)
  else()
    find_package(Python3 COMPONENTS Interpreter)
    set(VOPT_SERVICE_PYTHON ${Python3_EXECUTABLE})
  endif()
  # The C API compiled as C (client/examples/c_api_example.c).
  if(TARGET c_api_example AND VOPT_SERVICE_PYTHON)
    add_test(NAME service_c_api COMMAND ${VOPT_SERVICE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/run_with_server.py
             $<TARGET_FILE:vopt-server> -- $<TARGET_FILE:c_api_example> {address})
    set_tests_properties(service_c_api PROPERTIES TIMEOUT 60)
  endif()
  if(VOPT_SERVICE_PYTHON AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/python/interop_test.py)
    add_test(NAME service_python_interop COMMAND ${VOPT_SERVICE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/interop_test.py
             --server $<TARGET_FILE:vopt-server> --proto-dir ${CMAKE_SOURCE_DIR}/proto)
    set_tests_properties(service_python_interop PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77)
  endif()
  # The vopt Python package (client/python): installed into a fresh venv
  # (--system-site-packages, pip --no-build-isolation --no-deps --no-index)
  # and its pytest suite run against this vopt-server.
  if(VOPT_SERVICE_PYTHON AND TARGET vopt AND EXISTS ${CMAKE_SOURCE_DIR}/client/python/setup.py)
    add_test(NAME service_python_package COMMAND ${VOPT_SERVICE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/python_package_test.py
             --source ${CMAKE_SOURCE_DIR} --server $<TARGET_FILE:vopt-server> --cli $<TARGET_FILE:vopt>
             --work ${CMAKE_CURRENT_BINARY_DIR}/python_package)
    set_tests_properties(service_python_package PROPERTIES TIMEOUT 600 RESOURCE_LOCK x_display)
  endif()
  if(VOPT_SERVICE_PYTHON AND TARGET vopt)
    add_test(NAME service_cli_remote COMMAND ${VOPT_SERVICE_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/cli_remote_test.py
             --server $<TARGET_FILE:vopt-server> --vopt $<TARGET_FILE:vopt> --volume ${VOPT_DATA_DIR}/hydrogen.nrrd)
    set_tests_properties(service_cli_remote PROPERTIES TIMEOUT 180)
  endif()
endif()

add_subdirectory(bench)
add_subdirectory(fuzz)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/stress/CMakeLists.txt)
  add_subdirectory(stress)
endif()

# The MPI engine's suites (label mpi), each run under mpirun with 1, 2, 3, 4
# and 8 ranks, oversubscribed (CI has 2 cores). As root OpenMPI refuses to
# start without the two ALLOW_RUN_AS_ROOT variables.
if(VOPT_HAVE_MPI)
  # Root in CI containers; ranks yield while they wait (oversubscribed); no
  # cross-memory attach between ranks (containers often forbid ptrace).
  set(VOPT_MPI_TEST_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_mpi_yield_when_idle=1;OMPI_MCA_btl_vader_single_copy_mechanism=none")
  # vopt_add_mpi_test(NAME SOURCE RANKS n... [LIBS libs...])
  function(vopt_add_mpi_test name source)
    cmake_parse_arguments(T "" "" "RANKS;LIBS" ${ARGN})
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE vopt_engine_mpi ${T_LIBS} GTest::gtest Threads::Threads)
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${name} PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}")
    foreach(n IN LISTS T_RANKS)
      add_test(NAME ${name}_np${n}
               COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${n} --oversubscribe
                       ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${name}> ${MPIEXEC_POSTFLAGS})
      set_tests_properties(${name}_np${n} PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS 2
                           ENVIRONMENT "${VOPT_MPI_TEST_ENV}")
    endforeach()
  endfunction()
  vopt_add_mpi_test(mpi_equality_test mpi/mpi_equality_test.cc RANKS 1 2 3 4 8)
  vopt_add_mpi_test(mpi_errors_test mpi/mpi_errors_test.cc RANKS 1 3)
  # The in situ call on data/ split 2 x 2 x 1.
  vopt_add_mpi_test(mpi_in_situ_test mpi/mpi_in_situ_test.cc RANKS 4 LIBS vopt_io)
  # `mpirun -n 4 vopt-server --mpi` as a child process: bricks of the shared
  # volumes pushed to each rank give the plain CPU server's pose.
  if(TARGET vopt_server_mpi AND TARGET vopt-server)
    # One test (one mpirun for every case); the environment as a
    # comma-separated list (a ';' would split the definition).
    string(REPLACE ";" "," VOPT_MPI_TEST_ENV_LIST "${VOPT_MPI_TEST_ENV}")
    add_executable(mpi_server_test mpi/mpi_server_test.cc)
    target_link_libraries(mpi_server_test PRIVATE vopt_server_lib vopt_client vopt_engine_mpi vopt_io
                          GTest::gtest GTest::gtest_main Threads::Threads)
    target_include_directories(mpi_server_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(mpi_server_test PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}"
                               VOPT_SERVER_PATH="$<TARGET_FILE:vopt-server>" VOPT_MPIEXEC="${MPIEXEC_EXECUTABLE}"
                               VOPT_MPI_TEST_ENV="${VOPT_MPI_TEST_ENV_LIST}")
    add_dependencies(mpi_server_test vopt-server)
    add_test(NAME mpi_server_test_np4 COMMAND mpi_server_test)
    set_tests_properties(mpi_server_test_np4 PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS 2)
    # Rank 0's record of the bricks, without an MPI run.
    vopt_add_test(brick_ledger_test SOURCES mpi/brick_ledger_test.cc LIBS vopt_server_mpi LABELS mpi)
    target_include_directories(brick_ledger_test PRIVATE ${CMAKE_SOURCE_DIR}/server/src)
  endif()
  # The MPI example: each rank steps its own box of the bent tube (halo
  # exchange) and steers in situ; --check compares every pose with the
  # single engine's on the gathered field.
  if(TARGET bent_tube_sim_mpi)
    add_test(NAME bent_tube_sim_mpi_np4
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 4 --oversubscribe ${MPIEXEC_PREFLAGS}
                     $<TARGET_FILE:bent_tube_sim_mpi> --size 24 --frames 2 --every 6 --width 24 --height 24
                     --max-evals 12 --check)
    set_tests_properties(bent_tube_sim_mpi_np4 PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS 2
                         ENVIRONMENT "${VOPT_MPI_TEST_ENV}")
    # The same pushing each rank's brick to a 4-rank `vopt-server --mpi`:
    # the service's pose equals the in situ one every frame.
    if(TARGET vopt-server AND TARGET vopt_server_mpi AND EXISTS /usr/bin/python3)
      add_test(NAME bent_tube_sim_mpi_service_np4
               COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/run_with_server.py
                       --mpi ${MPIEXEC_EXECUTABLE} 4 $<TARGET_FILE:vopt-server> --
                       ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 4 --oversubscribe ${MPIEXEC_PREFLAGS}
                       $<TARGET_FILE:bent_tube_sim_mpi> --size 24 --frames 2 --every 6 --width 24 --height 24
                       --max-evals 12 --check --servers {servers})
      set_tests_properties(bent_tube_sim_mpi_service_np4 PROPERTIES LABELS mpi TIMEOUT 300 PROCESSORS 2
                           ENVIRONMENT "${VOPT_MPI_TEST_ENV}")
    endif()
  endif()
endif()
