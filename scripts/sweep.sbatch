#!/bin/bash
# A sweep across a SLURM allocation (docs/sweeps.md): one MPI rank a core, rank 0 hands out
# the runs and writes the results folder on its node. Submit from the repository root:
#   sbatch --nodes=4 --ntasks-per-node=32 scripts/sweep.sbatch sweeps/c_o.yaml
# Resubmit with --resume after a job ran out of time or a node failed: only what is missing runs.
#SBATCH --job-name=wingflock-sweep
#SBATCH --time=02:00:00
#SBATCH --output=wingflock-sweep-%j.log
set -euo pipefail
sweep="$1"
shift
# srun starts the ranks under SLURM's own PMI; `mpirun` works too inside the allocation.
srun --kill-on-bad-exit=1 build/release/wingflock sweep "$sweep" "$@"
