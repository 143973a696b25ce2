#!/usr/bin/env bash
# The main job on the embedded default: installs, builds, and finds the best
# view of the bundled volume with the CPU engine, writing the sphere map and
# the best view's image into ${1:-demo-out}.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/demo-out}
mkdir -p "$out"
"$root/scripts/install_deps.sh" --build
"$root/scripts/build.sh"
vopt="${VOPT_BUILD_DIR:-$root/build}/client/cli/vopt"
data="$root/data/ironprot.nrrd"
tf="$root/data/tf_rainbow.json"

echo "== best view of $data (cpu engine)"
"$vopt" best "$data" --tf "$tf" --engine cpu --png "$out/best_view.png"
echo "== 36x18 MI sphere map at 128x128"
"$vopt" map "$data" --tf "$tf" --engine cpu --grid 36x18 --width 128 --height 128 --png "$out/sphere_map.png"
if [ -x "$root/client/examples/run_demo.sh" ] && [ -x "${VOPT_BUILD_DIR:-$root/build}/server/vopt-server" ]; then
  echo "== a simulation steered through vopt-server"
  VOPT_BUILD_DIR="${VOPT_BUILD_DIR:-$root/build}" "$root/client/examples/run_demo.sh" "$out/simulation"
fi
echo "== pictures in $out"
ls -1 "$out"
