#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz) with clang into build-fuzz/
# (VOPT_FUZZ=ON: -fsanitize=fuzzer,address,undefined) and runs each one,
# bounded, from its committed corpus (tests/fuzz/corpus/<name>/, read only;
# new inputs go to build-fuzz/corpus/<name>/, crashes to
# build-fuzz/artifacts/<name>/).
#
# CI (.ci/run): scripts/fuzz.sh            40 s per harness, 6 harnesses (~4 min)
# Long run:     VOPT_FUZZ_RUNS=1000000 VOPT_FUZZ_SECONDS=0 scripts/fuzz.sh
#               (>= 10^6 inputs each; the figures in docs/reliability.md)
# One harness:  scripts/fuzz.sh nrrd [more libFuzzer flags...]
# Environment: VOPT_FUZZ_SECONDS (per harness, default 40; 0 = no limit),
# VOPT_FUZZ_RUNS (inputs per harness, default unlimited), VOPT_FUZZ_DIR
# (the tree), VOPT_JOBS. A crash fails the script naming the artifact;
# turn it into tests/fuzz/corpus/<name>/crash_<what> with the fix.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${VOPT_FUZZ_DIR:-$root/build-fuzz}
jobs=${VOPT_JOBS:-$(nproc)}
seconds=${VOPT_FUZZ_SECONDS:-40}
runs=${VOPT_FUZZ_RUNS:--1}
all=(nrrd vtk_legacy vti metaimage tf request)
harnesses=("${all[@]}")
extra=()
if [ $# -gt 0 ]; then harnesses=("$1"); shift; extra=("$@"); fi

cxx=${VOPT_FUZZ_CXX:-clang++}
cc=${VOPT_FUZZ_CC:-clang}
launcher=()
if command -v ccache >/dev/null; then launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER="$cc" -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
  -DVOPT_FUZZ=ON -DVOPT_ENABLE_CUDA=OFF -DVOPT_BUILD_BENCH=OFF >/dev/null
targets=()
for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$build" -j "$jobs" --target "${targets[@]}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
rc=0
for h in "${harnesses[@]}"; do
  work="$build/corpus/$h"
  art="$build/artifacts/$h/"
  mkdir -p "$work" "$art"
  log="$build/fuzz_$h.log"
  echo "fuzz: $h (max ${seconds}s, runs $runs)"
  # -timeout: one input past 10 s is a hang; -rss_limit_mb / -malloc_limit_mb:
  # an input that makes the reader allocate over 2 GiB is a bug (a header
  # must not make a small file cost gigabytes).
  if "$build/tests/fuzz/fuzz_$h" "$work" "$root/tests/fuzz/corpus/$h" \
      -max_total_time="$seconds" -runs="$runs" -timeout=10 -rss_limit_mb=2560 -malloc_limit_mb=2048 \
      -artifact_prefix="$art" -print_final_stats=1 "${extra[@]}" >"$log" 2>&1; then
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$log" | sed "s/^/fuzz: $h /"
  else
    rc=1
    echo "fuzz: $h FAILED (log $log, artifacts $art):"
    tail -n 60 "$log"
  fi
done
exit $rc
