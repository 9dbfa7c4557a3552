"""A single-robot Gymnasium view: ``gymnasium.make("deepig/DeepIG-v0", **config)``.

``import deepig`` registers the id (lazily: the class below is imported by
``gymnasium.make``). The env is one robot's DeepIG episode: observations (1, H, W)
float32 in [0, 1], actions ``Discrete(4)``, ``truncated`` after ``nt`` steps (never
``terminated``); the info has ``nrmse``, ``position``, ``collided``, ``coverage``, ``t``
and, at the end, ``episode_auc`` and ``episode_collisions``.

More than one robot (``num_robots > 1``) is a ``ValueError``: a Gymnasium env has one
agent, and silently letting the other robots stand still or act at random would change
the task. For several robots use :func:`deepig.parallel_env` (PettingZoo),
:class:`deepig.VecEnv`, or :class:`deepig.adapters.sb3.SB3VecEnv` (one SB3 slot per robot).
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium
import numpy as np

from deepig._checks import check_seed
from deepig.envs.parallel import DeepIGParallelEnv

#: The registered Gymnasium id.
ENV_ID = "deepig/DeepIG-v0"


class DeepIGEnv(gymnasium.Env):
    """One robot mapping an unknown field (a Gymnasium ``Env``); see the module doc."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 8}

    def __init__(self, render_mode: Optional[str] = None, **config: Any) -> None:
        """``config`` takes any :data:`deepig.CONFIG_FIELDS` name; ``num_robots`` must be 1."""
        robots = config.get("num_robots", 1)
        if robots != 1:
            raise ValueError(
                f"num_robots must be 1 for the single-agent env {ENV_ID!r}, got {robots!r}; "
                "for several robots use deepig.parallel_env (PettingZoo), deepig.VecEnv or "
                "deepig.adapters.sb3.SB3VecEnv (one slot per robot)"
            )
        self._env = DeepIGParallelEnv(render_mode=render_mode, **config)
        self._agent = self._env.possible_agents[0]
        self.render_mode = render_mode
        self.observation_space = self._env.observation_space(self._agent)
        self.action_space = self._env.action_space(self._agent)

    @property
    def parallel_env(self) -> DeepIGParallelEnv:
        """The one-robot PettingZoo env underneath (its ``world`` has the C++ state)."""
        return self._env

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; ``seed`` replays ``deepig.parallel_env().reset(seed=seed)``."""
        if seed is not None:
            check_seed("seed", seed)  # before gymnasium's own check, whose error says less
        super().reset(seed=seed)
        obs, infos = self._env.reset(seed=seed, options=options)
        return obs[self._agent], infos[self._agent]

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Moves the robot (0 up, 1 left, 2 down, 3 right)."""
        obs, rewards, terms, truncs, infos = self._env.step({self._agent: action})
        a = self._agent
        return obs[a], rewards[a], terms[a], truncs[a], infos[a]

    def render(self) -> Optional[np.ndarray]:
        """As :meth:`deepig.DeepIGParallelEnv.render`."""
        return self._env.render()

    def close(self) -> None:
        """Closes the ``human`` window, if one is open."""
        self._env.close()


def register_envs() -> None:
    """Registers :data:`ENV_ID` with Gymnasium (idempotent, imports nothing heavy)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(
            id=ENV_ID,
            entry_point="deepig.adapters.gym:DeepIGEnv",
            disable_env_checker=False,
        )
