"""Adapters that plug DeepIG into other RL libraries (see docs/ecosystem.md).

Every submodule imports its library only when the submodule itself is imported, so
``import deepig`` and ``import deepig.adapters`` never need them:

``deepig.adapters.sb3``
    :class:`~deepig.adapters.sb3.SB3VecEnv`, a Stable-Baselines3 ``VecEnv`` in which
    every robot of every environment of a C++ :class:`deepig.VecEnv` is one slot.
``deepig.adapters.rllib``
    RLlib: the PettingZoo env through ``ParallelPettingZooEnv`` and a PPO config with
    one policy shared by every robot.
``deepig.adapters.torchrl``
    TorchRL's ``PettingZooWrapper`` over :func:`deepig.parallel_env`.
``deepig.adapters.gym``
    The single-robot Gymnasium env behind ``gymnasium.make("deepig/DeepIG-v0")``
    (registered by ``import deepig``).
"""

from __future__ import annotations

import importlib
from typing import Any


def require(module: str, package: str, adapter: str) -> Any:
    """Imports ``module`` or raises an ImportError that says how to install ``package``."""
    try:
        return importlib.import_module(module)
    except ImportError as e:
        raise ImportError(
            f"{adapter} needs {package}; install it with `pip install {package}` "
            f"(or `make deps`, which pins the tested versions)"
        ) from e
