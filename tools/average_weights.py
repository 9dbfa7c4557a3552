"""Averages the weights of several checkpoints of one run (stochastic weight averaging).

    python tools/average_weights.py runs/s10/n1-swa-lr3e5/snaps/*.ckpt --last 20 \
        --out runs/s10/n1-swa-lr3e5/averaged.ckpt

The checkpoints must come from one training run (or its continuations), late enough that
its weights wander around one solution: then the mean of the weights lies nearer that
solution's centre than any one of them (RESULTS.md, Learning study, section 19). Writes a
policy-only checkpoint with the last checkpoint's metadata, plus ``averaged_from`` (the
number of checkpoints and their agent-step counters).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from deepig import Policy


def _steps(policy: Policy) -> int:
    """A checkpoint's agent-step counter (-1 if it has none)."""
    return int(policy.metadata.get("env_steps", -1))


def checkpoint_steps(path: Path) -> int:
    """The agent-step counter of the checkpoint at ``path``."""
    return _steps(Policy.load(path))


def average(paths: list[Path]) -> Policy:
    """A policy whose parameters are the mean of the checkpoints' (same network size)."""
    if not paths:
        raise ValueError("paths: give at least one checkpoint")
    # In training order (the agent-step counter), whatever the files are called.
    policies = sorted((Policy.load(p) for p in paths), key=_steps)
    shapes = {(p.in_height, p.in_width, p.hidden, p.channels, p.params.size) for p in policies}
    if len(shapes) != 1:
        raise ValueError(f"paths: the checkpoints hold networks of different sizes: {shapes}")
    mean = np.mean(np.stack([p.params.astype(np.float64) for p in policies]), axis=0)
    last = policies[-1]
    metadata = dict(last.metadata)
    metadata["averaged_from"] = {
        "checkpoints": len(paths),
        "env_steps": [_steps(p) for p in policies],
    }
    return Policy(
        mean.astype(np.float32),
        last.in_height,
        last.in_width,
        metadata,
        hidden=last.hidden,
        channels=last.channels,
    )


def main() -> None:
    """Command line: checkpoints (any order), ``--last K`` (by agent-steps), ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+", type=Path)
    ap.add_argument("--last", type=int, default=0, help="average only the last K (0: all)")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    if args.last < 0:
        ap.error(f"--last must be >= 0 (0: all), got {args.last}")
    paths = sorted(args.checkpoints, key=checkpoint_steps)
    if args.last > 0:
        paths = paths[-args.last :]
    policy = average(paths)
    policy.save(args.out)
    steps = policy.metadata["averaged_from"]["env_steps"]
    print(
        f"averaged {len(paths)} checkpoints (agent-steps {steps[0]:,} to {steps[-1]:,})"
        f" -> {args.out}"
    )


if __name__ == "__main__":
    main()
