"""The batched environment: B environments x N robots stepped in parallel in C++."""

from __future__ import annotations

import os
from typing import Any, Optional, Sequence, Union

import numpy as np
from gymnasium import spaces

from deepig import _core
from deepig._checks import INT32_MAX, check_bool, check_int, check_optional_int
from deepig.config import make_config

SeedLike = Union[None, int, Sequence[int]]


class VecEnv:
    """B independent DeepIG environments with N robots each, stepped in C++.

    Every array returned by :meth:`reset` and :meth:`step` is a read-only numpy view of
    a C++ batch buffer: no copies are made, and the next ``step`` overwrites them (copy
    what you keep). The GIL is released while C++ steps, on ``num_threads`` threads.

    Environment ``i`` reset with ``seed`` replays exactly what
    ``deepig.parallel_env(...).reset(seed=seed + i)`` does; results never depend on
    ``num_threads``.

    With ``autoreset`` (default), a step that ends an episode (truncation after ``nt``
    steps) reports that episode's rewards, NRMSE, ``truncated`` and ``episode_auc``, puts
    its last observations in ``info["final_observations"]``, and already returns the
    first observations of the next episode.
    """

    def __init__(
        self,
        num_envs: int = 1,
        num_threads: Optional[int] = None,
        autoreset: bool = True,
        **config: Any,
    ) -> None:
        """Creates the batch; ``config`` takes any :data:`deepig.CONFIG_FIELDS` name."""
        num_envs = check_int("num_envs", num_envs, 1, INT32_MAX)
        num_threads = check_optional_int("num_threads", num_threads, 1, INT32_MAX)
        autoreset = check_bool("autoreset", autoreset)
        if num_threads is None:
            num_threads = max(1, min(os.cpu_count() or 1, int(num_envs)))
        self._config = make_config(**config)
        self._env = _core.VecEnv(self._config, int(num_envs), int(num_threads), bool(autoreset))
        c = self._config
        self.single_observation_space = spaces.Box(
            0.0, 1.0, (1, c.obs_height, c.obs_width), np.float32
        )
        self.single_action_space = spaces.Discrete(_core.NUM_ACTIONS)
        e = self._env
        self._terminated = np.zeros((e.num_envs, e.num_robots), dtype=bool)
        self._terminated.flags.writeable = False
        self._info = {
            "nrmse": e.nrmse,
            "collided": e.collided,
            "positions": e.positions,
            "measurements": e.measurements,
            "steps": e.steps,
            "coverage": e.coverage,
            "episode_auc": e.episode_auc,
            "episode_collisions": e.episode_collisions,
            "final_observations": e.final_observations,
        }

    @property
    def num_envs(self) -> int:
        """B, the number of environments."""
        return self._env.num_envs

    @property
    def num_robots(self) -> int:
        """N, robots per environment."""
        return self._env.num_robots

    @property
    def num_threads(self) -> int:
        """Threads that step the batch."""
        return self._env.num_threads

    @property
    def config(self) -> _core.Config:
        """A copy of the validated configuration."""
        return self._env.config

    @property
    def observations(self) -> np.ndarray:
        """(B, N, 1, H, W) float32 view of the observation buffer."""
        return self._env.observations

    @property
    def core(self) -> _core.VecEnv:
        """The underlying C++ object (all batch buffers as zero-copy properties)."""
        return self._env

    def field(self, index: int) -> np.ndarray:
        """A copy of environment ``index``'s ground-truth field (rows, cols)."""
        return self._env.field(check_int("index", index, 0, self.num_envs - 1))

    def reset(self, seed: SeedLike = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Resets every environment: ``seed`` int (env i gets seed + i), one per env, or None."""
        self._env.reset(seed)
        return self._env.observations, self._info

    def step(
        self, actions: Any, out: Optional[np.ndarray] = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Steps every environment with ``actions`` of shape (B, N) (values 0..3).

        Returns ``(observations, rewards, terminated, truncated, info)``: observations
        (B, N, 1, H, W) float32 (or ``out`` when given: a writeable C-contiguous float32
        array of that shape that C++ writes into), rewards (B, N) float32, terminated
        (B, N) bool (always False: the task has no terminal state), truncated (B,) bool,
        and info with nrmse (B,), collided (B, N), positions (B, N, 2), measurements
        (B, N), steps (B,), coverage (B,), episode_auc (B,), episode_collisions (B,) and
        final_observations (B, N, 1, H, W).
        """
        self._env.step(actions, out)
        obs = self._env.observations if out is None else out
        return obs, self._env.rewards, self._terminated, self._env.truncated, self._info
