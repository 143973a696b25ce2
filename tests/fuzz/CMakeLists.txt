# Fuzzing (docs/reliability.md "Fuzzing"). Each harness is one
# LLVMFuzzerTestOneInput:
#   fuzz_nrrd, fuzz_vtk_legacy, fuzz_vti, fuzz_metaimage  the volume readers
#   fuzz_tf       the transfer-function / ParaView preset parser
#   fuzz_request  vopt.v1 requests through the wire validation, executed on
#                 a tiny CPU scene (needs VOPT_BUILD_SERVICE for protobuf)
# VOPT_FUZZ=ON (clang): libFuzzer binaries, the whole tree instrumented
# (-fsanitize=fuzzer-no-link,address,undefined, set in the top CMakeLists);
# scripts/fuzz.sh builds and runs them. Otherwise (gcc, the normal build):
# each harness is linked with replay_main.cc as fuzz_<name>_replay. Either
# way ctest replays every committed corpus (tests/fuzz/corpus/<name>/,
# seeds and crash regressions) once: fuzz_replay_<name>, label fuzz.
set(VOPT_FUZZ_CORPORA ${CMAKE_CURRENT_SOURCE_DIR}/corpus)

function(vopt_fuzz_harness name)
  cmake_parse_arguments(H "" "" "SOURCES;LIBS;DEFS" ${ARGN})
  if(VOPT_FUZZ)
    set(target fuzz_${name})
    add_executable(${target} ${H_SOURCES})
    target_link_options(${target} PRIVATE -fsanitize=fuzzer)
    set(replay_cmd ${target} -runs=0 ${VOPT_FUZZ_CORPORA}/${name})
  else()
    set(target fuzz_${name}_replay)
    add_executable(${target} ${H_SOURCES} replay_main.cc)
    set(replay_cmd ${target} ${VOPT_FUZZ_CORPORA}/${name})
  endif()
  target_link_libraries(${target} PRIVATE ${H_LIBS})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/engine/src)
  target_compile_definitions(${target} PRIVATE ${H_DEFS})
  add_test(NAME fuzz_replay_${name} COMMAND ${replay_cmd})
  set_tests_properties(fuzz_replay_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
endfunction()

vopt_fuzz_harness(nrrd SOURCES volume_fuzz.cc LIBS vopt_io DEFS VOPT_FUZZ_READER=1)
vopt_fuzz_harness(vtk_legacy SOURCES volume_fuzz.cc LIBS vopt_io DEFS VOPT_FUZZ_READER=2)
vopt_fuzz_harness(vti SOURCES volume_fuzz.cc LIBS vopt_io DEFS VOPT_FUZZ_READER=3)
vopt_fuzz_harness(metaimage SOURCES volume_fuzz.cc LIBS vopt_io DEFS VOPT_FUZZ_READER=4)
vopt_fuzz_harness(tf SOURCES tf_fuzz.cc LIBS vopt_io vopt_engine)
if(VOPT_BUILD_SERVICE)
  vopt_fuzz_harness(request SOURCES request_fuzz.cc LIBS vopt_wire vopt_core vopt_engine vopt_io)
endif()
