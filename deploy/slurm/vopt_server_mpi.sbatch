#!/bin/bash
# Runs the MPI service (`vopt-server --mpi`, docs/service.md "MPI service")
# beside an MPI simulation in one Slurm job: one server rank and one
# simulation rank per node, rank r of each on node r, so every simulation
# rank pushes its brick to the server rank on its own node (the field never
# crosses the network to reach the server) and rank 0 of the service answers
# steering clients. The example simulation (bent_tube_sim_mpi --servers) by
# default; any program that pushes with Client::PushBrick to line r of the
# address file runs the same way.
#
#   sbatch deploy/slurm/vopt_server_mpi.sbatch [program --its-args]
#
# The program gets the address file as $VOPT_SERVERS (one address a line,
# in rank order); rank 0's address is in $VOPT_SERVER and in a file beside
# the job output for clients outside the job.
#
#SBATCH --job-name=vopt-mpi-service
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=2
#SBATCH --time=01:00:00
#SBATCH --output=vopt-mpi-%j.out
set -euo pipefail

VOPT_BIN=${VOPT_BIN:-vopt-server}
NODES=${SLURM_JOB_NUM_NODES:-1}
PORT=${VOPT_PORT:-$((20000 + SLURM_JOB_ID % 20000))}   # rank r listens on PORT+r
SERVERS=${VOPT_SERVERS_FILE:-$PWD/vopt-${SLURM_JOB_ID}.servers}
TOKEN_FILE=$PWD/vopt-${SLURM_JOB_ID}.token
umask 077
head -c 24 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$TOKEN_FILE"

# 1. The service: one rank per node (block distribution: rank r on node r).
srun --nodes="$NODES" --ntasks="$NODES" --ntasks-per-node=1 --distribution=block --overlap --exact \
  "$VOPT_BIN" --mpi --listen "0.0.0.0:$PORT" --auth-token-file "$TOKEN_FILE" \
  --port-file "$SERVERS.tmp" --log-level info &
SERVER_STEP=$!

# 2. Wait until every rank serves (rank 0 writes every rank's address).
for _ in $(seq 1 300); do
  [[ -s "$SERVERS.tmp" ]] && break
  kill -0 "$SERVER_STEP" 2>/dev/null || { echo "vopt-server --mpi failed to start" >&2; exit 1; }
  sleep 1
done
mv "$SERVERS.tmp" "$SERVERS"
export VOPT_SERVERS="$SERVERS"
export VOPT_SERVER="$(head -n 1 "$SERVERS")"
export VOPT_TOKEN="$(cat "$TOKEN_FILE")"
echo "$VOPT_SERVER" > "$PWD/vopt-${SLURM_JOB_ID}.address"
echo "vopt-server --mpi: $NODES ranks, rank 0 at $VOPT_SERVER (every rank in $SERVERS)"

# 3. The simulation: one rank per node, in the same order as the service's.
if [ $# -eq 0 ]; then
  set -- "${VOPT_BUILD:-build}/client/examples/bent_tube_sim_mpi" --size 96 --frames 8 --servers "$SERVERS"
fi
rc=0
srun --nodes="$NODES" --ntasks="$NODES" --ntasks-per-node=1 --distribution=block --overlap --exact \
  --export=ALL "$@" || rc=$?

# 4. Drain and stop the service (SIGTERM: rank 0 drains, then stops the others).
kill -TERM "$SERVER_STEP" 2>/dev/null || true
wait "$SERVER_STEP" || true
rm -f "$TOKEN_FILE"
exit $rc
