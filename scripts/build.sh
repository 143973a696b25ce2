#!/usr/bin/env bash
# Configures and builds vopt into ${VOPT_BUILD_DIR:-build}. Extra arguments
# go to cmake (e.g. -DVOPT_ENABLE_CUDA=OFF).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${VOPT_BUILD_DIR:-$root/build}
jobs=${VOPT_JOBS:-$(nproc)}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$build" -j "$jobs"
