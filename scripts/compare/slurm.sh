#!/usr/bin/env bash
# Slurm job array: one shard per array task, then a dependent merge job.
#
#   sbatch --array=1-32 scripts/compare/slurm.sh experiments/paper/enlarged-10x50.toml
#   # after it: the merge job is submitted by task 1 with --dependency=afterok
#
# Environment (optional): BUDGET (2000), SEEDS (100), OUT (results/compare/<name>),
# BIN (target/release/flexcrank, built once on the login node with `make build`).
#SBATCH --job-name=flexcrank-compare
#SBATCH --cpus-per-task=2
#SBATCH --time=01:00:00
#SBATCH --output=slurm-compare-%A_%a.out
set -euo pipefail
EXP=${1:?experiment file}
BUDGET=${BUDGET:-2000}
SEEDS=${SEEDS:-100}
OUT=${OUT:-results/compare/$(basename "$EXP" .toml)}
BIN=${BIN:-target/release/flexcrank}
K=${SLURM_ARRAY_TASK_ID:?run as a job array}
N=${SLURM_ARRAY_TASK_COUNT:?run as a job array}
export RAYON_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}
"$BIN" compare "$EXP" --budget "$BUDGET" --seeds "$SEEDS" --shard "$K/$N" --out-dir "$OUT/shard-$K"
if [ "$K" = 1 ]; then
    # Merge once every task of this array has succeeded.
    sbatch --dependency=afterok:"$SLURM_ARRAY_JOB_ID" --job-name=flexcrank-merge \
        --wrap="$BIN merge $OUT/shard-* --out-dir $OUT/merged"
fi
