#!/usr/bin/env bash
# The tuning runs of PROTOCOL.md, one comparison folder per (arm, setting), 2 tuning trials each, scored on
# the tuning layouts. Resumable: run it again and every folder goes on from its last committed generation;
# a folder with a summary.json is done and skipped, and one without its database starts from its committed
# snapshot (comparison.snapshot.db). WORKERS (default 2) sets the local Ray's workers. To commit a running
# folder: python -m services.experiments.paper_comparison.snapshot docs/results/small/v3/tuning/<folder>
set -euo pipefail
cd "$(dirname "$0")/../../../.."
SWARMEVO=${SWARMEVO:-.venv/bin/swarmevo}
OUT=docs/results/small/v3/tuning
COMMON=(--preset small --trials 2 --fitness F2 --first-seed 5000 --layout-seed 1618033 --workers "${WORKERS:-2}")

declare -A SINGLE=([P]="" [G40]="--set mu=10 --set lam=60 --set generations=40" [E1]="--set episodes=1 --set generations=40")
declare -A COMPOSITE=([P]="" [A]="--set allocation_lam=100 --set allocation_episodes=1"
  [LA]="--set generations=30 --set allocation_generations=17 --set allocation_lam=100 --set allocation_episodes=1")

run() {  # arm setting flags...
  local arm=$1 setting=$2; shift 2
  local dir=$OUT/$arm-$setting
  [ -f "$dir/summary.json" ] && { echo "done: $dir"; return; }
  # a committed snapshot (services/experiments/paper_comparison/snapshot.py) stands in for a lost database
  if [ ! -f "$dir/comparison.db" ] && [ -f "$dir/comparison.snapshot.db" ]; then
    rm -f "$dir/comparison.db-wal" "$dir/comparison.db-shm"  # a stale WAL must not be replayed into it
    cp "$dir/comparison.snapshot.db" "$dir/comparison.db"
  fi
  echo "== $arm $setting $(date -u +%H:%M:%S)"
  # shellcheck disable=SC2086
  "$SWARMEVO" experiment paper-comparison "${COMMON[@]}" --arms "$arm" "$@" --out "$dir"
}

# Setting by setting across the arms, so that an interrupted tuning has spent about the same on each arm.
for s in P A LA; do
  # shellcheck disable=SC2086
  run composite-F2 "$s" ${COMPOSITE[$s]}
  single=$( [ "$s" = P ] && echo P || { [ "$s" = A ] && echo G40 || echo E1; } )
  # shellcheck disable=SC2086
  run single-a-F2 "$single" ${SINGLE[$single]}
  # shellcheck disable=SC2086
  run single-b-F2 "$single" ${SINGLE[$single]}
done
