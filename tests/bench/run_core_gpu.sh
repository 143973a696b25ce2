#!/usr/bin/env bash
# The scene core's, the service's and the search's targets on the device
# machine, in one call (under 10 minutes): the CUDA conformance tests (the
# production engine and the kernel-variants build), the steering benchmark
# (orbiting blobs), the scheduling benchmark (push under another scene's map;
# BestView right after a push), the service (SERVICE=1: crc32c_bench and
# service_bench --engine cuda with the client's malloc tuned: pushes of 256^3
# and 512^3, BestView/MapViews/EvaluateView over gRPC against the engine
# in-process, WatchBestView push-to-pose at 10 Hz), `vopt best --reference`
# on the shared volumes at 512^2, and the accuracy study's strategy tables
# on the CUDA engine (STUDY=1). Binaries from .carry/bin
# (tests/bench/carry_gpu.sh build-cuda), libraries from .carry/lib; logs in $OUT.
# BENCH=1 adds the march's figures: the minimal texture caster (the
# yardstick) and `gpu_bench --quick --max-size 256`. ISSUE12=I/N runs, last,
# shard I of N of issue 12's case set on the CUDA engine (accuracy_study
# --cases issue12, stopped after ISSUE12_S seconds, default what is left of
# T less 45 s; ISSUE12_STRATEGIES=A,B picks strategies by name, spaces
# allowed; ISSUE12_REPS timed runs a query, default 3); merge the shards' $OUT/study/issue12-cuda-shard*.csv here with
# `accuracy_study --merge`. T (default 560) is the call's budget in seconds:
# later parts shrink or are skipped to end inside it. PACK=1 leaves one
# tarball, $OUT/logs.tgz (a device call returns at most 8 files).
# SKIP_STEERING=1 leaves out `vopt best --reference` and the steering and
# scheduling benchmarks. Unpacks .carry.tgz when .carry/bin is missing.
# LINEAR_AB=1 runs `gpu_bench --linear-ab` (LINEAR binning's kernel sinks
# against NEAREST; LINEAR_SINKS=a,b picks them) right after the conformance
# tests, and LINEAR_CONFORMANCE="run128 lean ..." the variants build's
# conformance suite once under each VOPT_CUDA_LINEAR sink named.
#   SERVICE=1 STUDY=1 tests/bench/run_core_gpu.sh
#   ISSUE12=1/2 SKIP_CORE=1 tests/bench/run_core_gpu.sh
#   PACK=1 BENCH=1 SERVICE=1 ISSUE12=1/2 tests/bench/run_core_gpu.sh   (one call)
set -u
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
root=$(cd "$(dirname "$0")/../.." && pwd)
export VOPT_TEST_DATA=${VOPT_TEST_DATA:-$root/data}
BIN=${BIN:-.carry/bin}
[ -d "$BIN" ] || [ ! -f .carry.tgz ] || tar xzf .carry.tgz
T0=$(date +%s)
T=${T:-560}
left() { echo $((T - ($(date +%s) - T0))); }
[ -d "$BIN/../lib" ] && export LD_LIBRARY_PATH=$(cd "$BIN/../lib" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
D=$VOPT_TEST_DATA
. "$root/tests/bench/gpu_service.sh"
{
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv
  nproc
  date -u +%FT%TZ
  echo "tested: $(cat "$BIN/COMMIT" 2>/dev/null)"
} 2>&1 | tee "$OUT/card.txt"
# cap N: N, or less where less of T is left (keeping R seconds: cap N R)
cap() { local l=$(( $(left) - ${2:-0} )); [ "$l" -lt "$1" ] && echo "$l" || echo "$1"; }
if [ "${SKIP_CORE:-0}" != 1 ]; then
  {
    timeout 150 "$BIN/conformance_gpu_test" --gtest_brief=1
    echo "conformance_gpu_test rc=$?"
    [ -x "$BIN/conformance_gpu_variants_test" ] && timeout 100 "$BIN/conformance_gpu_variants_test" --gtest_brief=1
    echo "conformance_gpu_variants_test rc=$?"
  } > "$OUT/tests.log" 2>&1
  grep -E "rc=|PASSED|FAILED" "$OUT/tests.log"
fi
if [ "${LINEAR_AB:-0}" = 1 ] && [ "$(left)" -gt 60 ]; then
  timeout "$(cap "${LINEAR_AB_S:-300}" 20)" "$BIN/gpu_bench" --linear-ab ${LINEAR_SINKS:+--linear-sinks "$LINEAR_SINKS"} \
    > "$OUT/linear_ab.log" 2>&1
  echo "gpu_bench --linear-ab rc=$?" >> "$OUT/linear_ab.log"
  cat "$OUT/linear_ab.log"
fi
for l in ${LINEAR_CONFORMANCE:-}; do
  [ "$(left)" -gt 40 ] || break
  echo "=== conformance_gpu_variants_test with VOPT_CUDA_LINEAR=$l" >> "$OUT/linear_tests.log"
  VOPT_CUDA_LINEAR=$l timeout "$(cap 90 10)" "$BIN/conformance_gpu_variants_test" --gtest_brief=1 >> "$OUT/linear_tests.log" 2>&1
  echo "VOPT_CUDA_LINEAR=$l rc=$?" >> "$OUT/linear_tests.log"
  grep -E "rc=|PASSED|FAILED|tests ran" "$OUT/linear_tests.log" | tail -4
done
if [ "${SKIP_CORE:-0}" != 1 ]; then
  if [ "${BENCH:-0}" = 1 ] && [ "$(left)" -gt 170 ]; then
    { timeout 60 "$BIN/texture_caster" --size 256 --image 512 --views 16; echo "texture_caster rc=$?"
      timeout "$(cap 150)" "$BIN/gpu_bench" --quick --max-size 256; echo "gpu_bench rc=$?"; } > "$OUT/bench.log" 2>&1
    grep -E '^\||rc=|G samples' "$OUT/bench.log"
  fi
  if [ "${SERVICE:-0}" = 1 ] && [ "$(left)" -gt 60 ]; then
    service_part "$(cap 200 40)" --client-mallopt --push-sizes 256,512 > "$OUT/service.log" 2>&1
    cat "$OUT/service.log"
  fi
  if [ "${SKIP_STEERING:-0}" != 1 ]; then
    {
      for v in ironprot neghip hydrogen; do
        for i in 1 2 3; do
          [ "$(left)" -gt 25 ] || break 2
          timeout 20 "$BIN/vopt" best "$D/$v.nrrd" --engine cuda --width 512 --height 512 --json --reference 2>/dev/null |
            python3 -c "import json,sys; d=json.load(sys.stdin); print('$v', round(d['elapsed_ms'],2), d['evaluations'], round(100*d['regret_fraction'],3))"
        done
      done
    } > "$OUT/best.log" 2>&1
    cat "$OUT/best.log"
    if [ "$(left)" -gt 60 ]; then
      timeout "$(cap 150 30)" "$BIN/steering_bench" --engine cuda --sizes 64,128 --images 64,128 --margins 0,0.01,0.03 --max-turns 90 \
        > "$OUT/steering.log" 2>&1
      echo "steering_bench rc=$?" >> "$OUT/steering.log"
      cat "$OUT/steering.log"
    fi
    if [ "$(left)" -gt 60 ]; then
      {
        timeout "$(cap 60)" "$BIN/scheduling_bench" --engine cuda --size 256 --image 512 --repeats 5
        # the engine's turn (kCudaTurnViews), then shorter turns: the explicit
        # query waits for at most one turn of the automatic search it preempts
        for tv in 0 32 16; do
          [ "$(left)" -gt 20 ] && timeout "$(cap 40)" "$BIN/scheduling_bench" --engine cuda --size 128 --image 128 --repeats 5 --turn-views $tv
        done
      } > "$OUT/scheduling.log" 2>&1
      cat "$OUT/scheduling.log"
    fi
  fi
  if [ "${STUDY:-0}" = 1 ] && [ "$(left)" -gt 60 ]; then
    timeout "$(cap "${STUDY_S:-120}" 10)" "$BIN/accuracy_study" --engine cuda --strategies-only --sizes 256,512 --out "$OUT/study" \
      > "$OUT/study.log" 2>&1
    echo "accuracy_study rc=$?" >> "$OUT/study.log"
    tail -40 "$OUT/study.log"
  fi
fi
if [ -n "${ISSUE12:-}" ] && [ "$(left)" -gt 100 ]; then
  S=${ISSUE12_S:-$(( $(left) - 45 ))}
  timeout $((S + 40)) "$BIN/accuracy_study" --cases issue12 --engine cuda --shard "$ISSUE12" --reps "${ISSUE12_REPS:-3}" --setting-scan 300 \
    --max-seconds "$S" ${ISSUE12_STRATEGIES:+--strategies "$ISSUE12_STRATEGIES"} --out "$OUT/study" > "$OUT/issue12.log" 2>&1
  echo "issue12 study rc=$?" >> "$OUT/issue12.log"
  tail -3 "$OUT/issue12.log"
fi
if [ "${PACK:-0}" = 1 ]; then
  (cd "$OUT" && tar czf /tmp/vopt-logs.tgz -- * && rm -rf -- ./* && mv /tmp/vopt-logs.tgz logs.tgz && tar tzf logs.tgz)
fi
