"""GP and gp_mi throughput: the C++ core against a straightforward NumPy/scikit-learn
reference (``benchmarks/gp_reference.py``), in one run.

Printed, for 10x10 and 32x32 grids (one robot, nt = 140, hyperparameters fitted on 16
fresh fields of the task):

1. the cost of one GP update (a measurement added and the posterior mean and variance
   of every cell refreshed), averaged over an episode's 141 measurements on a random
   walk (C++: the best of 20 such episodes; reference: one): ``deepig.gp.GP.add`` (one
   rank-one Cholesky extension, called from Python) vs the reference's refit of
   ``GaussianProcessRegressor`` + predict at every cell;
2. the cost of one ``gp_mi`` decision on the states of one episode (median over the
   states; the C++ planner's ``act`` from Python, which also folds in the last step's
   measurements, vs the reference's fit on all measurements + Krause's criterion for
   every neighbour; 32x32: every 10th state for both). The reference checks that the
   C++ planner chose one of its best moves at every state;
3. ``gp_mi`` episodes per second over 1,000 episodes (10x10, ``Planner.evaluate``, on 1
   thread and on every core), vs the reference planner driving a ``deepig.World``.

Target: the C++ side at least 20x the reference everywhere.

Usage::

    python benchmarks/gp_throughput.py           # full run
    python benchmarks/gp_throughput.py --quick   # smoke run (fewer repetitions)
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import deepig
import numpy as np
from deepig import gp, planners

sys.path.insert(0, str(Path(__file__).resolve().parent))
from gp_reference import ReferenceGP, ReferenceMiPlanner  # noqa: E402

TARGET = 20.0


def _config(side: int) -> deepig.Config:
    return deepig.make_config(rows=side, cols=side, obs_height=42, obs_width=42)


def _random_walk(side: int, steps: int, seed: int) -> list[int]:
    rng = np.random.default_rng(seed)
    r, c = rng.integers(0, side, size=2)
    cells = [int(r * side + c)]
    for _ in range(steps):
        dr, dc = [(-1, 0), (0, -1), (1, 0), (0, 1)][rng.integers(4)]
        r, c = min(max(r + dr, 0), side - 1), min(max(c + dc, 0), side - 1)
        cells.append(int(r * side + c))
    return cells


def bench_update(side: int, hyper: gp.Hyperparameters, reps: int) -> tuple[float, float]:
    """Seconds per GP update: C++ (mean of `reps` episodes) and the reference (one)."""
    cells = _random_walk(side, 140, seed=side)
    values = np.random.default_rng(0).normal(size=len(cells))
    model = gp.GP(side, side, *hyper, capacity=len(cells))
    best = np.inf
    for _ in range(reps):
        model.reset()
        t0 = time.perf_counter()
        for cell, z in zip(cells, values):
            model.add(cell, z)
        best = min(best, time.perf_counter() - t0)
    ref = ReferenceGP(side, side, *hyper)
    t0 = time.perf_counter()
    for cell, z in zip(cells, values):
        ref.add(cell, z)
    ref_time = time.perf_counter() - t0
    np.testing.assert_allclose(model.mean.ravel(), ref.mean, atol=1e-6)
    np.testing.assert_allclose(model.variance.ravel(), ref.variance, atol=1e-6)
    return best / len(cells), ref_time / len(cells)


def bench_decision(
    side: int, hyper: gp.Hyperparameters, ref_every: int
) -> tuple[float, float, int, int]:
    """Seconds per gp_mi decision (C++ and reference on the same states), agreements."""
    config = _config(side)
    core = planners.make("gp_mi", **hyper._asdict()).core(config)
    world = deepig.World(config)
    world.reset(2024)
    cpp_times, states = [], []
    for _ in range(config.nt):
        t0 = time.perf_counter()
        actions = core.act(world)
        cpp_times.append(time.perf_counter() - t0)
        states.append((world.positions.copy(), world.position_history.copy(), int(actions[0])))
        world.step(actions)
    reference = ReferenceMiPlanner(side, side, hyper)
    ref_times, cpp_same, agree = [], [], 0
    picked = range(0, config.nt, ref_every)
    for t in picked:
        positions, history, action = states[t]
        t0 = time.perf_counter()
        best = reference.decide(positions, history)
        ref_times.append(time.perf_counter() - t0)
        cpp_same.append(cpp_times[t])
        agree += action in best[0]
    # Medians: robust to a shared machine's hiccups (the first call also builds state).
    return float(np.median(cpp_same)), float(np.median(ref_times)), agree, len(picked)


def reference_episode(config: deepig.Config, hyper: gp.Hyperparameters, seed: int) -> float:
    """One gp_mi episode decided by the reference; returns its AUC."""
    world = deepig.World(config)
    world.reset(seed)
    planner = ReferenceMiPlanner(config.rows, config.cols, hyper)
    for _ in range(config.nt):
        best = planner.decide(world.positions, world.position_history)
        world.step([min(b) if b else 0 for b in best])
    return world.auc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="smoke run")
    args = parser.parse_args()
    reps = 3 if args.quick else 20
    ref_episodes = 1 if args.quick else 3
    threads = os.cpu_count() or 1
    print(
        f"# GP / gp_mi throughput ({platform.processor() or platform.machine()}, "
        f"{threads} cores, Python {platform.python_version()}, numpy {np.__version__})"
    )
    rows = []
    hypers = {}
    for side in (10, 32):
        t0 = time.perf_counter()
        hypers[side] = deepig.config.fit_task(16, rows=side, cols=side)
        print(
            f"{side}x{side}: hyperparameters fitted on 16 boxes fields in "
            f"{time.perf_counter() - t0:.2f} s: lengthscale={hypers[side].lengthscale:.3f} "
            f"sigma_f={hypers[side].sigma_f:.3f} sigma_n={hypers[side].sigma_n:.3f}"
        )
    for side in (10, 32):
        cpp, ref = bench_update(side, hypers[side], reps)
        rows.append((f"GP update {side}x{side} (us)", cpp * 1e6, ref * 1e6, ref / cpp))
    for side, every in ((10, 1 if not args.quick else 10), (32, 10 if not args.quick else 35)):
        cpp, ref, agree, n = bench_decision(side, hypers[side], every)
        rows.append((f"gp_mi decision {side}x{side} (us)", cpp * 1e6, ref * 1e6, ref / cpp))
        print(
            f"gp_mi {side}x{side}: the C++ move is one of the reference's best moves at "
            f"{agree}/{n} states"
        )
    config = _config(10)
    planner = planners.make("gp_mi", **hypers[10]._asdict())
    planner.evaluate(range(8), num_threads=1)  # warm-up (builds the planner)
    eps = {}
    for nthreads in sorted({1, threads}):
        t0 = time.perf_counter()
        out = planner.evaluate(range(1000), num_threads=nthreads)
        eps[nthreads] = 1000 / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    ref_auc = [reference_episode(config, hypers[10], s) for s in range(ref_episodes)]
    ref_eps = ref_episodes / (time.perf_counter() - t0)
    for nthreads, value in eps.items():
        rows.append(
            (f"gp_mi episodes/s 10x10, {nthreads} thread(s)", value, ref_eps, value / ref_eps)
        )
    print(
        f"gp_mi AUC over 1000 episodes: {out['auc'].mean():.2f} +- {out['auc'].std():.2f} "
        f"(reference, {ref_episodes} episode(s): {np.mean(ref_auc):.2f}; C++ on those: "
        f"{out['auc'][:ref_episodes].mean():.2f}); collisions {int(out['collisions'].sum())}"
    )
    print()
    print(f"| {'quantity':<36} | {'C++':>12} | {'reference':>12} | {'speed-up':>9} |")
    print(f"|{'-' * 38}|{'-' * 14}|{'-' * 14}|{'-' * 11}|")
    for name, cpp, ref, ratio in rows:
        print(f"| {name:<36} | {cpp:>12.2f} | {ref:>12.2f} | {ratio:>8.0f}x |")
    worst = min(r[3] for r in rows)
    print(
        f"\nsmallest speed-up {worst:.0f}x (target >= {TARGET:.0f}x): "
        f"{'met' if worst >= TARGET else 'NOT met'}"
    )


if __name__ == "__main__":
    main()
