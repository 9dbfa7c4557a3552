"""PettingZoo ``ParallelEnv`` over one C++ DeepIG world (paper Sec. II, IV)."""

from __future__ import annotations

import math
import warnings
from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from deepig import _core
from deepig.config import make_config


def _action_value(agent: str, action: Any) -> int:
    """Checks one agent's action: an int (or whole float) in 0..3."""
    if isinstance(action, np.ndarray) and action.size == 1:
        action = action.reshape(()).item()
    if isinstance(action, (bool, np.bool_)):
        raise TypeError(f"action for {agent} must be an int in 0..3, got bool")
    if isinstance(action, (int, np.integer)):
        value = int(action)
    elif isinstance(action, (float, np.floating)):
        if math.isnan(action):
            raise ValueError(f"action for {agent} is NaN")
        if not float(action).is_integer():
            raise ValueError(f"action for {agent} is {action!r}, not a whole number")
        value = int(action)
    else:
        raise TypeError(f"action for {agent} must be an int in 0..3, got {type(action).__name__}")
    if not 0 <= value < _core.NUM_ACTIONS:
        raise ValueError(
            f"action for {agent} is {value}; valid actions are 0 up, 1 left, 2 down, 3 right"
        )
    return value


class DeepIGParallelEnv(ParallelEnv):
    """N robots mapping an unknown field; agents ``robot_0 .. robot_{N-1}``.

    Observations are (1, H, W) float32 images in [0, 1] (paper Fig. 3), actions are
    ``Discrete(4)`` (0 up, 1 left, 2 down, 3 right). Every robot is truncated together
    after ``nt`` steps; nothing terminates. Per-agent infos carry ``nrmse``,
    ``position`` (row, col), ``collided``, ``coverage`` and ``t``. ``state()`` is a
    (3, rows, cols) float32 array: the estimate, the measurement counts, and the number
    of robots on each cell.
    """

    metadata = {
        "render_modes": ["rgb_array", "human"],
        "name": "deepig_v0",
        "is_parallelizable": True,
        "render_fps": 8,
    }

    def __init__(self, render_mode: Optional[str] = None, **config: Any) -> None:
        """Creates the environment; ``config`` takes any :data:`deepig.CONFIG_FIELDS` name."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}"
            )
        self.render_mode = render_mode
        self._figure: Any = None
        self._config = make_config(**config)
        self._world = _core.World(self._config)
        c = self._config
        self.possible_agents = [f"robot_{i}" for i in range(c.num_robots)]
        self.agents: list[str] = []
        obs_space = spaces.Box(0.0, 1.0, (1, c.obs_height, c.obs_width), np.float32)
        act_space = spaces.Discrete(_core.NUM_ACTIONS)
        self.observation_spaces = {a: obs_space for a in self.possible_agents}
        self.action_spaces = {a: act_space for a in self.possible_agents}
        self.state_space = spaces.Box(-np.inf, np.inf, (3, c.rows, c.cols), np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        """The (1, H, W) float32 Box of ``agent``."""
        return self.observation_spaces[self._known_agent(agent)]

    def action_space(self, agent: str) -> spaces.Discrete:
        """``Discrete(4)``."""
        return self.action_spaces[self._known_agent(agent)]

    def _known_agent(self, agent: Any) -> str:
        if not isinstance(agent, str) or agent not in self.possible_agents:
            raise ValueError(
                f"agent must be one of {', '.join(self.possible_agents)}, got {agent!r}"
            )
        return agent

    @property
    def world(self) -> _core.World:
        """The underlying C++ world (read its state; step through this env)."""
        return self._world

    def _observe(self) -> dict[str, np.ndarray]:
        obs = self._world.observations()
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}

    def _infos(self) -> dict[str, dict[str, Any]]:
        w = self._world
        positions = w.positions
        collided = w.collided
        shared = {"nrmse": w.nrmse, "coverage": w.coverage, "t": w.t}
        return {
            a: {
                **shared,
                "position": (int(positions[i, 0]), int(positions[i, 1])),
                "collided": bool(collided[i]),
            }
            for i, a in enumerate(self.possible_agents)
        }

    def reset(
        self, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Starts an episode (reseeding the world's stream when ``seed`` is given)."""
        self._world.reset(seed)
        self.agents = self.possible_agents[:]
        return self._observe(), self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """Moves every robot at once; ``actions`` maps each live agent to 0..3."""
        if not self.agents:
            raise ValueError(
                "step() called with no live agents: the episode was truncated (or never "
                "started); call reset() first"
            )
        if not isinstance(actions, dict):
            raise TypeError(f"actions must be a dict agent -> action, got {type(actions).__name__}")
        unknown = set(actions) - set(self.possible_agents)
        if unknown:
            raise ValueError(f"actions for unknown agents: {sorted(map(str, unknown))}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions missing for agents: {missing}")
        values = np.array([_action_value(a, actions[a]) for a in self.possible_agents], np.int32)
        self._world.step(values)
        w = self._world
        rewards = {a: float(r) for a, r in zip(self.possible_agents, w.rewards)}
        done = w.truncated
        terminations = {a: False for a in self.possible_agents}
        truncations = {a: done for a in self.possible_agents}
        obs = self._observe()
        infos = self._infos()
        if done:
            for info in infos.values():
                info["episode_auc"] = w.auc
                info["episode_collisions"] = w.collisions
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def render(self) -> Optional[np.ndarray]:
        """Ground truth, estimate, robots with trails, and the NRMSE curve.

        ``rgb_array`` returns the picture as (height, width, 3) uint8; ``human`` shows it
        in a matplotlib window (or inline in a notebook) and returns None.
        """
        if self.render_mode is None:
            warnings.warn(
                "render() called without a render_mode; pass render_mode='rgb_array'", stacklevel=2
            )
            return None
        if not self._world.started:
            self._world.reset()
        frame = _core.render_rgb(self._world)
        if self.render_mode == "rgb_array":
            return frame
        import matplotlib.pyplot as plt

        if self._figure is None:
            fig, ax = plt.subplots(figsize=(frame.shape[1] / 100, frame.shape[0] / 100))
            ax.axis("off")
            self._figure = (fig, ax.imshow(frame))
        else:
            self._figure[1].set_data(frame)
        self._figure[0].canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def state(self) -> np.ndarray:
        """(3, rows, cols) float32: estimate, measurement counts, robots per cell."""
        w = self._world
        c = self._config
        occupancy = np.zeros((c.rows, c.cols), np.float32)
        if w.started:
            np.add.at(occupancy, (w.positions[:, 0], w.positions[:, 1]), 1.0)
        return np.stack([w.estimate.astype(np.float32), w.counts.astype(np.float32), occupancy])

    def close(self) -> None:
        """Closes the ``human`` window, if one is open."""
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure[0])
            self._figure = None


def parallel_env(render_mode: Optional[str] = None, **config: Any) -> DeepIGParallelEnv:
    """Creates a PettingZoo parallel DeepIG environment (see :class:`DeepIGParallelEnv`)."""
    return DeepIGParallelEnv(render_mode=render_mode, **config)
