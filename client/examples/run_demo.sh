#!/usr/bin/env bash
# End-to-end demo of the service: starts vopt-server on the CPU engine on a
# unix socket, runs the bent-tube simulation for a few timesteps (it pushes
# through the asynchronous client and follows the steering poses), writes
# the best view of a few timesteps and the MI over time as PNGs into the
# output directory, then stops the server with SIGTERM (drain) and checks
# that it exited cleanly.
#
#   client/examples/run_demo.sh [OUT_DIR]          (default ./demo-out)
#
# Environment: VOPT_BUILD_DIR (default: build, else build-svc, beside this
# checkout), DEMO_FRAMES (default 8), DEMO_SIZE (default 56).
set -euo pipefail

out="${1:-./demo-out}"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="${VOPT_BUILD_DIR:-}"
if [[ -z "$build" ]]; then
  for b in "$root/build" "$root/build-svc"; do
    if [[ -x "$b/server/vopt-server" && -x "$b/client/examples/bent_tube_sim" ]]; then build="$b"; break; fi
  done
fi
server_bin="$build/server/vopt-server"
sim_bin="$build/client/examples/bent_tube_sim"
if [[ -z "$build" || ! -x "$server_bin" || ! -x "$sim_bin" ]]; then
  echo "run_demo.sh: vopt-server and bent_tube_sim not built (set VOPT_BUILD_DIR or build with VOPT_BUILD_SERVICE=ON)" >&2
  exit 1
fi

mkdir -p "$out"
out="$(cd "$out" && pwd)"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/vopt-demo.XXXXXX")"
sock="$tmp/vopt.sock"
log="$out/server.log"
server_pid=""
cleanup() {
  if [[ -n "$server_pid" ]] && kill -0 "$server_pid" 2>/dev/null; then
    kill -TERM "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT

echo "== starting vopt-server (CPU engine) on unix:$sock"
"$server_bin" --engine cpu --listen "unix:$sock" --port-file "$tmp/address" --log-level info >"$log" 2>&1 &
server_pid=$!
for _ in $(seq 1 100); do
  [[ -s "$tmp/address" ]] && break
  if ! kill -0 "$server_pid" 2>/dev/null; then
    echo "run_demo.sh: vopt-server exited during start-up:" >&2
    cat "$log" >&2
    exit 1
  fi
  sleep 0.1
done
[[ -s "$tmp/address" ]] || { echo "run_demo.sh: vopt-server did not start within 10 s" >&2; cat "$log" >&2; exit 1; }
address="$(cat "$tmp/address")"

echo "== running the simulation against $address"
"$sim_bin" --server "$address" --frames "${DEMO_FRAMES:-8}" --size "${DEMO_SIZE:-56}" --every 60 \
  --render-every 3 --width 128 --height 128 --out "$out"

echo "== stopping the server (SIGTERM: drain, then stop)"
kill -TERM "$server_pid"
rc=0
wait "$server_pid" || rc=$?
server_pid=""
if [[ $rc -ne 0 ]]; then
  echo "run_demo.sh: vopt-server exited with status $rc" >&2
  tail -n 20 "$log" >&2
  exit 1
fi
grep -q "event=stopped clean=true" "$log" || { echo "run_demo.sh: server did not drain cleanly" >&2; tail -n 20 "$log" >&2; exit 1; }

n_png=$(ls "$out"/best_view_step*.png 2>/dev/null | wc -l)
[[ -s "$out/mi_over_time.png" && $n_png -ge 2 ]] || { echo "run_demo.sh: pictures missing in $out" >&2; exit 1; }
echo "== done: $n_png best-view pictures, mi_over_time.png and mi_over_time.csv in $out (server log: $log)"
