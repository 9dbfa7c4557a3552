"""Stable-Baselines3 on the C++ :class:`deepig.VecEnv`: one SB3 slot per robot.

``SB3VecEnv`` presents B environments x N robots as ``B * N`` SB3 environments (slot
``b * N + n`` is robot ``n`` of environment ``b``), so any SB3 algorithm trains one
parameter-shared policy for every robot, with the batch stepped in C++ on its thread
pool. Nothing loops over environments in Python on an ordinary step: actions are one
reshape, rewards one copy, dones one ``np.repeat``, observations one vectorised
conversion (see ``observation``).

Example::

    from stable_baselines3 import PPO
    from deepig.adapters.sb3 import SB3VecEnv

    env = SB3VecEnv(num_envs=8, num_robots=2, generator="boxes")
    model = PPO("CnnPolicy", env, n_steps=128).learn(20_000)

Importing this module imports Stable-Baselines3 (``import deepig`` does not).
"""

from __future__ import annotations

import time
from itertools import repeat
from typing import Any, Iterable, Optional, Sequence, Union

import numpy as np
from gymnasium import spaces

from deepig._checks import UINT64_MAX, check_int
from deepig.adapters import require
from deepig.vector import VecEnv as DeepIGVecEnv

_sb3_vec_env = require(
    "stable_baselines3.common.vec_env", "stable-baselines3", "deepig.adapters.sb3"
)
_torch_layers = require(
    "stable_baselines3.common.torch_layers", "stable-baselines3", "deepig.adapters.sb3"
)
import torch  # noqa: E402  (after the friendly check above; SB3 depends on torch)
from torch import nn  # noqa: E402

_OBSERVATION_MODES = ("uint8", "float32")


