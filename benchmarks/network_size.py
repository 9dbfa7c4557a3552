"""Training throughput of the C++ MR-A3C at two network sizes, side by side in one run.

Two sizes of the network are options (docs/training.md, "Network size"): the LSTM's
(`hidden`, --sizes) and the convolutions' filters (`channels`, --option channels --sizes
32 64); this measures what a larger one costs. Same task and protocol as
benchmarks/trainer_throughput.py (boxes, 10x10, one robot, 42x42 observations, Table I, 2
worker threads, 8 units each, no evaluations), in --rounds interleaved rounds (A then B,
then B then A, ...) of --seconds each; the table gives each size's median round and the
median of the per-round ratios.

    python benchmarks/network_size.py [--option hidden|channels] [--sizes 256 512]
        [--seconds 20] [--rounds 3] [--markdown]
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
    """Command line: ``--option``, ``--sizes A B``, ``--seconds``, ``--rounds``, ``--units``,
    ``--markdown``."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--option", choices=["hidden", "channels"], default="hidden")
    p.add_argument(
        "--sizes",
        type=int,
        nargs=2,
        default=None,
        metavar=("A", "B"),
        help="default 256 512 (hidden), 32 64 (channels)",
    )
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--units", type=int, default=8, help="basic units per worker thread")
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args()
    key = args.option
    a, b = args.sizes or ([256, 512] if key == "hidden" else [32, 64])
    if a == b or min(a, b) < 1:
        p.error(f"--sizes: give two different sizes >= 1, got {a} and {b}")
    configs = {f"{key} {size}": {key: size} for size in (a, b)}
    rates = interleaved_rates(configs, args.rounds, args.seconds, args.units)
    ratio = float(np.median(np.array(rates[f"{key} {b}"]) / np.array(rates[f"{key} {a}"])))
    rows = [
        (f"{key} {a}", float(np.median(rates[f"{key} {a}"])), 1.0),
        (f"{key} {b}", float(np.median(rates[f"{key} {b}"])), ratio),
    ]
    setup = f"{args.rounds} rounds x {args.seconds:g} s, 2 threads x {args.units} units"
    print(f"\nCPU: {cpu_name()}; {setup}")
    if args.markdown:
        what = "LSTM" if key == "hidden" else "filters"
        print(f"\n| {what} | agent-steps/s (median) | / {key} {a} |\n|---|---:|---:|")
        for name, rate, rel in rows:
            print(f"| {name} | {rate:,.0f} | {rel:.2f} |")
    else:
        for name, rate, rel in rows:
            print(f"{name:>12}: {rate:10,.0f} agent-steps/s  ({rel:.2f} x)")


if __name__ == "__main__":
    main()
