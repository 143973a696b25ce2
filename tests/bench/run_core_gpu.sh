#!/usr/bin/env bash
# The scene core's and the search's targets on the device machine, in one
# call: the CUDA conformance tests, the scheduling benchmark (push under
# another scene's map; BestView right after a push), the steering benchmark
# (orbiting blobs), `vopt best --reference` on the shared volumes at 512^2
# (default search, time and search regret), and the accuracy study's
# strategy tables on the CUDA engine. Binaries from .carry/bin
# (tests/bench/carry_gpu.sh build-cuda); logs in $OUT.
#   tests/bench/run_core_gpu.sh        (QUICK=1: no steering benchmark or study)
set -u
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
root=$(cd "$(dirname "$0")/../.." && pwd)
export VOPT_TEST_DATA=${VOPT_TEST_DATA:-$root/data}
BIN=${BIN:-.carry/bin}
[ -d "$BIN/../lib" ] && export LD_LIBRARY_PATH=$(cd "$BIN/../lib" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
D=$VOPT_TEST_DATA
{
  nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv
  date -u +%FT%TZ
  echo "tested: $(cat "$BIN/COMMIT" 2>/dev/null)"
} 2>&1 | tee "$OUT/card.txt"
timeout 200 "$BIN/conformance_gpu_test" --gtest_brief=1 > "$OUT/tests.log" 2>&1
echo "conformance_gpu_test rc=$?" | tee -a "$OUT/tests.log"
tail -3 "$OUT/tests.log"
{
  timeout 120 "$BIN/scheduling_bench" --engine cuda --size 256 --image 512 --repeats 5
  timeout 60 "$BIN/scheduling_bench" --engine cuda --size 128 --image 128 --repeats 5
} > "$OUT/scheduling.log" 2>&1
cat "$OUT/scheduling.log"
[ "${QUICK:-0}" = 1 ] || timeout 120 "$BIN/steering_bench" --engine cuda --sizes 64,128 --images 64,128 --margins 0,0.01,0.03 \
  > "$OUT/steering.log" 2>&1
cat "$OUT/steering.log"
{
  for v in ironprot neghip hydrogen; do
    for i in 1 2 3 4 5; do
      "$BIN/vopt" best "$D/$v.nrrd" --engine cuda --width 512 --height 512 --json --reference 2>/dev/null |
        python3 -c "import json,sys; d=json.load(sys.stdin); print('$v', round(d['elapsed_ms'],2), d['evaluations'], round(100*d['regret_fraction'],3))"
    done
  done
} > "$OUT/best.log" 2>&1
cat "$OUT/best.log"
[ "${QUICK:-0}" = 1 ] || timeout 150 "$BIN/accuracy_study" --engine cuda --strategies-only --sizes 256,512 --out "$OUT/study" \
  > "$OUT/study.log" 2>&1
echo "accuracy_study rc=$?" >> "$OUT/study.log"
tail -40 "$OUT/study.log"
