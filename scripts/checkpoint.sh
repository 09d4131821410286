#!/usr/bin/env bash
# Carries a long run's finished tasks to another machine through a folder that travels with the
# repository (README, "Carrying a run to another machine"); `snakegait run ... --resume` then
# computes only the rest.
#
#   scripts/checkpoint.sh save PARTIAL CHECKPOINT     copy what PARTIAL has finished into CHECKPOINT
#   scripts/checkpoint.sh restore CHECKPOINT PARTIAL  make a partial folder from CHECKPOINT
#
# PARTIAL is a run's `.<name>.partial` folder (beside its `--out`). `save` copies the run's
# identity (`run.json`), the saved oracle and optimum, and every finished task (`tasks/<id>/`;
# a task being written has a name starting with `.`, and the lock is the running process's):
# CHECKPOINT only grows, a file already there is never replaced, and one that differs is refused
# (another run, or another binary's records). The one exception is `run.json` of a run grown by
# `--resume` (methods or seeds added): it replaces the checkpoint's when the partial folder still
# holds every task of the checkpoint byte for byte. `restore` writes a partial folder that must not
# exist yet. Errors are one line on stderr and a non-zero status.
set -euo pipefail

die() {
  echo "checkpoint: $*" >&2
  exit 1
}

# the files of a partial folder's top level that describe the run (partial.rs)
RUN_FILES=(run.json oracle.parquet optimum.parquet optimum_poses.parquet)

# copies file $1 to $2 unless $2 holds the same bytes; refuses a different $2
copy_new() {
  if [ -e "$2" ]; then
    cmp -s "$1" "$2" || die "$2 differs from $1: another run's checkpoint (nothing replaced)"
    return 1
  fi
  place "$1" "$2"
}

# copies file $1 to $2 through a temporary name, so $2 is never half-written
place() {
  cp "$1" "$2.tmp.$$" && mv "$2.tmp.$$" "$2"
}

# whether every file of task folder $1 has the same bytes in task folder $2
same_task() {
  local file
  for file in "$1"*; do
    cmp -s "$file" "$2/$(basename "$file")" || return 1
  done
}

# whether partial $2 holds every task of checkpoint $1 with the same bytes
holds_all_tasks() {
  local task
  for task in "$1"/tasks/*/; do
    [ -d "$task" ] || continue
    same_task "$task" "$2/tasks/$(basename "$task")" || return 1
  done
}

save() {
  local partial=$1 checkpoint=$2 saved=0 kept=0
  [ -f "$partial/run.json" ] || die "$partial is no partial folder (no run.json)"
  [ ! -e "$checkpoint" ] || [ -d "$checkpoint" ] || die "$checkpoint is not a folder"
  local grown=0
  if [ -f "$checkpoint/run.json" ] && ! cmp -s "$partial/run.json" "$checkpoint/run.json"; then
    # `--resume` rewrites run.json when methods or seeds are added; the partial is that grown
    # run only if it still holds every task of the checkpoint, byte for byte
    holds_all_tasks "$checkpoint" "$partial" ||
      die "$checkpoint/run.json differs from $partial/run.json: a checkpoint of another run"
    grown=1
  fi
  mkdir -p "$checkpoint/tasks"
  for file in "${RUN_FILES[@]}"; do
    [ "$file" = run.json ] && [ "$grown" = 1 ] && continue
    [ -f "$partial/$file" ] && { copy_new "$partial/$file" "$checkpoint/$file" || true; }
  done
  local task id
  for task in "$partial"/tasks/*/; do
    [ -d "$task" ] || continue
    id=$(basename "$task")
    if [ -d "$checkpoint/tasks/$id" ]; then
      same_task "$task" "$checkpoint/tasks/$id" ||
        die "$checkpoint/tasks/$id differs from $task: another run's records (nothing replaced)"
      kept=$((kept + 1))
    else
      rm -rf "$checkpoint/tasks/.$id.tmp.$$"
      cp -r "$task" "$checkpoint/tasks/.$id.tmp.$$"
      mv "$checkpoint/tasks/.$id.tmp.$$" "$checkpoint/tasks/$id"
      saved=$((saved + 1))
    fi
  done
  # last, so that a refused task leaves the checkpoint's identity as it was
  if [ "$grown" = 1 ]; then
    place "$partial/run.json" "$checkpoint/run.json"
    echo "checkpoint: run.json replaced by the grown run's"
  fi
  echo "checkpoint: $saved task(s) saved, $kept already in $checkpoint"
}

restore() {
  local checkpoint=$1 partial=$2
  [ -f "$checkpoint/run.json" ] || die "$checkpoint is no checkpoint (no run.json)"
  [ ! -e "$partial" ] || die "$partial exists: restore writes a new partial folder only"
  mkdir -p "$(dirname "$partial")"
  cp -r "$checkpoint" "$partial.tmp.$$"
  mv "$partial.tmp.$$" "$partial"
  echo "checkpoint: $(find "$partial/tasks" -mindepth 1 -maxdepth 1 -type d | wc -l) task(s) restored into $partial"
}

[ $# -eq 3 ] || die "usage: $0 save PARTIAL CHECKPOINT | restore CHECKPOINT PARTIAL"
case $1 in
  save) save "$2" "$3" ;;
  restore) restore "$2" "$3" ;;
  *) die "unknown command '$1' (save or restore)" ;;
esac
