#!/usr/bin/env bash
# Sanitizer runs (docs/reliability.md "Sanitizers"):
#   asan  build-asan/: AddressSanitizer + UndefinedBehaviorSanitizer
#         (-fsanitize=address,undefined,float-cast-overflow
#         -fno-sanitize-recover=all, -O1 -g), no benchmark programs; runs
#         the whole ctest suite except labels gpu and slow and the Python
#         package's test (see below) (LeakSanitizer too, with
#         scripts/lsan.supp for system libraries' caches; label mpi without it).
#   tsan  build-tsan/: ThreadSanitizer; runs the server and scene-core
#         concurrency tests (service_test, metrics_test, scene_core_test,
#         steering_service_test, drain_test) with scripts/tsan.supp (only
#         uninstrumented system gRPC/abseil/protobuf, each justified there).
# Usage: scripts/sanitize.sh [asan|tsan|all] (default all). Trees go beside
# the source (VOPT_ASAN_DIR / VOPT_TSAN_DIR override); CUDA is off (the
# sanitizers do not see device code). Extra cmake arguments: VOPT_CMAKE_ARGS.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
what=${1:-all}
jobs=${VOPT_JOBS:-$(nproc)}
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
read -r -a extra <<<"${VOPT_CMAKE_ARGS:-}"

configure() {  # dir flags
  local dir=$1 flags=$2
  cmake -S "$root" -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
    -DVOPT_ENABLE_CUDA=OFF -DVOPT_BUILD_BENCH=OFF "${launcher[@]}" \
    "-DCMAKE_C_FLAGS=$flags" "-DCMAKE_CXX_FLAGS=$flags" \
    "-DCMAKE_EXE_LINKER_FLAGS=$flags" "-DCMAKE_SHARED_LINKER_FLAGS=$flags" "${extra[@]}"
}

run_asan() {
  local dir=${VOPT_ASAN_DIR:-$root/build-asan}
  local t0=$SECONDS
  configure "$dir" "-O1 -g -fno-omit-frame-pointer -fsanitize=address,undefined,float-cast-overflow -fno-sanitize-recover=all"
  cmake --build "$dir" -j "$jobs"
  echo "sanitize: asan build $((SECONDS - t0)) s"
  t0=$SECONDS
  # detect_leaks: LeakSanitizer too. The gtest discovery at build time ran
  # with the same options (from the environment of this script).
  # Label slow (Stress.MoreThanTwoToThe32Samples: 4.5e9 samples of plain
  # arithmetic on a 3x3x3 volume) is left to
  # scripts/test.sh: under ASan it ran past 6 minutes on a loaded 2-core machine without
  # finishing, more than the CI budget allows; it runs the kernels the
  # other stress tests run under ASan, only for longer (650 s when it did run,
  # before tests/CMakeLists.txt applied its label).
  # service_python_package is left to scripts/test.sh too: Python drives the
  # ASan-built CLI and server as subprocesses under its own waits (60 s for
  # `vopt follow` to steer a series), which ASan's slowdown overruns (3 of 80
  # failed so, 491 s); the C++ it reaches runs here through the service,
  # CLI and C API suites.
  (cd "$dir" && ctest --output-on-failure -j "$jobs" --timeout 3000 -LE 'gpu|slow|mpi' -E '^service_python_package$')
  # Label mpi runs without LeakSanitizer: OpenMPI keeps MPI_Init's tables
  # past MPI_Finalize, some allocated by components it has unloaded (their
  # stacks read "<unknown module>", so no suppression can name them).
  (cd "$dir" && ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=0" \
     ctest --output-on-failure --timeout 3000 -L mpi)
  echo "sanitize: asan tests $((SECONDS - t0)) s"
}

run_tsan() {
  local dir=${VOPT_TSAN_DIR:-$root/build-tsan}
  local t0=$SECONDS
  configure "$dir" "-O1 -g -fno-omit-frame-pointer -fsanitize=thread"
  cmake --build "$dir" -j "$jobs" --target service_test metrics_test scene_core_test steering_service_test drain_test vopt-server
  echo "sanitize: tsan build $((SECONDS - t0)) s"
  t0=$SECONDS
  local rc=0
  for t in service_test metrics_test scene_core_test steering_service_test drain_test; do
    echo "sanitize: tsan $t"
    (cd "$dir/tests" && "./$t") || rc=1
  done
  echo "sanitize: tsan tests $((SECONDS - t0)) s"
  return $rc
}

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:check_initialization_order=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# scripts/lsan.supp: fontconfig's process-lifetime caches (justified there).
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/scripts/lsan.supp:print_suppressions=0}
# second_deadlock_stack: both stacks of a lock-order report.
export TSAN_OPTIONS=${TSAN_OPTIONS:-halt_on_error=1:second_deadlock_stack=1:suppressions=$root/scripts/tsan.supp}

case $what in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  *) echo "usage: $0 [asan|tsan|all]" >&2; exit 2 ;;
esac
