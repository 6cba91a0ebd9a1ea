#!/usr/bin/env bash
# Run one comparison as N independent shards with GNU parallel (on this machine, or on
# many with --sshlogin), then merge them. The merged files are byte-identical to a
# single `flexcrank compare` run with the same arguments (tests/compare.rs checks it).
#
#   scripts/compare/parallel.sh EXPERIMENT.toml [SHARDS] [BUDGET] [SEEDS] [OUT]
#
# The one-liner it runs (add e.g. `--sshlogin 8/host1,8/host2 --workdir .` to spread it
# over machines that share the folder):
#   parallel -j"$JOBS" RAYON_NUM_THREADS=1 target/release/flexcrank compare "$EXP" \
#       --budget "$BUDGET" --seeds "$SEEDS" --shard {}/"$SHARDS" --out-dir "$OUT"/shard-{} \
#       ::: $(seq 1 "$SHARDS") \
#     && target/release/flexcrank merge "$OUT"/shard-* --out-dir "$OUT"/merged
set -euo pipefail
EXP=${1:?experiment file}
SHARDS=${2:-8}
BUDGET=${3:-2000}
SEEDS=${4:-100}
OUT=${5:-results/compare/$(basename "$EXP" .toml)}
JOBS=${JOBS:-$(nproc)}
BIN=${BIN:-target/release/flexcrank}
parallel -j"$JOBS" RAYON_NUM_THREADS=1 "$BIN" compare "$EXP" \
    --budget "$BUDGET" --seeds "$SEEDS" --shard {}/"$SHARDS" --out-dir "$OUT"/shard-{} \
    ::: $(seq 1 "$SHARDS")
"$BIN" merge "$OUT"/shard-* --out-dir "$OUT"/merged
