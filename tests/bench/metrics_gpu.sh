#!/usr/bin/env bash
# The other view metrics (docs/spec.md §5 "Other metrics") on a device
# machine, from a carried build (tests/bench/carry_gpu.sh): the conformance
# suites (the CUDA engine equals the CPU engine bit for bit under every
# metric), each metric's best-view time on the real volumes (median of
# REPS runs of `vopt best --engine cuda`, data_colour_mi in the same run),
# and `accuracy_study --cases metrics --kit` (the study and the preference
# kit, docs/preference.md). Results under OUT.
#   tar xzf .carry.tgz && LD_LIBRARY_PATH=$PWD/.carry/lib OUT=$OUT tests/bench/metrics_gpu.sh
set -uo pipefail
B=${B:-.carry/bin}
OUT=${OUT:-/tmp/metrics_gpu}
REPS=${REPS:-3}
STUDY_S=${STUDY_S:-360}  # 0: no study; ONLY_STUDY=1: the study alone
export VOPT_TEST_DATA=${VOPT_TEST_DATA:-$PWD/data}
mkdir -p "$OUT"
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$OUT/card.txt"
cat "$B/COMMIT" | tee -a "$OUT/card.txt"
if [ "${ONLY_STUDY:-0}" != 1 ]; then
"$B/conformance_gpu_test" 2>&1 | grep -E "^\[  (PASSED|FAILED|SKIPPED) |^\[==========\]|Failure|OtherMetrics" > "$OUT/conformance.txt"
"$B/conformance_gpu_variants_test" --gtest_filter='*OtherMetrics*' 2>&1 |
  grep -E "^\[  (PASSED|FAILED|SKIPPED) |^\[==========\]|Failure" > "$OUT/variants.txt"
tail -3 "$OUT/conformance.txt" "$OUT/variants.txt"
echo "volume,metric,rep,elapsed_ms,engine_ms,theta,phi,score" > "$OUT/times.csv"
for v in neghip hydrogen ironprot; do
  for m in data_colour_mi viewpoint_entropy depth_entropy data_entropy dds vmi; do
    for r in $(seq "$REPS"); do
      "$B/vopt" best "data/$v.nrrd" --engine cuda --metric "$m" --json 2>/dev/null |
        python3 -c "import sys,json; j=json.load(sys.stdin); print('$v,$m,$r,%s,%s,%s,%s,%s' % (j['elapsed_ms'], j['engine_ms'], j['theta'], j['phi'], j['mi_bits']))" >> "$OUT/times.csv"
    done
  done
done
python3 - "$OUT/times.csv" <<'PY' | tee "$OUT/times.md"
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| volume | metric | median best-view ms | vs data_colour_mi | score |\n|---|---|---|---|---|")
for v in sorted({r["volume"] for r in rows}):
    base = statistics.median(float(r["elapsed_ms"]) for r in rows if r["volume"] == v and r["metric"] == "data_colour_mi")
    for m in dict.fromkeys(r["metric"] for r in rows):
        t = [float(r["elapsed_ms"]) for r in rows if r["volume"] == v and r["metric"] == m]
        s = [r["score"] for r in rows if r["volume"] == v and r["metric"] == m]
        print(f"| {v} | {m} | {statistics.median(t):.0f} | {statistics.median(t) / base:.2f} | {float(s[0]):.5f} |")
PY
fi
[ "$STUDY_S" -gt 0 ] && timeout "$STUDY_S" "$B/accuracy_study" --cases metrics --engine cuda --kit "$OUT/kit" --out "$OUT/study" 2>&1 | tail -40
