"""The posterior planner's decision time: C++ against its NumPy prototype, side by side.

    python benchmarks/posterior_planner.py [--episodes 3] [--samples 64]

Both decide every step of the same one-robot boxes episodes (10x10, nt = 140) on one
thread: the C++ planner (``deepig.planners.make("posterior")``, plan/posterior.cc)
through ``Planner.evaluate`` with one thread, and the NumPy prototype in
tools/posterior_planner.py through tools/informed_planners.py's episode loop. Prints
the microseconds per decision of each, their ratio, and each one's mean AUC on those
episodes (a check that both played, not a comparison: few episodes).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from cpu import cpu_name  # noqa: E402

SEED = 18_400_000_000


def main() -> None:
    """Command line: ``--episodes``, ``--samples``."""
    import deepig
    import posterior_planner
    from deepig.datasets import task_fields
    from informed_planners import run

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=3)
    ap.add_argument("--samples", type=int, default=64)
    args = ap.parse_args()
    config = deepig.make_config(**task_fields("boxes"), num_robots=1)
    decisions = args.episodes * config.nt
    seeds = range(SEED, SEED + args.episodes)

    planner = deepig.planners.make("posterior", samples=args.samples, seed=1)
    planner.evaluate(seeds[:1], num_threads=1)  # builds and caches the core
    start = time.perf_counter()
    cxx = planner.evaluate(seeds, num_threads=1)
    cxx_us = (time.perf_counter() - start) / decisions * 1e6

    post = posterior_planner.BoxPosterior(config)
    act = posterior_planner.posterior_act(
        post, config, args.samples, 4, 0.9, seed=1, tail="max", tail_discount=0.9
    )
    ref = run("numpy", act, config, args.episodes, SEED)
    ref_us = ref.seconds / decisions * 1e6

    print(
        f"CPU: {cpu_name()}; {args.episodes} episodes x {config.nt} decisions, "
        f"{args.samples} samples, one thread"
    )
    print("| planner | us per decision | / C++ | mean AUC |\n|---|---:|---:|---:|")
    print(f"| C++ (`posterior`) | {cxx_us:,.0f} | 1 | {cxx['auc'].mean():.1f} |")
    print(f"| NumPy prototype | {ref_us:,.0f} | {ref_us / cxx_us:,.0f} | {ref.auc_mean:.1f} |")


if __name__ == "__main__":
    main()
