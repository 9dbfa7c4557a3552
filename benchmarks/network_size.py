"""Training throughput of the C++ MR-A3C at two LSTM sizes, side by side in one run.

The LSTM's size is the one network size that is an option (`hidden`, docs/training.md,
"Network size"); this measures what a larger one costs. Same task and protocol as
benchmarks/trainer_throughput.py (boxes, 10x10, one robot, 42x42 observations, Table I, 2
worker threads, 8 units each, no evaluations), in --rounds interleaved rounds (A then B,
then B then A, ...) of --seconds each; the table gives each size's median round and the
median of the per-round ratios.

    python benchmarks/network_size.py [--sizes 256 512] [--seconds 20] [--rounds 3] [--markdown]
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
    """Command line: ``--sizes A B``, ``--seconds``, ``--rounds``, ``--units``, ``--markdown``."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--sizes", type=int, nargs=2, default=[256, 512], metavar=("A", "B"))
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--units", type=int, default=8, help="basic units per worker thread")
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args()
    a, b = args.sizes
    if a == b or min(a, b) < 1:
        p.error(f"--sizes: give two different sizes >= 1, got {a} and {b}")
    configs = {f"hidden {size}": {"hidden": size} for size in (a, b)}
    rates = interleaved_rates(configs, args.rounds, args.seconds, args.units)
    ratio = float(np.median(np.array(rates[f"hidden {b}"]) / np.array(rates[f"hidden {a}"])))
    rows = [
        (f"hidden {a}", float(np.median(rates[f"hidden {a}"])), 1.0),
        (f"hidden {b}", float(np.median(rates[f"hidden {b}"])), ratio),
    ]
    setup = f"{args.rounds} rounds x {args.seconds:g} s, 2 threads x {args.units} units"
    print(f"\nCPU: {cpu_name()}; {setup}")
    if args.markdown:
        print(f"\n| LSTM | agent-steps/s (median) | / hidden {a} |\n|---|---:|---:|")
        for name, rate, rel in rows:
            print(f"| {name} | {rate:,.0f} | {rel:.2f} |")
    else:
        for name, rate, rel in rows:
            print(f"{name:>12}: {rate:10,.0f} agent-steps/s  ({rel:.2f} x)")


if __name__ == "__main__":
    main()
