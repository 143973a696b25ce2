# Benchmarks (not timed tests): run by hand, results in docs/benchmarks.md.
# stability_bench: the axis spike, roughness and rotation error of the best
# view per binning x sample_offset (--engine cpu|cuda; --quick about 1.5 min).
foreach(bench cpu_bench gpu_bench launch_model stability_bench)
  if(VOPT_BUILD_BENCH AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${bench}.cc)
    add_executable(${bench} ${bench}.cc)
    target_link_libraries(${bench} PRIVATE vopt_engine vopt_io Threads::Threads)
    target_include_directories(${bench} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
    target_compile_definitions(${bench} PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}")
  endif()
endforeach()
# gpu_bench measures the CUDA engine's variants build (kernel variants by
# environment, kernel timer); without CUDA it says so and exits.
if(TARGET gpu_bench AND TARGET vopt_engine_cuda_variants)
  target_link_libraries(gpu_bench PRIVATE vopt_engine_cuda_variants)
  target_compile_definitions(gpu_bench PRIVATE VOPT_GPU_BENCH_CUDA=1)
endif()
# Benchmarks of the scene core (steering, scheduling).
foreach(bench steering_bench scheduling_bench)
  add_executable(${bench} ${bench}.cc)
  target_link_libraries(${bench} PRIVATE vopt_core vopt_engine Threads::Threads)
  target_include_directories(${bench} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
endforeach()
# CRC-32C of PushTimestep (the engine's; no gRPC needed).
add_executable(crc32c_bench crc32c_bench.cc)
target_link_libraries(crc32c_bench PRIVATE vopt_engine)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/accuracy/CMakeLists.txt)
  add_subdirectory(accuracy)
endif()
if(VOPT_BUILD_BENCH AND VOPT_BUILD_SERVICE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/service/CMakeLists.txt)
  add_subdirectory(service)
endif()
# The MPI engine's exchange: bytes and time per view (mpirun -n N mpi_bench).
if(VOPT_BUILD_BENCH AND TARGET vopt_engine_mpi)
  add_executable(mpi_bench mpi_bench.cc)
  target_link_libraries(mpi_bench PRIVATE vopt_engine_mpi Threads::Threads)
  target_include_directories(mpi_bench PRIVATE ${CMAKE_SOURCE_DIR}/tests)
endif()
# The outside yardstick for the march: a minimal texture ray caster
# (docs/benchmarks.md "March against a minimal caster").
if(VOPT_BUILD_BENCH AND VOPT_HAVE_CUDA)
  add_executable(texture_caster texture_caster.cu)
  target_link_libraries(texture_caster PRIVATE vopt_engine vopt_io Threads::Threads)
  target_include_directories(texture_caster PRIVATE ${CMAKE_SOURCE_DIR}/tests ${CMAKE_SOURCE_DIR}/engine/include)
  target_compile_definitions(texture_caster PRIVATE VOPT_DATA_DIR="${VOPT_DATA_DIR}")
  # CMake 3.25 does not know nvcc 13's C++20 flag (engine/CMakeLists.txt).
  set_property(TARGET texture_caster PROPERTY CUDA_STANDARD)
  set_property(TARGET texture_caster PROPERTY CUDA_STANDARD_REQUIRED OFF)
  target_compile_options(texture_caster PRIVATE -std=c++20 -lineinfo)
endif()
