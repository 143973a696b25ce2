#!/usr/bin/env bash
# Runs the CUDA conformance tests, the GPU benchmarks and a few CLI checks on
# the device machine in one call. Expects the binaries in .carry/bin (see
# docs/gpu.md) and reads the repository's data/ (VOPT_TEST_DATA overrides
# it); logs go to $OUT (or ./gpu-out).
#   tests/bench/run_gpu.sh [bench args...]
# BIN=dir        binaries to test (default .carry/bin)
# BASE_BIN=dir   also run an older build's quick bench (same card, same call)
# NCU=1          profile a few march kernels of `gpu_bench --profile` with ncu
# VARIANTS=1     also the conformance tests (conformance_gpu_variants_test: the
#                engine's variants build, as gpu_bench) and the table (no maps
#                or searches) under kernel variants other than the default
#                run/64/centre (block shape, tile order, shared table);
#                $OUT/variants.log
# SERVICE=1      also the service: service_bench --engine cuda starts the carried
#                vopt-server in another process (unix socket, then TCP loopback)
#                and measures push (256^3 and 512^3), BestView, MapViews,
#                EvaluateView and WatchBestView push-to-pose (a push every
#                100 ms) over gRPC, then the engine in-process on the same
#                volume, then the pushes and the watch again with
#                --client-mallopt; before them crc32c_bench (the host's
#                CRC-32C paths); $OUT/service.log.
#                The server's shared libraries (gRPC, protobuf, abseil, ...)
#                are carried in $LIB (default $BIN/../lib, see docs/gpu.md).
# SKIP_TESTS=1, SKIP_BENCH=1, BENCH_ARGS="..." (gpu_bench's, default "$@")
# At most 8 files come back from $OUT: keep to card, tests, cli, bench,
# bench_base, ncu, variants, service.
set -u
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
root=$(cd "$(dirname "$0")/../.." && pwd)
export VOPT_TEST_DATA=${VOPT_TEST_DATA:-$root/data}
BIN=${BIN:-.carry/bin}
LIB=${LIB:-$BIN/../lib}
[ -d "$LIB" ] && export LD_LIBRARY_PATH=$(cd "$LIB" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
D=$VOPT_TEST_DATA
. "$root/tests/bench/gpu_service.sh"
{
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm,clocks.sm,power.limit --format=csv
  date -u +%FT%TZ
  echo "tested: $(cat "$BIN/COMMIT" 2>/dev/null)  base: $(cat "${BASE_BIN:-/none}/COMMIT" 2>/dev/null)"
} 2>&1 | tee "$OUT/card.txt"
if [ "${SKIP_TESTS:-0}" != 1 ]; then
  timeout 200 "$BIN/conformance_gpu_test" --gtest_brief=1 > "$OUT/tests.log" 2>&1
  echo "conformance_gpu_test rc=$?" | tee -a "$OUT/tests.log"
  tail -4 "$OUT/tests.log"
  {
    for e in cuda cpu; do
      "$BIN/vopt" eval "$D/ironprot.nrrd" --tf "$D/tf_rainbow.json" --theta 0.3 --phi 0.2 --engine $e --json
    done
    "$BIN/vopt" eval "$D/ironprot.nrrd" --tf "$D/tf_rainbow.json" --theta 0.3 --phi 0.2 --engine cuda --sampling fast --json
    "$BIN/vopt" best "$D/ironprot.nrrd" --tf "$D/tf_rainbow.json" --engine cuda --json | head -c 400; echo
    "$BIN/vopt" map "$D/ironprot.nrrd" --tf "$D/tf_rainbow.json" --engine cuda --grid 36x36 --json | head -c 300; echo
    "$BIN/vopt" render "$D/ironprot.nrrd" --tf "$D/tf_rainbow.json" --engine cuda --theta 0 --phi 0 --png /tmp/render.png --json
    "$BIN/vopt" eval "$D/ironprot.nrrd" --engine cuda --bins 1 --theta 0 --phi 0; echo "bad option rc=$?"
  } > "$OUT/cli.log" 2>&1
  grep -o '"mi_bits":[^,]*' "$OUT/cli.log"
  if [ "${VARIANTS:-0}" = 1 ]; then
    for k in "shared 256 row" "run 256 row" "run 256 centre" "run 32 centre"; do
      set -- $k
      echo "=== conformance with VOPT_CUDA_HIST=$1 VOPT_CUDA_BLOCK=$2 VOPT_CUDA_ORDER=$3" >> "$OUT/tests.log"
      VOPT_CUDA_HIST=$1 VOPT_CUDA_BLOCK=$2 VOPT_CUDA_ORDER=$3 timeout 60 "$BIN/conformance_gpu_variants_test" --gtest_brief=1 >> "$OUT/tests.log" 2>&1
      echo "[$1/$2/$3] conformance rc=$? $(tail -1 "$OUT/tests.log")"
    done
  fi
fi
if [ "${SERVICE:-0}" = 1 ]; then
  {
    service_part 300 --push-sizes 256,512 ${SERVICE_ARGS:-}
    # The pushes and the watch again with the client's malloc tuned as the server's is.
    timeout 150 "$BIN/service_bench" --engine cuda --server-bin "$BIN/vopt-server" --client-mallopt --no-inproc \
      --push-sizes 256,512 --calls 1 --maps 0 --evals 5
    echo "service_bench --client-mallopt rc=$?"
  } > "$OUT/service.log" 2>&1
  grep -E '^(\||##|service_bench|crc32c_bench|CRC-32C|client mallopt)' "$OUT/service.log"
fi
if [ "${SKIP_BENCH:-0}" != 1 ]; then
  timeout 330 "$BIN/gpu_bench" ${BENCH_ARGS:-"$@"} > "$OUT/bench.log" 2>&1
  echo "gpu_bench rc=$?" | tee -a "$OUT/bench.log"
  tail -32 "$OUT/bench.log"
fi
if [ "${VARIANTS:-0}" = 1 ]; then
  for k in "shared 256 row" "run 256 row" "run 256 centre"; do
    set -- $k
    echo "=== table with --hist $1 --block $2 --order $3" >> "$OUT/variants.log"
    timeout 120 "$BIN/gpu_bench" --no-search --hist $1 --block $2 --order $3 >> "$OUT/variants.log" 2>&1
    echo "table $k rc=$?"
  done
  grep -E '^(===|\|)' "$OUT/variants.log" | cut -d'|' -f1-8
fi
if [ -n "${BASE_BIN:-}" ]; then
  timeout 90 "$BASE_BIN/gpu_bench" --quick --max-size 256 > "$OUT/bench_base.log" 2>&1
  echo "base gpu_bench rc=$?" | tee -a "$OUT/bench_base.log"
  grep -E '^\| (synth256|ironprot)|map|best' "$OUT/bench_base.log"
fi
if [ "${NCU:-0}" = 1 ]; then
  timeout 90 ncu --clock-control none --kernel-name regex:MarchKernel --launch-skip 1 --launch-count 5 \
    --section SpeedOfLight --section WarpStateStats --section Occupancy --section MemoryWorkloadAnalysis \
    --section ComputeWorkloadAnalysis --section SchedulerStats --section LaunchStats \
    "$BIN/gpu_bench" --profile > "$OUT/ncu.txt" 2>&1
  echo "ncu rc=$?"
  grep -E 'MarchKernel|Duration|Throughput|Issue Slots Busy|Warp Cycles Per Issued|Achieved Occupancy|No Eligible|Active Warps Per' "$OUT/ncu.txt" | head -60
fi
