#!/usr/bin/env bash
# Search strategies on the CUDA engine at the issue's scale (256^3 float at
# 512^2): the shared volumes upsampled to 256^3 and the three-blob field
# (tests/bench/make_up256.py), each strategy as `vopt best` flags. Per
# volume and strategy: search regret against the dense reference (one run
# with --reference) and the median wall time of the search over REPS runs
# without it (the CLI's elapsed_ms: the engine API, launches included).
# Binaries from .carry/bin; output in $OUT/sweep.log (a markdown table).
#   tests/bench/search_sweep_gpu.sh
set -u
OUT=${OUT:-gpu-out}
mkdir -p "$OUT"
root=$(cd "$(dirname "$0")/../.." && pwd)
BIN=${BIN:-.carry/bin}
[ -d "$BIN/../lib" ] && export LD_LIBRARY_PATH=$(cd "$BIN/../lib" && pwd)${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
REPS=${REPS:-3}
VOLS=${VOLS:-/tmp/vopt-up256}
[ -f "$VOLS/blobs256.nrrd" ] || python3 "$root/tests/bench/make_up256.py" "$root/data" "$VOLS" 256
strategies=(
  "default|"
  "scan 128^2|--scan-res 128x128"
  "scan 128^2, b4 15/start, polish 10|--scan-res 128x128 --starts 4 --evals-per-start 15 --polish 10 --max-evals 70"
  "scan 64^2, b4 15/start, polish 10|--scan-res 64x64 --starts 4 --evals-per-start 15 --polish 10 --max-evals 70"
  "scan 128^2, P48, b4 15/start, polish 10|--scan-res 128x128 --plane-views 48 --starts 4 --evals-per-start 15 --polish 10 --max-evals 70"
  "scan 128^2, b3 20/start, polish 10, spec|--scan-res 128x128 --starts 3 --evals-per-start 20 --polish 10 --max-evals 70 --speculate"
  "scan 128^2, b6 25/start, polish 20, spec|--scan-res 128x128 --speculate"
  "scan 128^2, b4 15/start, polish 10, spec|--scan-res 128x128 --starts 4 --evals-per-start 15 --polish 10 --max-evals 70 --speculate"
  "scan 64^2 F256 P48, b3 12/start, polish 8, spec|--scan-res 64x64 --coarse 256 --plane-views 48 --starts 3 --evals-per-start 12 --polish 8 --max-evals 44 --speculate"
  "scan 128^2 F256, b4 15/start, polish 10, spec|--scan-res 128x128 --coarse 256 --starts 4 --evals-per-start 15 --polish 10 --max-evals 70 --speculate"
  ${EXTRA_STRATEGIES:-}
)
{
  echo "card: $(nvidia-smi --query-gpu=name --format=csv,noheader | head -1); tested: $(cat "$BIN/COMMIT" 2>/dev/null); $(date -u +%FT%TZ)"
  echo
  echo "| volume | strategy | search regret | median ms | evaluations |"
  echo "|---|---|---|---|---|"
  for f in "$VOLS"/ironprot-up256.nrrd "$VOLS"/neghip-up256.nrrd "$VOLS"/hydrogen-up256.nrrd "$VOLS"/blobs256.nrrd; do
    for s in "${strategies[@]}"; do
      name=${s%%|*}; flags=${s#*|}
      reg=$(timeout 60 "$BIN/vopt" best "$f" --engine cuda --width 512 --height 512 --json --reference $flags 2>/dev/null |
            python3 -c "import json,sys; d=json.load(sys.stdin); print(round(100*d['regret_fraction'],3), d['evaluations'], d['mi_bits'], d['reference_mi_bits'], d['reference_min_bits'], d['reference_max_bits'], d.get('launches', -1))")
      ms=$(for i in $(seq "$REPS"); do
             timeout 30 "$BIN/vopt" best "$f" --engine cuda --width 512 --height 512 --json $flags 2>/dev/null |
               python3 -c "import json,sys; print(json.load(sys.stdin)['elapsed_ms'])"
           done | sort -n | awk '{a[NR]=$1} END{print a[int((NR+1)/2)]}')
      set -- $reg
      echo "| $(basename "$f" .nrrd) | $name | ${1:-?}% | $ms | ${2:-?} |"
      echo "$(basename "$f" .nrrd)	$name	$ms	$reg" >> "$OUT/sweep.tsv"
    done
  done
} > "$OUT/sweep.log" 2>&1
cat "$OUT/sweep.log"
