"""TorchRL: ``PettingZooWrapper`` over :func:`deepig.parallel_env`.

The robots ``robot_0 .. robot_{N-1}`` form one TorchRL group, ``"robot"``, so a
tensordict holds ``("robot", "observation")`` of shape (N, 1, H, W) float32 (channel-first,
as TorchRL's conv modules expect), ``("robot", "action")`` (N,) int64 (categorical),
``("robot", "reward")`` (N, 1) and the done flags; ``env.rollout(T)`` stacks T of them.

Example::

    from deepig.adapters.torchrl import make_env

    env = make_env(num_robots=3, seed=0)
    batch = env.rollout(140)  # random actions; batch["next", "robot", "reward"]: (140, 3, 1)

Importing this module imports TorchRL (``import deepig`` does not).
"""

from __future__ import annotations

import math
from typing import Any, Optional

from pettingzoo.utils.wrappers import BaseParallelWrapper

from deepig._checks import check_bool, check_seed
from deepig.adapters import require
from deepig.envs.parallel import DeepIGParallelEnv, parallel_env

_pettingzoo = require("torchrl.envs.libs.pettingzoo", "torchrl", "deepig.adapters.torchrl")

#: The TorchRL group holding every robot.
GROUP = "robot"


class FixedInfoParallelEnv(BaseParallelWrapper):
    """DeepIG's PettingZoo env whose per-agent infos have the same keys on every step.

    TorchRL builds its info spec from the infos of the first reset and rejects keys that
    appear later; DeepIG adds ``episode_auc`` and ``episode_collisions`` only on the last
    step. Here they are always present: NaN and -1 until the episode ends, then the
    episode's values (so ``("next", "robot", "info", "episode_auc")`` is the AUC on
    done steps).
    """

    def __init__(self, env: DeepIGParallelEnv) -> None:
        """Wraps ``env`` (a :class:`deepig.DeepIGParallelEnv`)."""
        if not isinstance(env, DeepIGParallelEnv):
            raise TypeError(f"env must be a deepig.DeepIGParallelEnv, got {type(env).__name__}")
        super().__init__(env)

    @staticmethod
    def _fill(infos: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        for info in infos.values():
            info.setdefault("episode_auc", math.nan)
            info.setdefault("episode_collisions", -1)
        return infos

    def reset(
        self, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[dict, dict]:
        """As the wrapped env's ``reset``, infos with every key."""
        obs, infos = self.env.reset(seed=seed, options=options)
        return obs, self._fill(infos)

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """As the wrapped env's ``step``, infos with every key."""
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return obs, rewards, terms, truncs, self._fill(infos)


def make_env(
    seed: Optional[int] = None,
    categorical_actions: bool = True,
    device: str = "cpu",
    **config: Any,
) -> Any:
    """A TorchRL ``PettingZooWrapper`` over ``deepig.parallel_env(**config)``.

    ``seed`` seeds the world's stream once: TorchRL resets with it while building its
    specs, and every later reset (``rollout``, collectors) continues that stream, so the
    first rolled-out episode is ``reset(seed=seed)`` followed by one ``reset()`` of
    ``deepig.parallel_env``, and a seeded env always replays the same episodes.
    ``categorical_actions=False`` gives one-hot actions. ``config`` takes any
    :data:`deepig.CONFIG_FIELDS` name.
    """
    if seed is not None:
        check_seed("seed", seed)
    check_bool("categorical_actions", categorical_actions)
    if not isinstance(device, str):
        raise TypeError(f"device must be a torch device name such as 'cpu', got {device!r}")
    env = parallel_env(**config)
    return _pettingzoo.PettingZooWrapper(
        env=FixedInfoParallelEnv(env),
        group_map={GROUP: list(env.possible_agents)},
        categorical_actions=categorical_actions,
        seed=seed,
        device=device,
        done_on_any=True,
    )
