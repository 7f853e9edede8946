#!/bin/bash
# slurm_sinter.sh -- run inputs/in.sinter on many ranks of a cluster (Slurm batch example).
#
#   sinternet pack --n 20000 --radius 127e-6 --area-fraction 0.8 --output big.data
#   sbatch inputs/slurm_sinter.sh big.data runs/big 5e6 1.6e10
#
# Arguments: DATA OUT [TEND [MASS]].  Pick the mass with the stability guard first: a short
# `sinternet run` with mass = "auto" (or its refusal message) names the stable mass for the
# tend you want.  LAMMPS splits the layer over the ranks by space (a 2D grid).
# A continued run appends to the dumps: frames after the restart step appear twice
# (`sinternet run --resume` cuts them; with lmp, drop them when reading).  Adjust the #SBATCH lines to your cluster.
#SBATCH --job-name=sinter
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=12:00:00
#SBATCH --output=sinter-%j.out

set -euo pipefail
DATA=${1:?usage: sbatch slurm_sinter.sh DATA OUT [TEND [MASS]]}
OUT=${2:?usage: sbatch slurm_sinter.sh DATA OUT [TEND [MASS]]}
TEND=${3:-5e6}
MASS=${4:-1.6e10}

# the environment with LAMMPS and the sinternet plugin (lmp autoloads it), e.g. the project venv
VENV=${SINTERNET_VENV:-$HOME/sinternet/.venv}
source "$VENV/bin/activate"
export OMP_NUM_THREADS=1
SCRIPT=${SINTERNET_SCRIPT:-$(python -c 'import sinternet.driver as d; print(d.script_path())')}

mkdir -p "$OUT"
# restart files every 1e5 steps: resubmit with RESTART=runs/big/restart.<step> to continue
EXTRA=()
if [ -n "${RESTART:-}" ]; then EXTRA=(-var restart "$RESTART"); fi

# srun starts the MPI ranks (with the venv's MPICH, mpiexec -n "$SLURM_NTASKS" works as well)
srun lmp -in "$SCRIPT" -var data "$DATA" -var out "$OUT" -var dt 1 -var tend "$TEND" \
     -var mass "$MASS" -var dump_every 25000 -var restart_every 100000 "${EXTRA[@]}"
