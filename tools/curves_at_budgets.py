"""Held-out AUC of several learning curves at the same agent-step budgets, and a plot.

Each curve is ``LABEL=CSV[+CSV...]``: a run's learning-curve CSV, or a run and the
runs that resumed it (the later CSVs' rows follow the earlier ones; a resumed run's
first row, which evaluates its start, is dropped). At each budget the table gives the
mean of the curve's evaluations within +-``--window`` agent-steps of it (the curves are
noisy: one evaluation on 200 episodes has a standard error of ~0.8 AUC), and the number
of evaluations averaged. ``--plot`` draws the curves against agent-steps with
``deepig.curves.plot_learning_curves``.

    python tools/curves_at_budgets.py "tuned=RUN/learning_curve.csv" \\
        "teacher=FIRST/learning_curve.csv+RESUMED/learning_curve.csv" \\
        --budgets 1e6 5e6 10e6 20e6 --plot OUT.png --reference meander=65.46
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import numpy as np
from deepig.curves import plot_learning_curves, read_learning_curve


def joined(spec: str) -> dict[str, list[float]]:
    """The rows of ``CSV[+CSV...]``, each resumed run's first row dropped."""
    out: dict[str, list[float]] = {}
    for i, path in enumerate(spec.split("+")):
        curve = read_learning_curve(path)
        if not curve:
            raise SystemExit(f"{path}: an empty learning curve")
        keys = ["env_steps", "wall_seconds", "mean_auc", "std_auc"]
        for key in keys:
            out.setdefault(key, []).extend(curve[key][1 if i else 0 :])
    return out


def main() -> int:
    """Command line: curves, ``--budgets``, ``--window``, ``--plot``, ``--reference``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("curves", nargs="+", metavar="LABEL=CSV[+CSV...]")
    ap.add_argument("--budgets", type=float, nargs="+", required=True)
    ap.add_argument("--window", type=float, default=0.6e6)
    ap.add_argument("--plot", type=Path)
    ap.add_argument("--reference", action="append", default=[], metavar="LABEL=AUC")
    args = ap.parse_args()
    curves = {}
    for spec in args.curves:
        label, sep, paths = spec.partition("=")
        if not sep:
            raise SystemExit(f"{spec!r}: give LABEL=CSV[+CSV...]")
        curves[label] = joined(paths)
    print("| curve | " + " | ".join(f"{b / 1e6:g}M" for b in args.budgets) + " |")
    print("|---|" + "---:|" * len(args.budgets))
    for label, c in curves.items():
        x, y = np.array(c["env_steps"]), np.array(c["mean_auc"])
        cells = []
        for b in args.budgets:
            near = (x >= b - args.window) & (x <= b + args.window)
            cells.append(f"{y[near].mean():.1f} ({near.sum()})" if near.any() else "-")
        print(f"| {label} | " + " | ".join(cells) + " |")
    if args.plot:
        refs = {}
        for spec in args.reference:
            label, _, value = spec.partition("=")
            refs[label] = float(value)
        with tempfile.TemporaryDirectory() as tmp:
            paths = {}
            for i, (label, c) in enumerate(curves.items()):
                path = Path(tmp) / f"{i}.csv"
                with open(path, "w", newline="") as f:
                    w = csv.writer(f)
                    w.writerow(list(c))
                    w.writerows(zip(*c.values()))
                paths[label] = path
            plot_learning_curves(
                paths,
                args.plot,
                references=refs,
                title="boxes, one robot: held-out AUC (200 episodes)",
                x="env_steps",
            )
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
