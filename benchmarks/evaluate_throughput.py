"""Monte Carlo evaluation throughput: deepig.evaluate against the plain Python loop.

Measured side by side in one run, on the same episodes (boxes, 10x10, nt = 140):
  - a policy (the paper's network): deepig.evaluate in C++ on 1 and 2 threads, against
    the Python loop planners.run_episodes over a VecEnv of the same episodes with
    Policy.act batched over all of them (the fastest a Python user gets without it);
  - the meander planner, the same way.

    python benchmarks/evaluate_throughput.py [--episodes 256] [--robots 1] [--markdown]
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Callable

import deepig
import numpy as np
from deepig import planners

SEED = 5_000_000_000


def _best(fn: Callable[[], Any], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    """Prints episodes/s of each way and the ratios."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=256)
    p.add_argument("--robots", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args()
    policy = deepig.Policy(deepig.nn_init(0))
    b, n = args.episodes, args.robots
    rows = []
    for label, method in (("policy", policy), ("meander", planners.make("meander"))):
        times = {}
        for threads in (1, 2):
            times[f"evaluate, {threads} thread(s)"] = _best(
                lambda m=method, k=threads: deepig.evaluate(
                    [m], episodes=b, robots=n, seed=SEED, num_threads=k
                ),
                args.repeats,
            )
        env = deepig.VecEnv(num_envs=b, num_robots=n, num_threads=2)
        times["Python loop (VecEnv, 2 threads)"] = _best(
            lambda m=method, e=env: planners.run_episodes(m, e, seed=SEED), args.repeats
        )
        # Same numbers both ways (deterministic methods).
        ref = planners.run_episodes(method, env, seed=SEED)["auc"]
        got = deepig.evaluate([method], episodes=b, robots=n, seed=SEED)
        assert np.allclose(next(iter(got)).auc, ref), "evaluate and the loop disagree"
        loop = times["Python loop (VecEnv, 2 threads)"]
        for way, s in times.items():
            rows.append((label, way, b / s, loop / s))
    if args.markdown:
        print(f"| method | how | episodes/s | vs Python loop |  (N={n}, {b} episodes)")
        print("|---|---|---:|---:|")
        for label, way, eps, ratio in rows:
            print(f"| {label} | {way} | {eps:,.1f} | {ratio:.2f}x |")
    else:
        for label, way, eps, ratio in rows:
            print(f"{label:8s} {way:34s} {eps:10,.1f} episodes/s  {ratio:5.2f}x the loop")


if __name__ == "__main__":
    main()
