#!/bin/bash
# PO-TRPO on 32 MPI ranks under Slurm (README, "Training on a cluster"): sbatch docs/cluster/train.slurm
# Every node must see the data and the run directory (only rank 0 writes, each file atomically) and run the same
# rpl-train build (`cargo build --release -p rpl-train --features mpi --target-dir target/mpi`; a rank with
# another build stops the job). Resubmit the same script to continue a stopped run from its last checkpoint,
# on any number of ranks up to the run's shards. Not tried on a Slurm cluster here (this machine has none); the
# same command under mpirun is tested by tests/mpi/check.sh.
#SBATCH --job-name=rpl-train
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=8
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=rpl-train-%j.out
set -euo pipefail
RUN=${RUN:-$HOME/rpl-runs/cluster-seed0}
DATA=${DATA:-$HOME/rpl/shared/datasets}
BIN=${BIN:-$HOME/rpl/main/target/mpi/release/rpl-train}
if [ -f "$RUN/checkpoint.bin" ]; then
  set -- --resume "$RUN"
else
  # 32 shards: the same run, bit for bit, on 1 to 32 ranks.
  set -- --out "$RUN" --seed 0 --shards 32
fi
# Open MPI's mpirun reads the Slurm allocation (srun --mpi=pmix works too where Slurm has PMIx).
mpirun "$BIN" train --data "$DATA" --threads "$SLURM_CPUS_PER_TASK" --iterations 1200 "$@"
