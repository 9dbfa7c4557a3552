"""Trained agents shipped with the package (``deepig/agents/``).

Every agent is three files: ``NAME.ckpt`` (a policy checkpoint, read with the trainer's
format version and checksum verification), ``NAME.json`` (how it was trained: task,
robots, estimator, trainer options, agent-steps, wall time, machine) and
``NAME_curve.csv`` (its learning curve, the trainer's CSV). Names are
``TASK-nROBOTS`` with ``-gp`` for MB-DeepIG (GP estimator), e.g. ``boxes-n1``,
``boxes-n1-gp``. ``tools/publish_pretrained.py`` copies a finished training run here.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from deepig._checks import check_int
from deepig.policy import Policy

#: Where the shipped agents live.
AGENTS_DIR = Path(__file__).resolve().parent / "agents"


def agent_name(task: str, robots: int = 1, estimator: str = "mean") -> str:
    """The shipped agent's name for a task, robot count and estimator."""
    if not isinstance(task, str):
        raise TypeError(f"task must be a task name (str), got {type(task).__name__}")
    robots = check_int("robots", robots, 1, 2**31 - 1)
    if not isinstance(estimator, str) or estimator not in ("mean", "gp"):
        raise ValueError(f"estimator must be 'mean' or 'gp', got {estimator!r}")
    return f"{task}-n{robots}" + ("-gp" if estimator == "gp" else "")


def available() -> list[str]:
    """Names of the shipped agents."""
    return sorted(p.stem for p in AGENTS_DIR.glob("*.ckpt"))


def info(name: str) -> dict[str, Any]:
    """How the agent ``name`` was trained (its ``NAME.json``)."""
    _check(name)
    return json.loads((AGENTS_DIR / f"{name}.json").read_text())


def curve_path(name: str) -> Path:
    """The learning-curve CSV of the agent ``name``."""
    _check(name)
    return AGENTS_DIR / f"{name}_curve.csv"


def load_named(name: str) -> Policy:
    """Loads the shipped agent ``name`` (checksum-verified)."""
    _check(name)
    policy = Policy.load(AGENTS_DIR / f"{name}.ckpt")
    policy.metadata.setdefault("name", name)
    return policy


def pretrained(task: str = "boxes", robots: int = 1, estimator: str = "mean") -> Policy:
    """The shipped agent for a task: ``deepig.pretrained("boxes", robots=1)``.

    ``estimator="gp"`` gives the MB-DeepIG agent. ValueError (listing what ships) when
    there is none for that combination.
    """
    return load_named(agent_name(task, robots, estimator))


def _check(name: str) -> None:
    if not isinstance(name, str):
        raise TypeError(f"name must be a shipped agent's name (str), got {type(name).__name__}")
    if not (AGENTS_DIR / f"{name}.ckpt").is_file():
        have = ", ".join(available()) or "none"
        raise ValueError(f"no shipped agent {name!r}; shipped agents: {have}")
