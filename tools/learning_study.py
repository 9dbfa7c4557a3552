"""The learning study of RESULTS.md ("Learning study"): runs and summarises its trials.

Each trial trains MR-A3C on boxes, one robot, 2 threads x 8 units, from ``preset="paper"``
(Table I, global view) with the trial's options on top, for a fixed agent-step budget,
with the held-out greedy AUC on 50 episodes every 30 s (the learning curve), then
evaluates the final policy on 200 held-out episodes.

    python tools/learning_study.py run NAME STEPS SEED key=value ... [--out runs/study]
    python tools/learning_study.py summarize [--out runs/study] [--budgets 1500000 2500000]
        [--plot docs/results/study.png --groups 'label=name1,name2' ...]

``run`` appends the trial's result to ``OUT/results.jsonl`` and writes its curve to
``OUT/NAME_sSEED/learning_curve.csv``. ``summarize`` prints a Markdown table per
trial name: the held-out AUC at each budget (interpolated on the curve; mean and spread
over the seeds run), the final 200-episode AUC and the wall time; ``--plot`` draws the
named groups' curves with their seed spread (``deepig.plots.plot_seed_spread``).
Wall times depend on what else the machine ran; compare trials by agent-steps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np


def parse_value(text: str) -> Any:
    """``True``/``False``, an int, a float, or the string itself."""
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def run(name: str, steps: int, seed: int, options: dict[str, Any], out: Path) -> dict[str, Any]:
    """Trains one trial and records it."""
    import deepig

    t0 = time.time()
    trainer = deepig.Trainer(
        task="boxes",
        robots=1,
        threads=2,
        units=8,
        agent_steps=steps,
        seed=seed,
        eval_interval=30,
        eval_episodes=50,
        progress=False,
        out=out / f"{name}_s{seed}",
        preset="paper",
        **options,
    )
    policy = trainer.train()
    result = dict(
        name=name,
        seed=seed,
        opts=options,
        steps=steps,
        wall=time.time() - t0,
        auc200=policy.evaluate(episodes=200)["mean_auc"],
    )
    with open(out / "results.jsonl", "a") as f:
        f.write(json.dumps(result) + "\n")
    print(json.dumps(result), flush=True)
    return result


def auc_at(curve: dict[str, list[float]], steps: float) -> float:
    """The curve's held-out AUC at ``steps`` agent-steps (NaN beyond its end)."""
    xs = curve["env_steps"]
    if steps > xs[-1] * 1.02:
        return float("nan")
    return float(np.interp(steps, xs, curve["mean_auc"]))


def spread(values: list[float]) -> str:
    """``mean`` for one value, ``mean ± sd (n)`` for several, ``-`` for none."""
    v = [x for x in values if x == x]
    if not v:
        return "-"
    if len(v) == 1:
        return f"{v[0]:.1f}"
    return f"{np.mean(v):.1f} ± {np.std(v, ddof=1):.1f} ({len(v)})"


def summarize(out: Path, budgets: list[int]) -> str:
    """The Markdown table of every trial name in ``OUT/results.jsonl``."""
    from deepig.curves import read_learning_curve

    by_name: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for line in (out / "results.jsonl").read_text().splitlines():
        r = json.loads(line)
        by_name[r["name"]].append(r)
    head = (
        "| trial | options | seeds | "
        + " | ".join(f"AUC at {b / 1e6:g}M (50 ep.)" for b in budgets)
        + " | last curve point (50 ep.) | final AUC (200 ep.) | agent-steps | wall min |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for name, runs in by_name.items():
        curves = [
            read_learning_curve(out / f"{name}_s{r['seed']}" / "learning_curve.csv") for r in runs
        ]
        opts = ", ".join(f"{k}={v}" for k, v in runs[0]["opts"].items())
        cells = [spread([auc_at(c, b) for c in curves]) for b in budgets]
        last = ", ".join(
            f"{c['mean_auc'][-1]:.1f} at {c['env_steps'][-1] / 1e6:.2f}M" for c in curves
        )
        final = ", ".join(
            f"{r['auc200']:.1f} at {r['steps'] / 1e6:g}M" if r["auc200"] == r["auc200"] else "-"
            for r in runs
        )
        budgets_run = "/".join(f"{r['steps'] / 1e6:g}M" for r in runs)
        lines.append(
            f"| {name} | {opts} | {','.join(str(r['seed']) for r in runs)} | "
            + " | ".join(cells)
            + f" | {last} | {final} | {budgets_run} | "
            f"{spread([r['wall'] / 60 for r in runs])} |"
        )
    return "\n".join(lines)


def main() -> int:
    """Command line."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("name")
    r.add_argument("steps", type=float)
    r.add_argument("seed", type=int)
    r.add_argument("options", nargs="*", help="key=value trainer or env options")
    r.add_argument("--out", type=Path, default=Path("runs/study"))
    s = sub.add_parser("summarize")
    s.add_argument("--out", type=Path, default=Path("runs/study"))
    s.add_argument("--budgets", type=int, nargs="+", default=[1_500_000, 2_500_000])
    s.add_argument("--plot", type=Path, default=None)
    s.add_argument("--groups", nargs="*", default=[], help="label=name1,name2 (seeds pooled)")
    args = ap.parse_args()
    if args.command == "run":
        args.out.mkdir(parents=True, exist_ok=True)
        options = dict(kv.split("=", 1) for kv in args.options)
        run(
            args.name,
            int(args.steps),
            args.seed,
            {k: parse_value(v) for k, v in options.items()},
            args.out,
        )
        return 0
    print(summarize(args.out, args.budgets))
    if args.plot:
        from deepig.plots import plot_seed_spread

        groups = {}
        for g in args.groups:
            label, names = g.split("=", 1)
            groups[label] = sorted(
                p for n in names.split(",") for p in args.out.glob(f"{n}_s*/learning_curve.csv")
            )
        import deepig
        from deepig.planners import make, run_episodes

        vec = deepig.VecEnv(num_envs=50, num_threads=2, num_robots=1)
        refs = {
            f"{m} (same 50 episodes)": float(
                run_episodes(make(m), vec, seed=1_000_000_007)["auc"].mean()
            )
            for m in ("meander", "smart_random")
        }
        plot_seed_spread(
            groups,
            args.plot,
            references=refs,
            title="MR-A3C on boxes, N = 1: held-out AUC (50 episodes)",
        )
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
