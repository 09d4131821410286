#!/usr/bin/env bash
# Joins the shards' partial folders into the results folder (submitted by submit.sh to run after
# every array task has succeeded).
#SBATCH --job-name=snakegait-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%x-%j.out
set -euo pipefail
: "${SHARDS:?}" "${PARTIALS:?}" "${OUT:?}"
partials=()
for ((i = 0; i < SHARDS; i++)); do
    partials+=("$PARTIALS/shard_$i")
done
exec "${SNAKEGAIT:-target/release/snakegait}" merge "$OUT" "${partials[@]}"
