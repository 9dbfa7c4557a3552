#!/usr/bin/env bash
# Basic units per worker thread, 8 against 16, on boxes with one robot: the same 4M
# agent-step budget, evaluation and training seeds for both, trained one after the other
# on the current build, then one figure of held-out AUC against agent-steps and one
# against wall time (RESULTS.md, "Units per thread").
# Usage: bash tools/compare_units.sh [seed ...]   (default: seeds 0 and 1). A run whose
# CSV is already in docs/results/ is not trained again (delete the CSVs to redo them all).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=runs/units
SEEDS=("$@")
[ ${#SEEDS[@]} -eq 0 ] && SEEDS=(0 1)
mkdir -p "$OUT" docs/results
for seed in "${SEEDS[@]}"; do
  for u in 8 16; do
    name="u$u-seed$seed"
    if [ -f "docs/results/units-$name.csv" ]; then echo "$name: done already"; continue; fi
    deepig train --task boxes --robots 1 --agent-steps 4000000 --threads 2 --units "$u" \
      --seed "$seed" --eval-interval 30 --eval-episodes 50 --checkpoint-minutes 3 \
      --out "$OUT/boxes-n1-$name"
    cp "$OUT/boxes-n1-$name/learning_curve.csv" "docs/results/units-$name.csv"
  done
done
python3 - "${SEEDS[@]}" <<'PY'
import sys

from deepig.plots import plot_learning_curves

curves = {
    f"2 threads x {u} units, seed {seed}": f"docs/results/units-u{u}-seed{seed}.csv"
    for seed in sys.argv[1:]
    for u in (8, 16)
}
refs = {"meander (63.2)": 63.2, "random walk (115.9)": 115.9}
for x, name in (("env_steps", "steps"), ("wall_seconds", "time")):
    plot_learning_curves(curves, f"docs/results/units-8-vs-16-{name}.png", refs,
                         title="boxes, one robot: units per thread", x=x)
PY
