"""Training and acting throughput of the C++ MR-A3C against a PyTorch A3C reference.

Measured in one run, on the same task (boxes, 10x10, N = 1 robot, 42x42 observations,
Table I hyperparameters), with two cores for each:
  - C++ MR-A3C training agent-steps/s (environment included, 2 worker threads);
  - the PyTorch reference (benchmarks/torch_a3c_reference.py: batch-1 acting, 20-step
    rollouts, shared model and Adam, one process per core, OMP_NUM_THREADS=1);
  - forward-only acting: C++ Policy.act on a batch, and torch batch-1 forward.

Training is measured in --rounds interleaved rounds (C++ then torch, then torch then
C++, ...), each --seconds long; the table gives each side's median round and the
median of the per-round ratios, so a slow phase of the machine hits both sides alike.

    python benchmarks/trainer_throughput.py [--seconds 20] [--rounds 3] [--units 8] [--markdown]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def cpp_training(seconds: float, units: int, config: dict) -> float:
    """Agent-steps/s of the C++ trainer (2 threads), evaluation switched off."""
    import deepig

    rates = []

    def progress(p: dict) -> bool:
        rates.append((p["elapsed_seconds"], p["env_steps"]))
        return True

    t = deepig.Trainer(
        task="boxes",
        robots=1,
        threads=2,
        units=units,
        minutes=seconds / 60,
        eval_interval=1e9,
        eval_episodes=0,
        preset="paper",  # Table I, the measured protocol
        progress=progress,
        **config,
    )
    t.train()
    # Skip the first second (thread start-up, first syncs).
    (t0, s0) = next((e, s) for e, s in rates if e >= 1.0)
    t1, s1 = rates[-1]
    return (s1 - s0) / (t1 - t0)


def interleaved_rates(configs: dict, rounds: int, seconds: float, units: int) -> dict:
    """Agent-steps/s of :func:`cpp_training` for each named config, in ``rounds``
    interleaved rounds (A, B, ... then ..., B, A, ...), printed as they come."""
    names = list(configs)
    rates: dict = {n: [] for n in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else names[::-1]:
            rates[name].append(cpp_training(seconds, units, configs[name]))
            print(f"round {r + 1}: {name}: {rates[name][-1]:,.0f} agent-steps/s", flush=True)
    return rates


def cpp_acting(seconds: float, batch: int) -> float:
    """Forward-only agent-steps/s of Policy.act on a batch (one thread)."""
    import deepig

    policy = deepig.Policy(deepig.nn_init(0))
    obs = np.random.default_rng(0).random((batch, 1, 42, 42), dtype=np.float32)
    state = policy.initial_state(batch)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, state = policy.act(obs, state)
        n += batch
    return n / (time.perf_counter() - start)


def torch_acting(seconds: float) -> float:
    """Forward-only agent-steps/s of the torch module at batch 1 (one thread)."""
    import torch
    from deepig.torch_compat import actor_critic_module

    torch.set_num_threads(1)
    model = actor_critic_module()
    obs = torch.rand(1, 1, 42, 42)
    hx = cx = torch.zeros(1, 256)
    n, start = 0, time.perf_counter()
    with torch.no_grad():
        while time.perf_counter() - start < seconds:
            _, _, (hx, cx) = model(obs, (hx, cx))
            n += 1
    return n / (time.perf_counter() - start)


def main() -> None:
    """Runs every measurement and prints the table and ratios."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--units", type=int, default=8, help="basic units per C++ worker thread")
    p.add_argument("--rounds", type=int, default=3, help="interleaved training rounds")
    p.add_argument("--markdown", action="store_true")
    args = p.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch_a3c_reference

    config = dict(rows=10, cols=10)
    rows = []
    cpp_rounds: list[float] = []
    ref_rounds: list[float] = []
    for r in range(args.rounds):
        order = ("cpp", "ref") if r % 2 == 0 else ("ref", "cpp")
        for side in order:
            if side == "cpp":
                cpp_rounds.append(cpp_training(args.seconds, args.units, config))
            else:
                ref_rounds.append(
                    torch_a3c_reference.run(processes=2, seconds=args.seconds, warmup=3.0, **config)
                )
        print(
            f"round {r + 1}/{args.rounds}: C++ {cpp_rounds[-1]:,.0f}, torch {ref_rounds[-1]:,.0f}"
            f" agent-steps/s ({cpp_rounds[-1] / ref_rounds[-1]:.1f}x)",
            file=sys.stderr,
            flush=True,
        )
    cpp = float(np.median(cpp_rounds))
    ref = float(np.median(ref_rounds))
    ratio = float(np.median(np.array(cpp_rounds) / np.array(ref_rounds)))
    rows.append((f"C++ MR-A3C training, 2 threads x {args.units} units", cpp))
    rows.append(("PyTorch A3C reference training, 2 processes", ref))
    act_cpp = cpp_acting(min(args.seconds, 5.0), batch=32)
    rows.append(("C++ Policy.act forward only, batch 32, 1 thread", act_cpp))
    act_torch = torch_acting(min(args.seconds, 5.0))
    rows.append(("torch forward only, batch 1, 1 thread", act_torch))
    ratios = [
        ("C++ training / PyTorch reference training (median of rounds)", ratio),
        ("C++ acting / torch acting", act_cpp / act_torch),
    ]
    targets = [
        ("C++ training >= 10,000 agent-steps/s", f"{cpp:,.0f}", cpp >= 10_000),
        ("C++ training >= 20x the PyTorch reference", f"{ratio:.1f}x", ratio >= 20),
    ]
    rounds_line = ", ".join(
        f"{c:,.0f} / {t:,.0f} ({c / t:.1f}x)" for c, t in zip(cpp_rounds, ref_rounds)
    )
    if args.markdown:
        print(f"Rounds (C++ / torch agent-steps/s): {rounds_line}\n")
        print("| measurement (median round) | agent-steps/s |\n|---|---:|")
        for name, v in rows:
            print(f"| {name} | {v:,.0f} |")
        print("\n| ratio | value |\n|---|---:|")
        for name, v in ratios:
            print(f"| {name} | {v:.1f}x |")
        print("\n| target | measured | result |\n|---|---:|---|")
        for name, v, ok in targets:
            print(f"| {name} | {v} | {'PASS' if ok else 'MISS'} |")
    else:
        print(f"rounds (C++ / torch): {rounds_line}")
        for name, v in rows:
            print(f"{name:50s} {v:12,.0f} agent-steps/s")
        for name, v in ratios:
            print(f"{name:50s} {v:12.1f}x")
        for name, v, ok in targets:
            print(f"{name:50s} {v:>12s} {'PASS' if ok else 'MISS'}")


if __name__ == "__main__":
    main()
