#!/usr/bin/env bash
# The grid of docs/results under one protocol, at the one revision its records name, resumable across sessions.
#
#     benchmarks/protocol_grid.sh [WORKTREE]        (default WORKTREE: ../ropeplan-grid)
#
# Reads the revision from a committed record (config.provenance.revision.commit), checks that revision out into
# WORKTREE (a git worktree, so the rows keep being made by the same code whatever main has become), and runs the
# grid from it into this checkout's docs/results, five seeds at a time for every task so that every row grows
# alike: Untangle 25 seeds of six methods, Threading 50 of four, Pulling 25 of two. Each command resumes where the
# directory stopped; run it with the pinned software (pip install ".[sim,fast]" -c docs/results/constraints.txt).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
tree="${1:-$here/../ropeplan-grid}"
out="$here/docs/results"
# a trial is killed after this many wall seconds: tamp50 takes up to an hour of a quiet 2-core machine, more beside
# other work; a trial the harness ends says nothing about its method and is left out of the tables
timeout="${GRID_TIMEOUT:-14400}"
rev=$(python - "$out" <<'PY'
import json, pathlib, sys
for path in sorted(pathlib.Path(sys.argv[1]).glob("*/*/seed_*.json")):
    commit = ((json.loads(path.read_text()).get("config") or {}).get("provenance") or {}).get("revision", {}).get("commit")
    if commit:
        print(commit)
        break
else:
    sys.exit("no record in docs/results names its revision: start the grid with ropeplan bench from a clean checkout")
PY
)
if [ ! -d "$tree" ]; then
  git -C "$here" worktree add --detach "$tree" "$rev"
fi
test "$(git -C "$tree" rev-parse HEAD)" = "$rev" || { echo "$tree is not at $rev" >&2; exit 2; }
# the trial bank of this checkout: the same trials, without re-running the acceptance test of banked seeds
mkdir -p "$tree/src/ropeplan/tasks/trial_bank"
cp "$here"/src/ropeplan/tasks/trial_bank/*.json "$tree/src/ropeplan/tasks/trial_bank/" 2>/dev/null || true
export PYTHONPATH="$tree/src"
cd "$tree"
for chunk in 0-4 5-9 10-14 15-19 20-24; do
  lo=${chunk%-*}; hi=${chunk#*-}
  python -m ropeplan bench untangle --methods signature,signature-paper,always-blocklist,no-signature,tamp5,tamp50 \
    --seeds "$chunk" --out "$out" --timeout "$timeout"
  python -m ropeplan bench threading --methods signature,signature-paper,tamp5,wang --seeds "$((lo * 2))-$((hi * 2 + 1))" \
    --out "$out" --timeout "$timeout"
  python -m ropeplan bench pulling --methods signature,signature-paper --seeds "$chunk" --out "$out" --timeout "$timeout"
done
python -m ropeplan report "$out" --into "$here/README.md" --into "$here/docs/RESULTS.md"
