#!/usr/bin/env bash
# Runs a snakegait config on Slurm: a job array with one task per shard, and a merge job that
# starts when every shard has succeeded.
#
#   scripts/slurm/submit.sh [CONFIG] [SHARDS] [OUT] [CPUS_PER_SHARD] [--set KEY=VALUE ...]
#
# Defaults: experiments/weight_change.toml, 10 shards, results/weight_change, 2 CPUs per shard.
# Partial folders go to $OUT.shards/shard_I. Prints the array's and the merge's job ids. Run it
# from the repository root after `cargo build --release` (or set SNAKEGAIT to the binary).
set -euo pipefail
config=${1:-experiments/weight_change.toml}
shards=${2:-10}
out=${3:-results/weight_change}
cpus=${4:-2}
shift $(($# < 4 ? $# : 4))
set_args="$*"
partials="$out.shards"
mkdir -p "$partials"
export CONFIG="$config" SHARDS="$shards" PARTIALS="$partials" OUT="$out" SET_ARGS="$set_args"
array=$(sbatch --parsable --export=ALL --array="0-$((shards - 1))" --cpus-per-task="$cpus" \
    --output="$partials/slurm-%x-%A_%a.out" "$(dirname "$0")/shard.sbatch")
merge=$(sbatch --parsable --export=ALL --dependency="afterok:$array" \
    --output="$partials/slurm-%x-%j.out" "$(dirname "$0")/merge.sbatch")
echo "$array $merge"
