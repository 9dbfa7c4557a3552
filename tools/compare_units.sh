#!/usr/bin/env bash
# Basic units per worker thread, 8 against 16, on boxes with one robot: the same 4M
# agent-step budget, evaluation and seed for both, trained one after the other on the
# current build, then one figure of held-out AUC against agent-steps and one against
# wall time (RESULTS.md, "Units per thread"). Usage: bash tools/compare_units.sh
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/units
mkdir -p "$OUT" docs/results
for u in 8 16; do
  deepig train --task boxes --robots 1 --agent-steps 4000000 --threads 2 --units "$u" \
    --eval-interval 30 --eval-episodes 50 --checkpoint-minutes 3 --out "$OUT/boxes-n1-u$u"
  cp "$OUT/boxes-n1-u$u/learning_curve.csv" "docs/results/units-u$u.csv"
done
python3 - <<'PY'
from deepig.plots import plot_learning_curves

curves = {
    "2 threads x 8 units": "docs/results/units-u8.csv",
    "2 threads x 16 units": "docs/results/units-u16.csv",
}
refs = {"meander (63.2)": 63.2, "random walk (115.9)": 115.9}
for x, name in (("env_steps", "steps"), ("wall_seconds", "time")):
    plot_learning_curves(curves, f"docs/results/units-8-vs-16-{name}.png", refs,
                         title="boxes, one robot: units per thread", x=x)
PY
