#!/usr/bin/env bash
# The final runs of PROTOCOL.md: each arm at its frozen setting, and the ablation's variants, in one folder
# (one database, so composite-F1 and the variants take the stages they share with another run from the
# stage cache). Resumable: run it again and every run goes on from its last committed generation.
#
# Before it, once every tuning folder is done, freeze the settings by the protocol's rule:
#   .venv/bin/python -m services.experiments.paper_comparison.select docs/results/small/v3/tuning docs/results/small/v3/settings
# which writes settings/<arm>.json and, unless composite-F2 kept the preset, settings/ablation/*.json.
# WORKERS (default 2) sets the local Ray's workers. To commit a running folder:
#   .venv/bin/python -m services.experiments.paper_comparison.snapshot --lean docs/results/small/v3/final
# When the last run is done the comparison writes its report into the folder. Then slim its database to
# commit it in place of the snapshot, and ship its champions (the v2 ones, F1's single arms among them,
# which v3 does not run, go to the history folder). All 41 runs were done on 2026-12-24 and their slimmed
# database is committed: run again, this evolves nothing and writes the same report.
#   .venv/bin/python -m services.experiments.paper_comparison.snapshot --lean --in-place docs/results/small/v3/final
#   .venv/bin/python -m services.experiments.paper_comparison.ship docs/results/small/v3/final \
#     docs/results/small/champions --history docs/results/small/v2-champions --drop single-a-F1 --drop single-b-F1
set -euo pipefail
cd "$(dirname "$0")/../../../.."
SWARMEVO=${SWARMEVO:-.venv/bin/swarmevo}
V3=docs/results/small/v3
OUT=$V3/final
if [ ! -f "$V3/settings/composite-F2.json" ]; then
  echo "final.sh: no frozen settings in $V3/settings yet; run the selection first (see the top of this file)" >&2
  exit 2
fi
# The stage cache keys every stage by the digest of the code it depends on (services/run/stage_cache.py):
# under other code no stage evolved so far would be found, and every shared stage would be evolved again.
# The digest the final runs go on under is committed beside them; a change of that code after they began
# is a deviation of the protocol (listed in PROTOCOL.md), so it is refused unless FINAL_CODE_CHANGE=1 says
# it is meant.
PYTHON=${PYTHON:-$(dirname "$SWARMEVO")/python}  # the interpreter of the swarmevo that runs them
if [ ! -f "$OUT/code.digest" ]; then
  echo "final.sh: $OUT/code.digest is missing: it holds the digest the final runs began under" >&2
  echo "(git checkout -- $OUT/code.digest)" >&2
  exit 2
fi
began=$(cat "$OUT/code.digest")
now=$("$PYTHON" -c "from services.run.stage_cache import code_digest; print(code_digest())")
if [ "$now" != "$began" ]; then
  if [ "${FINAL_CODE_CHANGE:-0}" != 1 ]; then
    echo "final.sh: the code under worker/, services/es/ and services/run/ differs from the code the final runs" >&2
    echo "began under (digest $now, not $began), so the stage cache would evolve its stages again." >&2
    echo "Restore that code (git log -- $OUT/code.digest names the commit that recorded it), or set" >&2
    echo "FINAL_CODE_CHANGE=1" >&2
    echo "and list the change under PROTOCOL.md's Deviations." >&2
    exit 2
  fi
  echo "final.sh: WARNING: running on changed code (digest $now, the runs began under $began), as" \
    "FINAL_CODE_CHANGE=1 asks: stages the runs share are evolved again; list it under PROTOCOL.md's Deviations" >&2
fi
if [ ! -f "$OUT/comparison.db" ] && [ -f "$OUT/comparison.snapshot.db" ]; then
  rm -f "$OUT/comparison.db-wal" "$OUT/comparison.db-shm"  # a stale WAL must not be replayed into it
  cp "$OUT/comparison.snapshot.db" "$OUT/comparison.db"
fi
ABLATION=()
if [ -d "$V3/settings/ablation" ]; then
  ABLATION=(--variants "$V3/settings/ablation")
  for f in "$V3"/settings/ablation/*.json; do
    ABLATION+=(--arm-trials "$(basename "$f" .json)=3")  # 3 trials each, seeds 3000-3002
  done
fi
"$SWARMEVO" experiment paper-comparison --preset small --fitness both \
  --arms composite-F1,composite-F2,single-a-F2,single-b-F2 --trials 8 --arm-trials composite-F1=5 \
  "${ABLATION[@]}" --settings "$V3/settings" --first-seed 3000 --layout-seed 1414213 \
  --workers "${WORKERS:-2}" --out "$OUT"
