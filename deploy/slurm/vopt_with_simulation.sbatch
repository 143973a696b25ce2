#!/bin/bash
# Starts vopt-server beside a simulation in one Slurm job: the server on the
# job's first node (a GPU of its own), the simulation on the rest; the
# server's address is published in $VOPT_SERVER and in a file beside the job
# output so that a steering client outside the job can find it.
#
#   sbatch deploy/slurm/vopt_with_simulation.sbatch ./my_simulation --its-args
#
#SBATCH --job-name=vopt-steer
#SBATCH --nodes=2
#SBATCH --gpus-per-node=1
#SBATCH --time=02:00:00
#SBATCH --output=vopt-%j.out
set -euo pipefail

VOPT_BIN=${VOPT_BIN:-vopt-server}
PORT=${VOPT_PORT:-$((20000 + SLURM_JOB_ID % 20000))}
SERVER_NODE=$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)
ADDRESS_FILE=${VOPT_ADDRESS_FILE:-$PWD/vopt-${SLURM_JOB_ID}.address}
TOKEN_FILE=$PWD/vopt-${SLURM_JOB_ID}.token
umask 077
head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$TOKEN_FILE"

# 1. The server, on the first node (a job step of one task).
srun --nodes=1 --ntasks=1 --nodelist="$SERVER_NODE" --gpus=1 --exact \
  "$VOPT_BIN" --listen "0.0.0.0:$PORT" --engine auto --auth-token-file "$TOKEN_FILE" \
  --port-file "$ADDRESS_FILE.local" --log-level info &
SERVER_STEP=$!

# 2. Wait until it serves, then publish host:port.
for _ in $(seq 1 300); do
  [[ -s "$ADDRESS_FILE.local" ]] && break
  kill -0 "$SERVER_STEP" 2>/dev/null || { echo "vopt-server failed to start" >&2; exit 1; }
  sleep 1
done
export VOPT_SERVER="$SERVER_NODE:$PORT"
export VOPT_TOKEN="$(cat "$TOKEN_FILE")"
echo "$VOPT_SERVER" > "$ADDRESS_FILE"
echo "vopt-server at $VOPT_SERVER (address in $ADDRESS_FILE, token in $TOKEN_FILE)"

# 3. The simulation on the remaining nodes; it reads $VOPT_SERVER/$VOPT_TOKEN.
rc=0
if [[ $# -gt 0 ]]; then
  if [[ ${SLURM_JOB_NUM_NODES:-1} -gt 1 ]]; then
    srun --nodes=$((SLURM_JOB_NUM_NODES - 1)) --exclude="$SERVER_NODE" --export=ALL "$@" || rc=$?
  else
    srun --overlap --nodes=1 --export=ALL "$@" || rc=$?   # one node: beside the server
  fi
fi

# 4. Drain and stop the server (SIGTERM), keep its exit status.
kill -TERM "$SERVER_STEP" 2>/dev/null || true
wait "$SERVER_STEP" || true
rm -f "$ADDRESS_FILE.local" "$TOKEN_FILE"
exit $rc
