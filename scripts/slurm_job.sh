#!/usr/bin/env bash
# A SLURM batch job for stardag: N nodes x R ranks per node x T threads per rank.
#   sbatch --nodes=2 --ntasks-per-node=4 --cpus-per-task=8 scripts/slurm_job.sh configs/sedov.yaml
# Each rank runs its own oneTBB flow graph on T threads; --cpus-per-task reserves T cores per
# rank and the binding below keeps a rank's TBB workers on those cores (TBB honours the
# affinity mask it starts with), so ranks do not steal each other's cores.
#SBATCH --job-name=stardag
#SBATCH --nodes=1
#SBATCH --ntasks-per-node=2
#SBATCH --cpus-per-task=4
#SBATCH --time=01:00:00
#SBATCH --output=stardag-%j.out
set -euo pipefail
config=${1:?usage: sbatch [options] scripts/slurm_job.sh CONFIG [stardag run options]}
shift
stardag=${STARDAG:-$(dirname "$0")/../build/bin/stardag}
threads=${SLURM_CPUS_PER_TASK:-1}
# srun starts one rank per task with its CPUs bound (--cpu-bind=cores); with Open MPI's mpirun
# instead: mpirun --map-by ppr:${SLURM_NTASKS_PER_NODE}:node:PE=${threads} --bind-to core
srun --cpu-bind=cores "$stardag" run "$config" --threads "$threads" "$@"
