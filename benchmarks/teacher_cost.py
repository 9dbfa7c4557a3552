"""What a teacher costs the C++ MR-A3C trainer's throughput, side by side in one run.

Teacher-guided training (`imitation_coef`, docs/training.md "Learning from a teacher")
runs a planner on every world the learner steps; the oracle searches 4^4 move sequences
per robot-step, the posterior planner 64 sampled fields and as many sequences on each.
Same task and protocol as benchmarks/trainer_throughput.py (boxes, 10x10,
one robot, 42x42 observations, 2 worker threads, 8 units each, no evaluations) with the
tuned preset's egocentric view, in --rounds interleaved rounds (without, then with, then
with, then without, ...) of --seconds each; the table gives each one's median round and
the median of the per-round ratios.

    python benchmarks/teacher_cost.py [--teacher oracle|posterior] [--samples 16 32 64 128]
        [--seconds 20] [--rounds 3] [--markdown]

With the posterior teacher, ``--samples`` gives one row per count of fields it draws
per decision (the trainer option ``teacher_samples``), all in the same interleaved rounds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cpu import cpu_name  # noqa: E402
from trainer_throughput import interleaved_rates  # noqa: E402


def main() -> None:
    """Command line: ``--teacher``, ``--samples``, ``--seconds``, ``--rounds``, ``--units``,
    ``--markdown``."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--teacher",
        default="oracle",
        choices=["oracle", "posterior", "meander", "smart_random", "random"],
    )
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--units", type=int, default=8, help="basic units per worker thread")
    p.add_argument(
        "--samples",
        type=int,
        nargs="+",
        default=None,
        help="posterior only: one teacher row per count of fields drawn per decision "
        "(teacher_samples; default: the trainer's 64)",
    )
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args()
    if args.samples is not None and args.teacher != "posterior":
        p.error("--samples is the posterior teacher's (teacher_samples)")
    base = {"view": "egocentric"}
    teacher = {**base, "imitation_coef": 1.0, "imitation_teacher": args.teacher}
    configs: dict[str, dict] = {"no teacher": base}
    if args.samples is None:
        configs[f"teacher {args.teacher}"] = teacher
    else:
        for k in args.samples:
            configs[f"teacher posterior, {k} samples"] = {**teacher, "teacher_samples": k}
    names = list(configs)
    rates = interleaved_rates(configs, args.rounds, args.seconds, args.units)
    rows = [(names[0], float(np.median(rates[names[0]])), 1.0)]
    for name in names[1:]:
        ratio = float(np.median(np.array(rates[name]) / np.array(rates[names[0]])))
        rows.append((name, float(np.median(rates[name])), ratio))
    setup = f"{args.rounds} rounds x {args.seconds:g} s, 2 threads x {args.units} units"
    print(f"\nCPU: {cpu_name()}; {setup}")
    if args.markdown:
        print("\n| trainer | agent-steps/s (median) | / no teacher |\n|---|---:|---:|")
        for name, rate, rel in rows:
            print(f"| {name} | {rate:,.0f} | {rel:.2f} |")
    else:
        for name, rate, rel in rows:
            print(f"{name:>16}: {rate:10,.0f} agent-steps/s  ({rel:.2f} x)")


if __name__ == "__main__":
    main()
