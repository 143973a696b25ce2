#!/usr/bin/env bash
# Runs the CUDA conformance tests and the GPU benchmarks on the device
# machine in one call. Expects the binaries and data in .carry/ (see
# docs/gpu.md); logs go to $OUT (or ./gpu-out).
#   tests/bench/run_gpu.sh [bench args...]
set -u
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
export VOPT_TEST_DATA=${VOPT_TEST_DATA:-.carry/data}
BIN=${BIN:-.carry/bin}
{
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm,clocks.sm,power.limit --format=csv
  date -u +%FT%TZ
  cat .carry/COMMIT 2>/dev/null
} 2>&1 | tee "$OUT/card.txt"
if [ "${SKIP_TESTS:-0}" != 1 ]; then
  set -o pipefail
  "$BIN/conformance_gpu_test" --gtest_brief=1 2>&1 | tee "$OUT/tests.log"
  echo "conformance_gpu_test rc=$?"
  set +o pipefail
fi
if [ "${SKIP_BENCH:-0}" != 1 ]; then
  "$BIN/gpu_bench" "$@" 2>&1 | tee "$OUT/bench.log"
  echo "gpu_bench rc=$?"
fi
if [ -n "${NCU:-}" ]; then
  $NCU 2>&1 | tail -80 | tee "$OUT/ncu.log"
fi
