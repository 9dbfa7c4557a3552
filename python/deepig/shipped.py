"""Trained agents shipped with the package (``deepig/agents/``).

Every agent is three files: ``NAME.ckpt`` (a policy checkpoint, read with the trainer's
format version and checksum verification), ``NAME.json`` (how it was trained: task,
robots, estimator, trainer options, agent-steps, wall time, machine) and
``NAME_curve.csv`` (its learning curve, the trainer's CSV). Names are
``TASK-nROBOTS`` with ``-gp`` for MB-DeepIG (GP estimator) and ``-shield`` for a network
trained through the collision shield (docs/semantics.md; it acts with it), e.g.
``boxes-n1``, ``boxes-n1-gp``, ``boxes-n4-shield``. ``tools/publish_pretrained.py``
copies a finished training run here (``tools/publish_continuation.py`` a run that
continued a shipped agent).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from deepig._checks import check_bool, check_int
from deepig.policy import Policy

#: Where the shipped agents live.
AGENTS_DIR = Path(__file__).resolve().parent / "agents"


def agent_name(task: str, robots: int = 1, estimator: str = "mean", shield: bool = False) -> str:
    """The shipped agent's name for a task, robot count and estimator (``shield``: the
    network trained through the collision shield)."""
    if not isinstance(task, str):
        raise TypeError(f"task must be a task name (str), got {type(task).__name__}")
    robots = check_int("robots", robots, 1, 2**31 - 1)
    if not isinstance(estimator, str) or estimator not in ("mean", "gp"):
        raise ValueError(f"estimator must be 'mean' or 'gp', got {estimator!r}")
    shield = check_bool("shield", shield)
    return (
        f"{task}-n{robots}" + ("-gp" if estimator == "gp" else "") + ("-shield" if shield else "")
    )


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


def pretrained(
    task: str = "boxes", robots: int = 1, estimator: str = "mean", shield: bool = False
) -> Policy:
    """The shipped agent for a task: ``deepig.pretrained("boxes", robots=1)``.

    ``estimator="gp"`` gives the MB-DeepIG agent. ``shield=True`` gives an agent that
    acts through the collision shield (docs/semantics.md): the network trained through it
    (``TASK-nN-shield``) where one ships, else the plain network with the shield on.
    ValueError (listing what ships) when there is none for that combination.
    """
    name = agent_name(task, robots, estimator, shield)
    if shield and name not in available():
        return load_named(agent_name(task, robots, estimator)).with_shield()
    return load_named(name)


def _check(name: str) -> None:
    if not isinstance(name, str):
        raise TypeError(f"name must be a shipped agent's name (str), got {type(name).__name__}")
    if not (AGENTS_DIR / f"{name}.ckpt").is_file():
        have = ", ".join(available()) or "none"
        raise ValueError(f"no shipped agent {name!r}; shipped agents: {have}")
