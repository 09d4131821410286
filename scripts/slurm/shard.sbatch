#!/usr/bin/env bash
# One shard of a snakegait run, as one task of a Slurm job array (submitted by submit.sh):
# shard $SLURM_ARRAY_TASK_ID of $SHARDS, with --threads wired to --cpus-per-task. --resume makes a
# requeued or restarted array task continue where it stopped.
#SBATCH --job-name=snakegait-shard
#SBATCH --cpus-per-task=2
#SBATCH --output=slurm-%x-%A_%a.out
set -euo pipefail
: "${CONFIG:?}" "${SHARDS:?}" "${PARTIALS:?}"
exec "${SNAKEGAIT:-target/release/snakegait}" run "$CONFIG" --quiet --resume \
    --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" \
    --out "$PARTIALS/shard_$SLURM_ARRAY_TASK_ID" \
    ${SET_ARGS:-}
