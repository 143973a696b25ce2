# Sourced by run_gpu.sh and run_core_gpu.sh: the service part of a device
# call. service_part SECONDS [service_bench args...] prints to stdout the
# carried vopt-server's missing shared libraries (none, when $LIB is on
# LD_LIBRARY_PATH), its version, crc32c_bench (the host's CRC-32C paths) and
# one `service_bench --engine cuda` run against that server, stopped after
# SECONDS. Expects $BIN (the carried binaries).
service_part() {
  local seconds=$1
  shift
  echo "ldd vopt-server (not found = missing on this machine):"
  ldd "$BIN/vopt-server" | grep -E 'not found' || echo "  none missing"
  "$BIN/vopt-server" --version
  timeout 30 "$BIN/crc32c_bench"
  echo "crc32c_bench rc=$?"
  timeout "$seconds" "$BIN/service_bench" --engine cuda --server-bin "$BIN/vopt-server" "$@"
  echo "service_bench rc=$?"
}
