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


def average(paths: list[Path]) -> Policy:
    """A policy whose parameters are the mean of the checkpoints' (same network size)."""
    if not paths:
        raise ValueError("paths: give at least one checkpoint")
    policies = [Policy.load(p) for p in paths]
    shapes = {(p.in_height, p.in_width, p.params.size) for p in policies}
    if len(shapes) != 1:
        raise ValueError(f"paths: the checkpoints hold networks of different sizes: {shapes}")
    mean = np.mean(np.stack([p.params.astype(np.float64) for p in policies]), axis=0)
    last = policies[-1]
    metadata = dict(last.metadata)
    metadata["averaged_from"] = {
        "checkpoints": len(paths),
        "env_steps": [int(p.metadata.get("env_steps", -1)) for p in policies],
    }
    return Policy(mean.astype(np.float32), last.in_height, last.in_width, metadata)


def main() -> None:
    """Command line: checkpoints in training order (sorted by name), ``--last K``, ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoints", nargs="+", type=Path)
    ap.add_argument("--last", type=int, default=0, help="average only the last K (0: all)")
    ap.add_argument("--every", type=int, default=1, help="take every k-th checkpoint")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    paths = sorted(args.checkpoints)[:: args.every]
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
