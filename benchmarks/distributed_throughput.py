"""Throughput of distributed MR-A3C on a local Ray instance, per number of workers.

For each worker count W, one short run of ``deepig.distributed`` (boxes, 10x10, N robots,
42x42 observations, Table I hyperparameters, evaluation off) on a local Ray instance
with W + 1 CPUs; agent-steps/s is measured between two polls after a warm-up (actor
start-up excluded). The local C++ trainer with W threads and the same units per thread
runs beside it for reference, and so does one GradientWorker rollout in-process (the
compute of one update with no Ray in the way). Also prints the bytes per update: one
gradient pushed (float32 x number of parameters) and one parameter vector pulled.

    python benchmarks/distributed_throughput.py [--seconds 30] [--workers 1 2] [--markdown]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def _rate(samples: list[tuple[float, int]], warmup: float) -> float:
    later = [(e, s) for e, s in samples if e >= warmup]
    if len(later) < 2:
        raise RuntimeError("run too short to measure; raise --seconds")
    (t0, s0), (t1, s1) = later[0], later[-1]
    return (s1 - s0) / (t1 - t0)


def distributed(workers: int, seconds: float, warmup: float, **kw) -> tuple[float, dict]:
    """Agent-steps/s of deepig.distributed with `workers` Ray workers."""
    import ray
    from deepig.distributed import DistributedTrainer

    samples: list[tuple[float, int]] = []

    def progress(p: dict) -> bool:
        samples.append((p["elapsed_seconds"], p["env_steps"]))
        return True

    ray.init(num_cpus=workers + 1, include_dashboard=False, log_to_driver=False)
    try:
        t = DistributedTrainer(
            workers=workers,
            minutes=seconds / 60,
            eval_interval=1e9,
            eval_episodes=0,
            checkpoint_minutes=1e9,
            preset="paper",  # Table I, the measured protocol
            progress=progress,
            **kw,
        )
        t.train()
    finally:
        ray.shutdown()
    rollout = sum(r["rollout_seconds"] for r in t.worker_results)
    sync = sum(r["sync_seconds"] for r in t.worker_results)
    rollouts = sum(r["rollouts"] for r in t.worker_results)
    stats = dict(t.stats, sync_ms=1e3 * sync / max(rollouts, 1), sync_share=sync / (sync + rollout))
    return _rate(samples, warmup), stats


def local(threads: int, seconds: float, warmup: float, units: int, **kw) -> float:
    """Agent-steps/s of the local C++ trainer with `threads` threads."""
    import deepig

    samples: list[tuple[float, int]] = []

    def progress(p: dict) -> bool:
        samples.append((p["elapsed_seconds"], p["env_steps"]))
        return True

    deepig.Trainer(
        threads=threads,
        units=units,
        minutes=seconds / 60,
        eval_interval=1e9,
        eval_episodes=0,
        preset="paper",  # Table I, the measured protocol
        progress=progress,
        **kw,
    ).train()
    return _rate(samples, 1.0)


def rollout_only(seconds: float, robots: int, units: int) -> float:
    """Agent-steps/s of GradientWorker.rollout() alone, parameters set once."""
    import deepig
    from deepig import _core

    worker = _core.GradientWorker(deepig.make_config(num_robots=robots), units_per_thread=units)
    server = _core.ParameterServer()
    worker.set_params(server.params())
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        steps += worker.rollout()[1]
    return steps / (time.perf_counter() - start)


def main() -> None:
    """Runs the measurements and prints them (a Markdown table with --markdown)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--warmup", type=float, default=8.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--robots", type=int, default=1)
    ap.add_argument("--units", type=int, default=4)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args()
    sys.stdout.reconfigure(line_buffering=True)

    import deepig

    n = sum(int(np.prod(s)) for _, s in deepig.nn_param_specs())
    print(f"parameters: {n:,} float32 -> {4 * n:,} bytes per gradient push and per pull")
    kw = dict(task="boxes", robots=args.robots, units=args.units)
    solo = rollout_only(min(args.seconds, 10.0), args.robots, args.units)
    print(f"GradientWorker.rollout() alone, in-process: {solo:,.0f} agent-steps/s", flush=True)
    rows = []
    for w in args.workers:
        rate, stats = distributed(w, args.seconds, args.warmup, **kw)
        updates = stats["updates"] / max(stats["elapsed_seconds"], 1e-9)
        print(
            f"Ray, {w} worker(s): {rate:,.0f} agent-steps/s ({updates:,.1f} updates/s; "
            f"pull + push {stats['sync_ms']:.1f} ms per update, "
            f"{100 * stats['sync_share']:.0f}% of a worker's time)"
        )
        ref = local(w, args.seconds, args.warmup, **kw)
        print(f"local trainer, {w} thread(s): {ref:,.0f} agent-steps/s")
        rows.append((w, rate, ref))
    if args.markdown:
        base = rows[0][1]
        print("\n| workers | Ray agent-steps/s | vs 1 worker | local trainer, same threads |")
        print("|---:|---:|---:|---:|")
        for w, rate, ref in rows:
            print(f"| {w} | {rate:,.0f} | {rate / base:.2f}x | {ref:,.0f} |")


if __name__ == "__main__":
    main()
