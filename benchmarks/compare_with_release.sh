#!/usr/bin/env bash
# Benchmark this tree against a previous release in the same run (the machines are noisy: compare
# ratios). Usage: benchmarks/compare_with_release.sh [REV] [ROUNDS]   (default REV = v0.1 commit)
# Makes a git worktree of REV in a temporary folder, runs `turbotrack bench --json` alternately on
# REV and on this tree (ROUNDS times each, same virtual environment) and prints both series and the
# ratio of the medians.
set -euo pipefail
cd "$(dirname "$0")/.."
REV=${1:-994afb6a0ddf7881cbf2c24c215bc4294455bf18}
ROUNDS=${2:-2}
PY=${PY:-.venv/bin/python}
WT=$(mktemp -d)/release
git worktree add --detach "$WT" "$REV" >/dev/null
trap 'git worktree remove --force "$WT" >/dev/null 2>&1 || true' EXIT
OUT=${OUT:-turbotrack-out/bench-compare}
mkdir -p "$OUT"
for i in $(seq 1 "$ROUNDS"); do
  (cd "$WT" && PYTHONPATH="$WT/src" "$OLDPWD/$PY" -m turbotrack.cli bench --json) > "$OUT/release_$i.json"
  "$PY" -m turbotrack.cli bench --json > "$OUT/this_$i.json"
done
"$PY" - "$OUT" "$ROUNDS" <<'PYEOF'
import json, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
rel = [json.load(open(f"{out}/release_{i}.json")) for i in range(1, n + 1)]
new = [json.load(open(f"{out}/this_{i}.json")) for i in range(1, n + 1)]
print(f"{'figure':26s} {'release':>22s} {'this tree':>22s} {'ratio':>7s}")
for k in rel[0]:
    a = [r[k] for r in rel if r.get(k) is not None]
    b = [r[k] for r in new if r.get(k) is not None]
    if a and b:
        ma, mb = statistics.median(a), statistics.median(b)
        print(f"{k:26s} {', '.join(f'{v:g}' for v in a):>22s} {', '.join(f'{v:g}' for v in b):>22s} "
              f"{mb / ma:7.3f}")
PYEOF
