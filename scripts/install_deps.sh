#!/usr/bin/env bash
# Installs every Debian 12 package vopt needs, only those missing; safe to
# re-run. CUDA is optional: the CUDA engine is built when nvcc is found
# (/usr/local/cuda), and the CPU engine serves everywhere else.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
# --build: only what building and running vopt needs (packages.txt), not the
# tests' packages (packages-test.txt: Python, VTK, ParaView, Xvfb).
lists=("$here/packages.txt" "$here/packages-test.txt")
if [ "${1:-}" = "--build" ]; then lists=("$here/packages.txt"); fi
# One package a line; '#' starts a comment.
mapfile -t packages < <(sed -e 's/#.*//' -e '/^[[:space:]]*$/d' "${lists[@]}")

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
