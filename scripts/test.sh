#!/usr/bin/env bash
# Installs what is needed, builds, and runs every test (GPU cases skip with
# a reason where no device is present).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh" "$@"
build=${VOPT_BUILD_DIR:-$root/build}
cd "$build"
ctest --output-on-failure -j "${VOPT_JOBS:-$(nproc)}" --timeout 1500
