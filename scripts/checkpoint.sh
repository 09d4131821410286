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
# (another run, or another binary's records). `restore` writes a partial folder that must not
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
  cp "$1" "$2.tmp.$$" && mv "$2.tmp.$$" "$2"
}

save() {
  local partial=$1 checkpoint=$2 saved=0 kept=0
  [ -f "$partial/run.json" ] || die "$partial is no partial folder (no run.json)"
  [ ! -e "$checkpoint" ] || [ -d "$checkpoint" ] || die "$checkpoint is not a folder"
  if [ -f "$checkpoint/run.json" ]; then
    cmp -s "$partial/run.json" "$checkpoint/run.json" ||
      die "$checkpoint/run.json differs from $partial/run.json: a checkpoint of another run"
  fi
  mkdir -p "$checkpoint/tasks"
  for file in "${RUN_FILES[@]}"; do
    [ -f "$partial/$file" ] && { copy_new "$partial/$file" "$checkpoint/$file" || true; }
  done
  local task id
  for task in "$partial"/tasks/*/; do
    [ -d "$task" ] || continue
    id=$(basename "$task")
    if [ -d "$checkpoint/tasks/$id" ]; then
      for file in "$task"*; do
        cmp -s "$file" "$checkpoint/tasks/$id/$(basename "$file")" ||
          die "$checkpoint/tasks/$id differs from $task: another run's records (nothing replaced)"
      done
      kept=$((kept + 1))
    else
      rm -rf "$checkpoint/tasks/.$id.tmp.$$"
      cp -r "$task" "$checkpoint/tasks/.$id.tmp.$$"
      mv "$checkpoint/tasks/.$id.tmp.$$" "$checkpoint/tasks/$id"
      saved=$((saved + 1))
    fi
  done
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
