"""Ships a run that continued a shipped agent from its policy-only checkpoint.

    python tools/publish_continuation.py boxes-n1 runs/s8/n1-g98-lr3e5 [runs/s8/more ...] \
        --what "continued with gamma 0.98, lr 3e-5 (fresh Adam moments)" \
        --command "deepig train --task boxes --robots 1 --resume ... --out runs/s8/..." \
        [--to NEW] [--base RUN]

A shipped checkpoint holds no optimiser state and the trainer's counters restart at 0
when a run resumes from it, so the run's agent-steps, updates and wall time come on top
of the shipped agent's: this sums them, appends the stage to ``stages`` and the command,
and appends the run's learning curve (without its first row, the start's evaluation) to
the shipped curve with the counters shifted. Further runs, each resumed from the
previous one's full checkpoint (counters go on), are one stage: the last one's network
is shipped and their curves are appended in turn. With ``--base RUN`` the runs resumed
the full checkpoint of RUN, the run NAME's network was shipped from: RUN's counters,
already in NAME's, are subtracted. Writes python/deepig/agents/NAME.ckpt,
NAME.json and NAME_curve.csv, or with ``--to NEW`` NEW.* (NAME stays as it is);
docs/training.md, "Shipped agents".
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path
from typing import Optional

import deepig
from deepig.shipped import AGENTS_DIR

#: Curve columns that count from the first run's start.
_SHIFTED = ("wall_seconds", "env_steps", "updates")


def _counters(run: Path) -> tuple[int, int, float]:
    """(agent-steps, updates, wall seconds) of a run's checkpoint."""
    meta = deepig.Policy.load(run / "checkpoint.ckpt").metadata
    return int(meta["env_steps"]), int(meta["updates"]), float(meta["wall_seconds"])


def publish(
    name: str,
    runs: list[Path],
    what: str,
    command: str,
    session: str,
    to: str = "",
    base: Optional[Path] = None,
) -> Path:
    """Publishes the last of ``runs``, which continued the shipped ``name``, as the new
    ``to`` (default: ``name`` itself); returns the checkpoint written. ``base``: the
    run whose network ``name`` ships, when ``runs`` continued that run's full
    checkpoint instead of ``name``'s policy-only one (their counters then include
    ``base``'s, which ``name`` already counts, so they are subtracted)."""
    old = json.loads((AGENTS_DIR / f"{name}.json").read_text())
    source = name
    name = to or name
    run = runs[-1]
    policy = deepig.Policy.load(run / "checkpoint.ckpt")
    meta = json.loads((run / "config.json").read_text())
    steps, updates, wall = _counters(run)
    base_steps, base_updates, base_wall = _counters(base) if base is not None else (0, 0, 0.0)
    steps, updates, wall = steps - base_steps, updates - base_updates, wall - base_wall
    stages = list(old.get("stages") or [])
    if not stages:
        stages.append(
            {
                "what": "as shipped before",
                "agent_steps": old["env_steps"],
                "wall_seconds": old["wall_seconds"],
            }
        )
    stages.append({"what": what, "agent_steps": steps, "wall_seconds": wall})
    record = {
        **old,
        "env": meta["env"],
        "trainer": meta["trainer"],
        "env_steps": int(old["env_steps"]) + steps,
        "updates": int(old["updates"]) + updates,
        "wall_seconds": float(old["wall_seconds"]) + wall,
        "command": f"{old['command']}; then ({session}) {command}",
        "stages": stages,
    }
    record["name"] = name
    if name != source:
        record["continues"] = source
    with open(AGENTS_DIR / f"{source}_curve.csv", newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    # Each run's first row evaluates its start: the previous curve's last network.
    appended: list[list[str]] = []
    for r in runs:
        with open(r / "learning_curve.csv", newline="") as f:
            part = list(csv.reader(f))
        if part[0][: len(header)] != header:
            raise ValueError(f"{r}: its learning curve's columns differ from the shipped one's")
        if len(part[0]) > len(header):
            # Columns the shipped curve predates (unsafe_mass, teacher_prob, lr): its earlier
            # rows get 0, as the C++ curve writes a statistic it did not collect.
            extra = len(part[0]) - len(header)
            header = part[0]
            rows = [header] + [row + ["0"] * extra for row in rows[1:]]
            appended = [row + ["0"] * extra for row in appended]
        if len(part[0]) < len(header):
            raise ValueError(f"{r}: its learning curve lacks columns of the shipped one")
        appended += part[2:]
    offsets = {
        "wall_seconds": float(old["wall_seconds"]) - base_wall,
        "env_steps": float(old["env_steps"]) - base_steps,
        "updates": float(old["updates"]) - base_updates,
    }
    for row in appended:
        out = list(row)
        for c in _SHIFTED:
            k = header.index(c)
            value = float(row[k]) + offsets[c]
            out[k] = f"{value:.3f}" if c == "wall_seconds" else str(int(round(value)))
        rows.append(out)
    policy.metadata = {**meta, **record}
    path = policy.save(AGENTS_DIR / f"{name}.ckpt")
    (AGENTS_DIR / f"{name}.json").write_text(json.dumps(record, indent=2) + "\n")
    with open(AGENTS_DIR / f"{name}_curve.csv", "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    return path


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("name")
    p.add_argument("runs", type=Path, nargs="+")
    p.add_argument("--what", required=True, help="the stage, for NAME.json's stages")
    p.add_argument("--command", required=True, help="how the run was made (recorded)")
    p.add_argument("--session", default="eighth session")
    p.add_argument("--to", default="", help="ship under this name (default: NAME)")
    p.add_argument(
        "--base",
        type=Path,
        default=None,
        help="the run NAME's network came from, when RUN resumed that run's full checkpoint",
    )
    args = p.parse_args()
    out = publish(args.name, args.runs, args.what, args.command, args.session, args.to, args.base)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB)")


if __name__ == "__main__":
    main()
