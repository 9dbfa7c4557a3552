"""RLlib: DeepIG's PettingZoo env through ``ParallelPettingZooEnv``, PPO with one policy.

RLlib's default CNN encoder reads images channel-last (H, W, C) and has a built-in
filter stack for 42 x 42 inputs, so :class:`ChannelLastParallelEnv` presents DeepIG's
(1, H, W) observations as (H, W, 1): with one channel that is a reshape, a zero-copy
view. Every robot maps to the one policy :data:`SHARED_POLICY` (parameter sharing, as
in MR-A3C).

Example::

    import ray
    from deepig.adapters.rllib import ppo_config

    ray.init(num_cpus=2, include_dashboard=False)
    algo = ppo_config(num_robots=2).build_algo()
    print(algo.train()["env_runners"]["episode_return_mean"])

Importing this module imports Ray RLlib (``import deepig`` does not).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces
from pettingzoo.utils.wrappers import BaseParallelWrapper

from deepig._checks import check_float, check_int
from deepig.adapters import require
from deepig.envs.parallel import DeepIGParallelEnv

_tune = require("ray.tune", "ray[rllib]", "deepig.adapters.rllib")
_pz = require("ray.rllib.env.wrappers.pettingzoo_env", "ray[rllib]", "deepig.adapters.rllib")
_ppo = require("ray.rllib.algorithms.ppo", "ray[rllib]", "deepig.adapters.rllib")
_default_model_config = require(
    "ray.rllib.core.rl_module.default_model_config", "ray[rllib]", "deepig.adapters.rllib"
)

#: The name :func:`register_env` registers.
ENV_NAME = "deepig_pz"
#: The one policy (RLModule) every robot uses.
SHARED_POLICY = "shared"
#: Upper bounds of ppo_config's sizes: far above any use, low enough to refuse a typo
#: before RLlib allocates for it.
MAX_ENV_RUNNERS = 1024
MAX_LAYER_WIDTH = 65536


class ChannelLastParallelEnv(BaseParallelWrapper):
    """DeepIG's PettingZoo env with (H, W, 1) float32 observations (zero-copy views)."""

    def __init__(self, env: DeepIGParallelEnv) -> None:
        """Wraps ``env`` (a :class:`deepig.DeepIGParallelEnv`)."""
        if not isinstance(env, DeepIGParallelEnv):
            raise TypeError(f"env must be a deepig.DeepIGParallelEnv, got {type(env).__name__}")
        super().__init__(env)
        c, h, w = env.observation_space(env.possible_agents[0]).shape
        if c != 1:
            raise ValueError(f"expected one observation channel, got {c}")
        self._space = spaces.Box(0.0, 1.0, (h, w, 1), np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        """``Box(0, 1, (H, W, 1), float32)``."""
        return self._space

    @staticmethod
    def _hwc(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        return {a: o.reshape(o.shape[1], o.shape[2], 1) for a, o in obs.items()}

    def reset(
        self, seed: Optional[int] = None, options: Optional[dict] = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """As the wrapped env's ``reset``, observations channel-last."""
        obs, infos = self.env.reset(seed=seed, options=options)
        return self._hwc(obs), infos

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """As the wrapped env's ``step``, observations channel-last."""
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return self._hwc(obs), rewards, terms, truncs, infos


def make_env(env_config: Optional[dict[str, Any]] = None) -> Any:
    """An RLlib ``MultiAgentEnv``: ``ParallelPettingZooEnv`` over the channel-last env.

    ``env_config`` holds :data:`deepig.CONFIG_FIELDS` (RLlib's ``EnvContext`` works too).
    """
    if env_config is not None and not isinstance(env_config, Mapping):
        raise TypeError(
            "env_config must be None or a mapping of deepig.CONFIG_FIELDS names to values, "
            f"got {type(env_config).__name__} ({env_config!r})"
        )
    config = dict(env_config or {})
    return _pz.ParallelPettingZooEnv(ChannelLastParallelEnv(DeepIGParallelEnv(**config)))


def register_env(name: str = ENV_NAME) -> str:
    """Registers :func:`make_env` with Ray Tune under ``name``; returns ``name``."""
    _tune.register_env(name, make_env)
    return name


def _shared_policy(agent_id: Any, *args: Any, **kwargs: Any) -> str:
    return SHARED_POLICY


def ppo_config(
    num_robots: int = 1,
    rollout_fragment_length: int = 140,
    train_batch_size: int = 560,
    minibatch_size: int = 140,
    num_epochs: int = 2,
    num_env_runners: int = 0,
    lr: float = 3e-4,
    conv_filters: Optional[list[list[Any]]] = None,
    hiddens: tuple[int, ...] = (256,),
    **env_config: Any,
) -> Any:
    """A CPU-only RLlib ``PPOConfig`` training one shared policy for every robot.

    Uses RLlib's default (new) API stack: ``RLModule``s, ``EnvRunner``s, one local
    learner. ``num_env_runners=0`` samples in the driver process (what a 2-core machine
    wants); ``train_batch_size`` counts agent-steps of all robots together
    (``count_steps_by="agent_steps"``). ``env_config`` takes
    :data:`deepig.CONFIG_FIELDS`. Build it with ``.build_algo()``.

    The network: ``conv_filters`` (RLlib's ``[channels, kernel, stride]`` list, "same"
    padding) defaults to MR-A3C's trunk, 4 x [32, 3, 2] (42 -> 21 -> 11 -> 6 -> 3, 288
    features, 177 k parameters in all; RLlib's own ``DefaultModelConfig()`` for 42 x 42
    has 1.15 M and took 25.9 s instead of 16.0 s for one default iteration on two busy
    cores), followed by ``hiddens`` dense layers for the policy and value heads.
    """
    for name, value in (
        ("num_robots", num_robots),
        ("rollout_fragment_length", rollout_fragment_length),
        ("train_batch_size", train_batch_size),
        ("minibatch_size", minibatch_size),
        ("num_epochs", num_epochs),
    ):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
            raise ValueError(f"{name} must be a positive int, got {value!r}")
    check_int("num_env_runners", num_env_runners, 0, MAX_ENV_RUNNERS)
    check_float("lr", lr, 0.0, 1.0, lo_open=True)
    if isinstance(hiddens, (str, bytes)) or not isinstance(hiddens, Sequence):
        raise TypeError(f"hiddens must be a sequence of layer widths, got {hiddens!r}")
    for width in hiddens:
        check_int("hiddens[]", width, 1, MAX_LAYER_WIDTH)
    if minibatch_size > train_batch_size:
        raise ValueError(
            f"minibatch_size ({minibatch_size}) must not exceed train_batch_size "
            f"({train_batch_size})"
        )
    if conv_filters is None:
        conv_filters = [[32, 3, 2]] * 4
    if isinstance(conv_filters, (str, bytes)) or not isinstance(conv_filters, Sequence):
        raise TypeError(
            f"conv_filters must be a list of [channels, kernel, stride], got {conv_filters!r}"
        )
    for layer in conv_filters:
        if isinstance(layer, (str, bytes)) or not isinstance(layer, Sequence) or len(layer) != 3:
            raise TypeError(
                f"conv_filters: every layer must be [channels, kernel, stride], got {layer!r}"
            )
        check_int("conv_filters[][0] (channels)", layer[0], 1, MAX_LAYER_WIDTH)
        check_int("conv_filters[][1] (kernel)", layer[1], 1, 64)
        check_int("conv_filters[][2] (stride)", layer[2], 1, 64)
    name = register_env()
    return (
        _ppo.PPOConfig()
        .environment(name, env_config={"num_robots": num_robots, **env_config})
        .framework("torch")
        .multi_agent(
            policies={SHARED_POLICY},
            policy_mapping_fn=_shared_policy,
            count_steps_by="agent_steps",
        )
        .env_runners(
            num_env_runners=num_env_runners,
            num_envs_per_env_runner=1,
            rollout_fragment_length=rollout_fragment_length,
        )
        .learners(num_learners=0, num_gpus_per_learner=0)
        .training(
            train_batch_size_per_learner=train_batch_size,
            minibatch_size=minibatch_size,
            num_epochs=num_epochs,
            lr=lr,
        )
        .rl_module(
            model_config=_default_model_config.DefaultModelConfig(
                conv_filters=conv_filters,
                conv_activation="elu",
                head_fcnet_hiddens=list(hiddens),
                vf_share_layers=True,
            )
        )
    )
