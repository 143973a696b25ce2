#!/bin/bash
# Runs an MPI simulation that steers in situ (the MPI engine's collective
# best view, vopt/engine/mpi_best_view.h): no server; every simulation rank
# passes its own brick and gets the pose back. The example simulation by
# default; any program linking vopt_engine_mpi runs the same way.
#
#   sbatch deploy/slurm/vopt_in_situ.sbatch [program --its-args]
#
#SBATCH --job-name=vopt-in-situ
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --time=01:00:00
#SBATCH --output=vopt-in-situ-%j.out
set -euo pipefail

if [ $# -eq 0 ]; then
  set -- "${VOPT_BUILD:-build}/client/examples/bent_tube_sim_mpi" --size 96 --frames 8
fi
# One rank per task; each rank's march is one thread (ranks are the
# parallelism), so bind each to a core.
srun --cpu-bind=cores "$@"
