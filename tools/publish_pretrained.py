"""Copies a finished training run (runs/pretrained/NAME) into the package's agents.

    python tools/publish_pretrained.py boxes-n1 [--runs runs/pretrained]

Writes python/deepig/agents/NAME.ckpt (policy only: the optimiser state stays behind),
NAME.json (training config, budget, machine) and NAME_curve.csv.
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
from pathlib import Path

import deepig
from deepig.shipped import AGENTS_DIR

# The benchmarks' CPU name (model, family, vector extension: BENCHMARKS.md).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from cpu import cpu_name  # noqa: E402


def publish(name: str, runs: Path, command: str = "") -> Path:
    """Publishes one run; returns the checkpoint written. ``command`` records how the
    run was made (default: ``bash tools/train_pretrained.sh NAME``)."""
    run = runs / name
    policy = deepig.Policy.load(run / "checkpoint.ckpt")
    meta = json.loads((run / "config.json").read_text())
    trained_on = f"{cpu_name()}, {meta['trainer']['threads']} threads ({platform.machine()})"
    record = {
        "name": name,
        "task": meta["task"],
        "robots": meta["robots"],
        "estimator": meta["env"]["estimator"],
        "env": meta["env"],
        "trainer": meta["trainer"],
        "env_steps": int(policy.metadata["env_steps"]),
        "updates": int(policy.metadata["updates"]),
        "wall_seconds": float(policy.metadata["wall_seconds"]),
        "trained_on": trained_on,
        "command": command or f"bash tools/train_pretrained.sh {name}",
    }
    warm = run / "warm_start.txt"
    if warm.is_file():
        # The source is a run beside this one (a full checkpoint: the trainer's counters
        # go on, so its steps are part of this run's) or, failing that, a shipped agent
        # (policy only: the counters start at 0, and its steps come on top of this run's).
        source = warm.read_text().strip()
        ckpt = runs / source / "checkpoint.ckpt"
        if ckpt.is_file() and source != name:  # (a run never starts from itself)
            base = deepig.Policy.load(ckpt).metadata
            record["warm_start"] = {
                "from": source,
                "env_steps": int(base["env_steps"]),
                "wall_seconds": float(base["wall_seconds"]),
                "included": True,
            }
        else:
            shipped = json.loads((AGENTS_DIR / f"{source}.json").read_text())
            record["warm_start"] = {
                "from": source,
                "env_steps": int(shipped["env_steps"]),
                "wall_seconds": float(shipped["wall_seconds"]),
                "included": False,
            }
    policy.metadata = {**meta, **record}
    AGENTS_DIR.mkdir(parents=True, exist_ok=True)
    out = policy.save(AGENTS_DIR / f"{name}.ckpt")
    (AGENTS_DIR / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    shutil.copyfile(run / "learning_curve.csv", AGENTS_DIR / f"{name}_curve.csv")
    return out


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("names", nargs="+")
    p.add_argument("--runs", type=Path, default=Path("runs/pretrained"))
    p.add_argument("--command", default="", help="how the run was made (recorded)")
    args = p.parse_args()
    for name in args.names:
        out = publish(name, args.runs, args.command)
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
