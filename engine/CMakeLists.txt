# The core: no gRPC, protobuf or spdlog, so its tests and benchmarks build
# here and run on a bare GPU machine.
add_library(vopt_engine
  src/status.cc
  src/crc32c.cc
  src/types.cc
  src/volume.cc
  src/transfer_function.cc
  src/transfer_function_check.cc
  src/camera_frame.cc
  src/mi.cc
  src/view_metrics.cc
  src/image.cc
  src/view_sets.cc
  src/optimiser.cc
  src/optimiser_table.cc
  src/option_spec.cc
  src/search_strategy.cc
  src/search_state.cc
  src/top_views.cc
  src/answer_confidence.cc
  src/reference.cc
  src/queries.cc
  src/presets.cc
  src/cpu/cpu_engine.cc
  src/factory.cc)
target_include_directories(vopt_engine PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/include
  ${CMAKE_CURRENT_SOURCE_DIR})  # "kernels/..." for both engines
target_include_directories(vopt_engine PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(vopt_engine PUBLIC Threads::Threads)
# One version for every program (the project's VERSION).
target_compile_definitions(vopt_engine PUBLIC VOPT_VERSION="${PROJECT_VERSION}")
# Bit-equal engines: no contraction of a*b+c into an FMA on the host either.
target_compile_options(vopt_engine PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-ffp-contract=off -Wall -Wextra>)

if(VOPT_HAVE_CUDA)
  # The CUDA engine (docs/gpu.md): the Engine class, the march kernel, the
  # MI kernels, device memory. Internals in src/cuda/detail/.
  set(VOPT_CUDA_SOURCES
    src/cuda/cuda_engine.cu
    src/cuda/march_kernel.cu
    src/cuda/mi_kernels.cu
    src/cuda/device_buffers.cu)
  function(vopt_cuda_options target)
    # CMake 3.25 does not know nvcc 13's C++20 flag: pass it ourselves.
    set_property(TARGET ${target} PROPERTY CUDA_STANDARD)
    set_property(TARGET ${target} PROPERTY CUDA_STANDARD_REQUIRED OFF)
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:-std=c++20>)
    # --fmad=false keeps the exact path's arithmetic equal to the CPU engine's.
    target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CUDA>:--fmad=false -lineinfo --expt-relaxed-constexpr>)
  endfunction()
  target_sources(vopt_engine PRIVATE ${VOPT_CUDA_SOURCES})
  vopt_cuda_options(vopt_engine)
  set_source_files_properties(src/factory.cc PROPERTIES COMPILE_DEFINITIONS VOPT_HAVE_CUDA=1)
  target_link_libraries(vopt_engine PUBLIC CUDA::cudart_static)

  # gpu_bench's build of the same sources (src/cuda/cuda_variants.h): the
  # kernel variants by environment (VOPT_CUDA_HIST/BLOCK/ORDER) and the kernel
  # timer. Benchmark-only: the production engine above has neither.
  if(VOPT_BUILD_TESTS)
    add_library(vopt_engine_cuda_variants STATIC ${VOPT_CUDA_SOURCES} src/cuda/variants.cu)
    vopt_cuda_options(vopt_engine_cuda_variants)
    target_compile_definitions(vopt_engine_cuda_variants PRIVATE VOPT_CUDA_VARIANTS=1)
    target_include_directories(vopt_engine_cuda_variants PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)  # "cuda/cuda_variants.h"
    target_link_libraries(vopt_engine_cuda_variants PUBLIC vopt_engine CUDA::cudart_static)
  endif()
endif()

if(VOPT_HAVE_MPI)
  # The MPI engine (vopt/engine/mpi.h; docs/design.md): internals in
  # src/mpi/detail/.
  add_library(vopt_engine_mpi
    src/mpi/decomposition.cc
    src/mpi/collectives.cc
    src/mpi/brick_volume.cc
    src/mpi/ray_chain.cc
    src/mpi/mpi_engine.cc
    src/mpi/best_view.cc)
  target_include_directories(vopt_engine_mpi PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(vopt_engine_mpi PUBLIC vopt_engine MPI::MPI_CXX MPI::MPI_C)
  target_compile_options(vopt_engine_mpi PRIVATE -ffp-contract=off -Wall -Wextra)
endif()

# File formats: volumes, transfer functions, PNG.
find_package(BZip2 REQUIRED)
add_library(vopt_io
  src/io/volume_io.cc
  src/io/io_common.cc
  src/io/data_io.cc
  src/io/nrrd_io.cc
  src/io/vtk_legacy_io.cc
  src/io/vti_io.cc
  src/io/metaimage_io.cc
  src/io/transfer_function_io.cc
  src/io/paraview_preset_io.cc
  src/io/colour_space.cc
  src/io/png_io.cc)
target_include_directories(vopt_io PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)  # "io/..." internal headers
target_link_libraries(vopt_io PUBLIC vopt_engine PRIVATE ZLIB::ZLIB BZip2::BZip2 PNG::PNG nlohmann_json::nlohmann_json)
target_compile_options(vopt_io PRIVATE -Wall -Wextra)