class SB3VecEnv(_sb3_vec_env.VecEnv):
    """A Stable-Baselines3 ``VecEnv`` with one slot per robot of a :class:`deepig.VecEnv`.

    Args:
        env: an existing :class:`deepig.VecEnv` (it must autoreset, the default), or None
            to build one from ``num_envs``, ``num_threads`` and ``config``.
        num_envs: B, environments in the batch (when ``env`` is None).
        num_threads: C++ threads that step the batch (when ``env`` is None).
        observation: ``"uint8"`` (default): ``Box(0, 255, (1, H, W), uint8)``, the
            channel-first image space that SB3's ``CnnPolicy`` (and its NatureCNN)
            accepts as is (``is_image_space`` holds); the float observations, which are
            exact multiples of 1/255, are converted once per step with one vectorised
            multiply-round-cast (lossless). ``"float32"``: ``Box(0, 1, (1, H, W),
            float32)``, written by C++ straight into this adapter's buffers (no
            conversion at all); use ``policy_kwargs=dict(normalize_images=False)`` with
            ``CnnPolicy``.
        **config: :data:`deepig.CONFIG_FIELDS` (when ``env`` is None).

    Observation buffers: ``reset``/``step`` return one of two alternating arrays owned by
    this adapter, so an observation stays valid until the second-next ``step`` (what SB3's
    algorithms need: they keep the previous observation while stepping). Copy what you
    keep longer. ``terminal_observation`` arrays are fresh copies.

    Episodes: DeepIG truncates after ``nt`` steps and never terminates, so at an episode
    end every slot of that environment has ``done = True`` and its info carries
    ``terminal_observation``, ``TimeLimit.truncated = True`` (SB3 then bootstraps from the
    last observation's value), ``episode = {"r", "l", "t"}`` (SB3's logger reads it, as it
    does a ``Monitor``'s) and DeepIG's ``episode_auc`` and ``episode_collisions``. Same-step
    autoreset: the returned observation is already the next episode's first one.

    Seeding: ``seed(s)`` makes the next ``reset`` seed environment ``b`` with ``s + b``
    (DeepIG's convention, shared by all N slots of that environment), so it replays
    ``deepig.parallel_env(...).reset(seed=s + b)``.
    """

    def __init__(
        self,
        env: Optional[DeepIGVecEnv] = None,
        num_envs: int = 8,
        num_threads: Optional[int] = None,
        observation: str = "uint8",
        **config: Any,
    ) -> None:
        """See the class docstring."""
        if observation not in _OBSERVATION_MODES:
            raise ValueError(f"observation must be 'uint8' or 'float32', got {observation!r}")
        if env is None:
            env = DeepIGVecEnv(num_envs=num_envs, num_threads=num_threads, **config)
        elif not isinstance(env, DeepIGVecEnv):
            raise TypeError(f"env must be a deepig.VecEnv or None, got {type(env).__name__}")
        elif config:
            raise ValueError(
                f"config fields {sorted(config)} given together with an existing env; "
                "pass one or the other"
            )
        if not env.core.autoreset:
            raise ValueError("env must autoreset (deepig.VecEnv(..., autoreset=True))")
        self._deepig = env
        self._observation = observation
        self._b, self._n = env.num_envs, env.num_robots
        c = env.config
        shape = (1, c.obs_height, c.obs_width)
        if observation == "uint8":
            obs_space = spaces.Box(0, 255, shape, np.uint8)
            self._scratch = np.empty((self._b, self._n, *shape), np.float32)
        else:
            obs_space = spaces.Box(0.0, 1.0, shape, np.float32)
        dtype = obs_space.dtype
        # Two alternating output buffers: SB3 keeps the previous observation while stepping.
        self._buffers = [np.empty((self._b * self._n, *shape), dtype) for _ in range(2)]
        self._next = 0
        self._actions: Optional[np.ndarray] = None
        self._returns = np.zeros(self._b * self._n, np.float64)
        self._lengths = np.zeros(self._b * self._n, np.int64)
        self._seed: Optional[int] = None
        self._t_start = time.time()
        self.render_mode = None
        super().__init__(self._b * self._n, obs_space, spaces.Discrete(4))

    # --- DeepIG specifics -------------------------------------------------------------
    @property
    def deepig_env(self) -> DeepIGVecEnv:
        """The underlying :class:`deepig.VecEnv` (B environments x N robots)."""
        return self._deepig

    @property
    def num_robots(self) -> int:
        """N, robots (slots) per environment."""
        return self._n

    def _convert(self, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
        """Float (B, N, 1, H, W) in [0, 1] -> ``dst`` (uint8, exact: values are k / 255)."""
        flat = src.reshape(dst.shape)
        scratch = self._scratch.reshape(self._b * self._n, *dst.shape[1:])[: len(dst)]
        np.multiply(flat, 255.0, out=scratch)
        np.rint(scratch, out=scratch)
        np.copyto(dst, scratch, casting="unsafe")
        return dst

    def _take_buffer(self) -> np.ndarray:
        buf = self._buffers[self._next]
        self._next ^= 1
        return buf

    def _publish(self, obs: np.ndarray) -> np.ndarray:
        """The current float observations in this adapter's observation format."""
        buf = self._take_buffer()
        if self._observation == "uint8":
            return self._convert(obs, buf)
        np.copyto(buf, obs.reshape(buf.shape))
        return buf

    # --- SB3 VecEnv API ---------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Resets every environment (seeded by a preceding :meth:`seed` call, if any)."""
        obs, _ = self._deepig.reset(seed=self._seed)
        self._seed = None
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        self._t_start = time.time()
        self.reset_infos = list(map(dict, repeat((), self.num_envs)))
        return self._publish(obs)

    def seed(self, seed: Optional[int] = None) -> Sequence[Union[None, int]]:
        """The next :meth:`reset` seeds environment b with ``seed + b`` (all its robots)."""
        if seed is not None:
            # Environment b takes seed + b: the last one must still fit in 64 bits.
            check_int("seed", seed, 0, UINT64_MAX - (self._b - 1))
        self._seed = None if seed is None else int(seed)
        if seed is None:
            return [None] * self.num_envs
        return list(np.repeat(np.arange(self._b) + int(seed), self._n).tolist())

    def step_async(self, actions: np.ndarray) -> None:
        """Stores ``actions``: one per slot, shape (B * N,) (or (B * N, 1)), values 0..3."""
        a = np.asarray(actions)
        if a.shape not in ((self.num_envs,), (self.num_envs, 1)):
            raise ValueError(
                f"actions must have shape ({self.num_envs},) (one per robot slot), got {a.shape}"
            )
        self._actions = a.reshape(self._b, self._n)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Steps the C++ batch once; returns ``(obs, rewards, dones, infos)`` per slot."""
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async(actions)")
        actions, self._actions = self._actions, None
        core = self._deepig.core
        if self._observation == "float32":
            obs = self._take_buffer()
            core.step(actions, obs.reshape(self._b, self._n, *obs.shape[1:]))
        else:
            core.step(actions, self._scratch)
            obs = self._convert(self._scratch, self._take_buffer())
        rewards = core.rewards.reshape(-1).copy()
        truncated = core.truncated
        dones = np.repeat(truncated, self._n)
        self._returns += rewards
        self._lengths += 1
        # SB3 wants one fresh, mutable dict per slot: built in C (map), no Python loop.
        infos: list[dict[str, Any]] = list(map(dict, repeat((), self.num_envs)))
        ended = np.flatnonzero(truncated)
        if ended.size:
            self._episode_infos(ended, infos)
        return obs, rewards, dones, infos

    def _episode_infos(self, ended: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """Fills the infos of the slots whose episode just ended (once every ``nt`` steps).

        This is the only Python loop over slots, and it runs only on steps that end
        episodes (every ``nt``-th step): SB3's API takes per-slot dicts, and each ended
        slot needs its own ``terminal_observation`` and ``episode`` entry.
        """
        core = self._deepig.core
        final = core.final_observations[ended]  # (E, N, 1, H, W) float, a copy
        if self._observation == "uint8":
            terminal = np.empty((len(ended) * self._n, *self.observation_space.shape), np.uint8)
            self._convert(final, terminal)
        else:
            terminal = final.reshape(len(ended) * self._n, *self.observation_space.shape)
        slots = (ended[:, None] * self._n + np.arange(self._n)).reshape(-1)
        returns = self._returns[slots].tolist()
        lengths = self._lengths[slots].tolist()
        auc = np.repeat(core.episode_auc[ended], self._n).tolist()
        collisions = np.repeat(core.episode_collisions[ended], self._n).tolist()
        elapsed = round(time.time() - self._t_start, 6)
        for k, slot in enumerate(slots.tolist()):
            infos[slot].update(
                terminal_observation=terminal[k],
                episode={"r": returns[k], "l": lengths[k], "t": elapsed},
                episode_auc=auc[k],
                episode_collisions=collisions[k],
            )
            infos[slot]["TimeLimit.truncated"] = True
        self._returns[slots] = 0.0
        self._lengths[slots] = 0

    def close(self) -> None:
        """Nothing to release: the C++ batch is freed with this object."""

    def _indices(self, indices: Any) -> list[int]:
        """SB3's ``indices``: None (every slot), one slot, or an iterable of slots."""
        if indices is None:
            return list(range(self.num_envs))
        last = self.num_envs - 1
        if isinstance(indices, (int, np.integer)) and not isinstance(indices, (bool, np.bool_)):
            return [check_int("indices", indices, 0, last)]
        if isinstance(indices, (str, bytes)) or not isinstance(indices, Iterable):
            raise TypeError(
                f"indices must be None, a slot index or an iterable of slot indices in "
                f"[0, {last}], got {type(indices).__name__} ({indices!r})"
            )
        return [check_int("indices[]", i, 0, last) for i in indices]

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """An attribute of the shared batch (``render_mode``, ``config``, ...) per slot."""
        if attr_name == "render_mode":
            value = self.render_mode
        elif hasattr(self._deepig, attr_name):
            value = getattr(self._deepig, attr_name)
        else:
            raise AttributeError(f"deepig.VecEnv has no attribute {attr_name!r}")
        return [value for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Unsupported: every slot shares one C++ batch, whose settings are fixed."""
        raise AttributeError(
            f"cannot set {attr_name!r}: the slots share one C++ deepig.VecEnv whose "
            "configuration is fixed at construction; build a new SB3VecEnv instead"
        )

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        """Calls a method of the shared :class:`deepig.VecEnv` once per slot's environment.

        ``method_name`` gets the slot's environment index as its first argument (e.g.
        ``env_method("field", indices=[0, 5])`` returns those slots' ground truths).
        """
        method = getattr(self._deepig, method_name, None)
        if method is None or not callable(method):
            raise AttributeError(f"deepig.VecEnv has no method {method_name!r}")
        return [method(i // self._n, *method_args, **method_kwargs) for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """No slot is wrapped in a gymnasium wrapper."""
        return [False for _ in self._indices(indices)]


class DeepIGCNN(_torch_layers.BaseFeaturesExtractor):
    """MR-A3C's convolutional trunk (docs/training.md) as an SB3 features extractor.

    4 x [conv 32 filters 3x3, stride 2, padding 1, ELU] on the (1, 42, 42) observation:
    3 x 3 x 32 = 288 features (MR-A3C feeds them to its LSTM; here they go to SB3's
    policy and value heads). Works with either observation mode of :class:`SB3VecEnv`:
    SB3 divides uint8 images by 255 before they arrive here.
    """

    def __init__(self, observation_space: spaces.Box, features_dim: int = 0) -> None:
        """``features_dim`` 0 (default) keeps the 288 conv features, else adds a Linear+ELU."""
        if not isinstance(observation_space, spaces.Box) or len(observation_space.shape) != 3:
            raise ValueError(f"observation_space must be a (C, H, W) Box, got {observation_space}")
        layers: list[nn.Module] = []
        channels = observation_space.shape[0]
        for _ in range(4):
            layers += [nn.Conv2d(channels, 32, 3, stride=2, padding=1), nn.ELU()]
            channels = 32
        layers.append(nn.Flatten())
        cnn = nn.Sequential(*layers)
        with torch.no_grad():
            n_flat = int(cnn(torch.zeros(1, *observation_space.shape)).shape[1])
        if features_dim < 0:
            raise ValueError(f"features_dim must be >= 0, got {features_dim}")
        super().__init__(observation_space, features_dim or n_flat)
        self.cnn = cnn
        self.head: nn.Module = nn.Identity()
        if features_dim:
            self.head = nn.Sequential(nn.Linear(n_flat, features_dim), nn.ELU())

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) float in [0, 1] -> (B, features_dim)."""
        return self.head(self.cnn(observations))
