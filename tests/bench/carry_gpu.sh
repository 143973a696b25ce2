#!/usr/bin/env bash
# Copies what tests/bench/run_gpu.sh needs on the device machine (no gRPC,
# protobuf, abseil, spdlog, ... there) into DEST (default .carry, which git
# ignores): DEST/bin the CUDA build's binaries, DEST/lib every shared library
# of vopt-server and service_bench that is not glibc, libstdc++, libgcc or
# the CUDA driver (the device's newer glibc runs binaries built here; cudart
# is static), and DEST.tgz, the same as one gzip tarball: carry that (the
# tree alone is over the 64 MiB carry limit) and `tar xzf` it on the device.
#   tests/bench/carry_gpu.sh [BUILD_DIR (build-cuda)] [DEST (.carry)]
set -euo pipefail
B=${1:-build-cuda}
DEST=${2:-.carry}
mkdir -p "$DEST/bin" "$DEST/lib"
for f in server/vopt-server tests/bench/service/service_bench tests/bench/service/pace_bench tests/bench/gpu_bench tests/conformance_gpu_test \
         tests/conformance_gpu_variants_test client/cli/vopt \
         tests/bench/steering_bench tests/bench/scheduling_bench tests/bench/accuracy/accuracy_study tests/bench/crc32c_bench tests/bench/texture_caster; do
  if [ -x "$B/$f" ]; then cp "$B/$f" "$DEST/bin/"; strip --strip-debug "$DEST/bin/$(basename "$f")" 2>/dev/null || true
  else echo "carry_gpu: no $B/$f (not built)" >&2; fi
done
git rev-parse HEAD > "$DEST/bin/COMMIT"
git status --porcelain --untracked-files=no | grep -q . && echo "+uncommitted" >> "$DEST/bin/COMMIT"
for f in "$DEST"/bin/vopt-server "$DEST"/bin/service_bench "$DEST"/bin/pace_bench "$DEST"/bin/vopt "$DEST"/bin/conformance_gpu_test \
         "$DEST"/bin/accuracy_study; do
  [ -x "$f" ] || continue
  ldd "$f" | awk '/=> \//{print $3}'
done | sort -u | grep -v -E '/(libc|libm|libdl|libpthread|librt|libstdc\+\+|libgcc_s|ld-linux[^/]*|libcuda|libnvidia[^/]*)\.so' \
  | while read -r l; do cp -L "$l" "$DEST/lib/"; done
strip --strip-unneeded "$DEST"/lib/*.so* 2>/dev/null || true
echo "carried libraries: $(ls "$DEST/lib" | tr '\n' ' ')"
du -sh "$DEST"
# One gzip tarball of it (about 40 %: the carry limit is 64 MiB), unpacked on
# the device with `tar xzf DEST.tgz`.
tar czf "$DEST.tgz" "$DEST"
du -sh "$DEST.tgz"
