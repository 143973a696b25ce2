cmake_minimum_required(VERSION 3.25)
project(vopt VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(VOPT_ENABLE_CUDA "AUTO" CACHE STRING "Build the CUDA engine: AUTO (when nvcc is found), ON or OFF")
set_property(CACHE VOPT_ENABLE_CUDA PROPERTY STRINGS AUTO ON OFF)
option(VOPT_BUILD_SERVICE "Build the gRPC server, client library and remote CLI (needs gRPC and Protobuf)" ON)
option(VOPT_BUILD_TESTS "Build the tests and benchmarks" ON)
# The benchmark programs (tests/bench: cpu_bench, gpu_bench, launch_model,
# service_bench); the accuracy study's quick ctest is built either way. The
# sanitizer trees (scripts/sanitize.sh) turn this off.
option(VOPT_BUILD_BENCH "Build the benchmark programs (needs VOPT_BUILD_TESTS)" ON)
# libFuzzer harnesses (tests/fuzz; clang only). Without it (or under gcc)
# the harnesses build as corpus-replay drivers, run as ctests (label fuzz).
option(VOPT_FUZZ "Build the libFuzzer harnesses (clang; -fsanitize=fuzzer,address,undefined)" OFF)

# CUDA: AUTO turns it on only when a CUDA compiler is found.
set(VOPT_HAVE_CUDA OFF)
if(NOT VOPT_ENABLE_CUDA STREQUAL "OFF")
  if(NOT DEFINED CMAKE_CUDA_COMPILER AND EXISTS /usr/local/cuda/bin/nvcc)
    set(CMAKE_CUDA_COMPILER /usr/local/cuda/bin/nvcc)
  endif()
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)  # never "native": it fails with no GPU
    endif()
    enable_language(CUDA)
    set(CMAKE_CUDA_STANDARD 20)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    set(CMAKE_CUDA_RUNTIME_LIBRARY Static)
    find_package(CUDAToolkit REQUIRED)
    set(VOPT_HAVE_CUDA ON)
  elseif(VOPT_ENABLE_CUDA STREQUAL "ON")
    message(FATAL_ERROR "VOPT_ENABLE_CUDA=ON but no CUDA compiler was found")
  endif()
endif()
# MPI: the MPI engine (engine/src/mpi) and its tests, when MPI is found
# (AUTO) or demanded (ON).
set(VOPT_ENABLE_MPI "AUTO" CACHE STRING "Build the MPI engine: AUTO (when MPI is found), ON or OFF")
set_property(CACHE VOPT_ENABLE_MPI PROPERTY STRINGS AUTO ON OFF)
set(VOPT_HAVE_MPI OFF)
if(NOT VOPT_ENABLE_MPI STREQUAL "OFF")
  find_package(MPI COMPONENTS C CXX)
  if(MPI_FOUND)
    set(VOPT_HAVE_MPI ON)
  elseif(VOPT_ENABLE_MPI STREQUAL "ON")
    message(FATAL_ERROR "VOPT_ENABLE_MPI=ON but MPI was not found (Debian: libopenmpi-dev)")
  endif()
endif()
message(STATUS "vopt: CUDA engine ${VOPT_HAVE_CUDA}, MPI engine ${VOPT_HAVE_MPI}, service ${VOPT_BUILD_SERVICE}")

if(VOPT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "VOPT_FUZZ=ON needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
  endif()
  # Coverage for libFuzzer and the sanitizers in every library the harnesses
  # link; the harnesses add -fsanitize=fuzzer at link (tests/fuzz).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined,float-cast-overflow -fno-sanitize-recover=undefined,float-cast-overflow
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_subdirectory(engine)
add_subdirectory(model)
add_subdirectory(core)
if(VOPT_BUILD_SERVICE)
  add_subdirectory(proto)
  add_subdirectory(server)
endif()
add_subdirectory(client)

if(VOPT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
