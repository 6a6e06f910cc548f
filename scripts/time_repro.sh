#!/usr/bin/env bash
# The full run's time budget (10 minutes on 2 cores, docs/outputs.md), measured as a new user meets it:
# a fresh clone of this repository's HEAD with an empty DVC cache, `dvc repro -f` of every stage, then the
# stages' own wall times (logs/timings/), the whole run's wall time against the budget, and whether the
# run left git clean (every output and dvc.lock byte-identical to the committed ones).
#   scripts/time_repro.sh [CLONE_DIR]      (default: a new temporary folder; the venv must be active)
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
dir="${1:-$(mktemp -d)/clone}"
budget=600
git clone -q "$repo" "$dir"
cd "$dir"
dvc cache dir --local "$dir.cache"
start=$(date +%s.%N)
# -f: every stage runs (a plain `dvc repro` skips the stages whose deps and committed outputs came
# out byte-identical, check_config, evaluate and report, and so times less than the whole run)
PYTHONPATH="$dir/src" dvc repro -f > "$dir.log" 2>&1 || { tail -20 "$dir.log"; echo "dvc repro failed (log: $dir.log)"; exit 1; }
end=$(date +%s.%N)
python3 - "$dir" <<'PY'
import json, sys
from pathlib import Path
root = Path(sys.argv[1]) / "logs" / "timings"
rows = sorted((str(p.relative_to(root).with_suffix("")), json.loads(p.read_text())["wall_time_s"]) for p in root.rglob("*.json"))
for name, s in rows:
    print(f"  {name:32s} {s:8.1f} s")
print(f"  {'stages (their own work)':32s} {sum(s for _, s in rows):8.1f} s over {len(rows)} timed stages")
PY
wall=$(python3 -c "print(round($end - $start, 1))")
echo "dvc repro -f: $(grep -c "^Running stage" "$dir.log") stages run, $wall s wall on $(nproc) cores (budget $budget s: $(python3 -c "print('met' if $wall <= $budget else 'NOT met')"))"
changed=$(git status --short | wc -l)
echo "git status after the run: $changed changed paths$([ "$changed" = 0 ] && echo ' (every output and dvc.lock as committed)')"
echo "clone: $dir (log $dir.log)"
