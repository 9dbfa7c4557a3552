"""Trained MR-A3C policies: batched acting, checkpoints, decentralised execution."""

from __future__ import annotations

import copy
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from deepig import _core
from deepig._checks import MAX_EPISODES, check_bool, check_int, check_seed
from deepig.config import CONFIG_FIELDS, make_config
from deepig.datasets import TASKS, task_fields

State = tuple[np.ndarray, np.ndarray]


def _state(state: Any) -> tuple[Any, Any]:
    """``(h, c)`` from a state argument; TypeError naming it otherwise."""
    if not isinstance(state, (tuple, list)) or len(state) != 2:
        raise TypeError(
            f"state must be an (h, c) pair of arrays (Policy.initial_state), got "
            f"{type(state).__name__}"
        )
    return state[0], state[1]


def _parse_metadata(raw: Any, path: Path) -> dict[str, Any]:
    """A checkpoint's metadata as a dict: a JSON object (``{}`` when empty), or the raw
    text under ``"text"`` when it is not JSON; ValueError for JSON that is not an object
    or an ``env`` that is not one."""
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError:
            raise ValueError(f"Policy.load: {path}: its metadata is not UTF-8 text") from None
    if not raw:
        return {}
    try:
        metadata = json.loads(raw)
    except json.JSONDecodeError:
        return {"text": raw}
    if not isinstance(metadata, dict):
        raise ValueError(
            f"Policy.load: {path}: its metadata is JSON but not an object "
            f"({type(metadata).__name__})"
        )
    if not isinstance(metadata.get("env", {}), dict):
        raise ValueError(f"Policy.load: {path}: metadata 'env' must be an object")
    return metadata


def trained_env(metadata: dict[str, Any]) -> dict[str, Any]:
    """The environment fields a run's metadata records (``metadata["env"]``); empty when
    it records none or something other than an object."""
    env = metadata.get("env")
    return env if isinstance(env, dict) else {}


#: The collision shield's rules (:attr:`Policy.shield_rule`, docs/semantics.md).
SHIELD_RULES: tuple[str, ...] = tuple(_core.SHIELD_RULES)
#: The largest LSTM size a network may have (the C++ trainer's limit), and the default
#: one, the paper's 256 (the C++ trainer's default; docs/training.md, "Network size").
MAX_HIDDEN: int = _core.MAX_HIDDEN
DEFAULT_HIDDEN: int = _core.trainer_defaults()["hidden"]
#: The most convolution filters per layer, and the default, the paper's 32.
MAX_CHANNELS: int = _core.MAX_CHANNELS
DEFAULT_CHANNELS: int = _core.trainer_defaults()["channels"]


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """One of ``choices`` (names), or a ValueError naming ``name`` and the choices."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}; got {value!r}")
    return value


def check_shield_rule(rule: Any) -> str:
    """One of :data:`SHIELD_RULES`, or a ValueError naming shield_rule."""
    return check_choice("shield_rule", rule, SHIELD_RULES)


def shield_label(rule: str) -> str:
    """What the default label of a policy shielded with ``rule`` ends with."""
    return " + shield" if rule == "intent" else f" + shield ({rule})"


def strip_shield_label(label: str) -> str:
    """``label`` without a trailing :func:`shield_label` of any rule."""
    for rule in SHIELD_RULES:
        if label.endswith(shield_label(rule)):
            return label[: -len(shield_label(rule))]
    return label


class Policy:
    """The actor-critic of paper Fig. 4 with trained weights.

    ``act`` is batched over any leading dimensions: observations (..., 1, H, W) with an
    LSTM state ``(h, c)`` of shape (..., hidden) each give actions of shape (...); the
    paper's LSTM, and the default, has ``hidden=256`` units (docs/training.md, "Network
    size"). Each
    robot can hold its own ``Policy`` (decentralised execution, paper Sec. IV-A): the
    network has no state besides the ``(h, c)`` the caller passes in.

    :attr:`shield` (off by default, the paper's execution; on for a policy trained or
    saved with it) passes the robots' actions through the rank-order collision shield
    (docs/semantics.md, "Collision shield") in :meth:`act`, :meth:`evaluate` and
    :func:`deepig.evaluate`, with the rule :attr:`shield_rule`.
    """

    def __init__(
        self,
        params: np.ndarray,
        in_height: int = 42,
        in_width: int = 42,
        metadata: Optional[dict[str, Any]] = None,
        seed: int = 0,
        hidden: int = DEFAULT_HIDDEN,
        channels: int = DEFAULT_CHANNELS,
    ) -> None:
        """Wraps flat float32 parameters in the PyTorch ActorCritic's order, for a network
        with an LSTM of ``hidden`` units and ``channels`` filters per convolution."""
        in_height = check_int("in_height", in_height, 1, 4096)
        in_width = check_int("in_width", in_width, 1, 4096)
        hidden = check_int("hidden", hidden, 1, MAX_HIDDEN)
        channels = check_int("channels", channels, 1, MAX_CHANNELS)
        seed = check_seed("seed", seed)
        if metadata is not None and not isinstance(metadata, dict):
            raise TypeError(f"metadata must be a dict, got {type(metadata).__name__}")
        try:
            flat = np.asarray(params, np.float32)
        except (TypeError, ValueError):
            raise TypeError("params must be a 1-D array of numbers") from None
        self._core = _core.Policy(flat, in_height, in_width, seed, hidden, channels)
        self.metadata: dict[str, Any] = dict(metadata or {})
        # The shield as saved (metadata["shield"]); else on for a policy trained through
        # it, unless told otherwise.
        trainer = self.metadata.get("trainer")
        saved = self.metadata.get("shield")
        if isinstance(saved, bool):
            self._shield = saved
        else:
            self._shield = isinstance(trainer, dict) and trainer.get("shield") is True
        # The rule as saved; else the one a policy trained through the shield was trained with.
        rule, key = self.metadata.get("shield_rule"), "metadata['shield_rule']"
        if rule is None:
            rule = self._trained_rule()
            key = "metadata['trainer']['shield_rule']"
        if rule not in SHIELD_RULES:
            raise ValueError(f"{key} must be one of {', '.join(SHIELD_RULES)}; got {rule!r}")
        self._shield_rule = rule
        self._shield_rng = np.random.default_rng(seed)

    def _trained_rule(self) -> Any:
        """The rule the network was trained through (``metadata["trainer"]``), else intent."""
        trainer = self.metadata.get("trainer")
        return trainer.get("shield_rule", "intent") if isinstance(trainer, dict) else "intent"

    @property
    def shield(self) -> bool:
        """Whether the robots' actions pass through the rank-order collision shield
        (docs/semantics.md, "Collision shield"): robots decide in index order, and a
        robot whose move would collide with a cell a lower-indexed robot claims
        (:attr:`shield_rule`) takes its most probable clear move instead. Off by default
        (the paper), on for a
        policy trained with ``shield=True`` (``metadata["trainer"]["shield"]``); setting it
        records it in ``metadata["shield"]``, so that :meth:`save` keeps it."""
        return self._shield

    @shield.setter
    def shield(self, on: bool) -> None:
        self._shield = check_bool("shield", on)
        self.metadata["shield"] = self._shield

    @property
    def shield_rule(self) -> str:
        """What a lower-indexed robot claims when the shield is on (docs/semantics.md,
        "Collision shield"): ``"intent"`` (the cell it is moving to this step, so each
        robot must know the moves the lower-indexed robots chose) or ``"positions"``
        (every cell it can reach this step: each robot needs only where each other robot
        is, not where it is going, so execution stays decentralised). Default: the rule
        the network was trained through (``metadata["trainer"]["shield_rule"]``), else
        intent. Setting it records it in ``metadata["shield_rule"]``."""
        return self._shield_rule

    @shield_rule.setter
    def shield_rule(self, rule: str) -> None:
        self._shield_rule = check_shield_rule(rule)
        self.metadata["shield_rule"] = self._shield_rule

    def with_shield(self, on: bool = True, rule: Optional[str] = None) -> Policy:
        """A copy of this policy (sharing its network) with :attr:`shield` set and, if
        given, :attr:`shield_rule`; its ``metadata["name"]`` ends in " + shield" (intent
        rule) or " + shield (positions)" when on, so that the variants can be evaluated
        side by side under their default labels."""
        on = check_bool("on", on)
        rule = self._shield_rule if rule is None else check_shield_rule(rule)
        other = copy.copy(self)
        other.metadata = dict(self.metadata)
        # A stream of its own, drawn from a copy so that this policy's stays as it was.
        seed = copy.deepcopy(self._shield_rng).integers(2**63)
        other._shield_rng = np.random.default_rng(seed)
        other._shield = on
        other._shield_rule = rule
        other.metadata["shield"] = on
        # Recorded unless it is what the metadata would give anyway, so that save() keeps it.
        if rule != self._trained_rule() or "shield_rule" in other.metadata:
            other.metadata["shield_rule"] = rule
        name = strip_shield_label(str(self.metadata.get("name", "DeepIG")))
        other.metadata["name"] = name + shield_label(rule) if on else name
        return other

    @property
    def in_height(self) -> int:
        """Observation height the network expects."""
        return self._core.in_height

    @property
    def in_width(self) -> int:
        """Observation width the network expects."""
        return self._core.in_width

    @property
    def hidden(self) -> int:
        """LSTM size (the paper's: 256)."""
        return self._core.hidden

    @property
    def channels(self) -> int:
        """Filters of each convolution layer (the paper's: 32)."""
        return self._core.channels

    @property
    def params(self) -> np.ndarray:
        """A copy of the flat float32 parameter vector."""
        return self._core.params

    @property
    def core(self) -> _core.Policy:
        """The underlying C++ policy."""
        return self._core

    def named_params(self) -> dict[str, np.ndarray]:
        """Parameters by PyTorch name (conv1.weight, ..., actor_linear.bias)."""
        flat = self.params
        out, offset = {}, 0
        for name, shape in _core.nn_param_specs(
            self.in_height, self.in_width, self.hidden, self.channels
        ):
            size = int(np.prod(shape))
            out[name] = flat[offset : offset + size].reshape(shape)
            offset += size
        return out

    def initial_state(self, *batch: int) -> State:
        """Zero LSTM state for a batch: ``initial_state(n)`` gives (n, hidden) arrays."""
        for i, n in enumerate(batch):
            check_int(f"batch[{i}]", n, 0, 2**24)
        shape = (*batch, self.hidden)
        if int(np.prod(shape, dtype=np.int64)) > 2**28:
            raise ValueError(f"initial_state: a batch of {batch} states is too large (> 2**20)")
        return np.zeros(shape, np.float32), np.zeros(shape, np.float32)

    def act(
        self,
        observations: np.ndarray,
        state: State,
        greedy: bool = True,
        world: Optional[_core.World] = None,
    ) -> tuple[np.ndarray, State]:
        """Chooses actions for a batch of robots; returns (actions, new_state).

        ``greedy`` takes the most probable action; otherwise actions are sampled from
        the policy with the policy's own seeded stream. The GIL is released in C++.
        With :attr:`shield` on, ``world`` (the :class:`deepig.World` whose
        ``observations()`` these are, one row per robot) is required: the shield needs
        the robots' positions.
        """
        h0, c0 = _state(state)
        if self._shield and world is None:
            raise ValueError(
                "world: this policy's shield is on; pass world= (the deepig.World the robots "
                "act in), whose robot positions the shield needs, or act with "
                "policy.with_shield(False)"
            )
        if world is not None and not isinstance(world, _core.World):
            raise TypeError(f"world must be a deepig.World, got {type(world).__name__}")
        actions, h, c, _, log_probs = self._core.act(observations, h0, c0, greedy)
        if self._shield and world is not None:
            n = world.num_robots
            if np.asarray(actions).size != n:
                raise ValueError(
                    f"observations: with the shield, give one observation per robot of the "
                    f"world ({n}), got {np.asarray(actions).size}"
                )
            # Greedy intent-rule replacements draw nothing; sampled ones, and the greedy
            # positions rule's robots with no clear move, draw from the policy's stream.
            seed = int(self._shield_rng.integers(2**63))
            shielded = _core.shield_actions(
                world,
                np.asarray(log_probs).reshape(n, -1),
                np.asarray(actions).reshape(n),
                greedy,
                seed,
                self._shield_rule,
            )
            actions = shielded.reshape(np.asarray(actions).shape)
        return actions, (h, c)

    def evaluate_outputs(self, observations: np.ndarray, state: State) -> dict[str, np.ndarray]:
        """Value, log-probabilities and next state for a batch (no action chosen)."""
        h0, c0 = _state(state)
        _, h, c, value, log_probs = self._core.act(observations, h0, c0, True)
        return {"value": value, "log_probs": log_probs, "h": h, "c": c}

    def save(self, path: Union[str, Path]) -> Path:
        """Writes a policy-only checkpoint (atomic, checksummed)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        _core.save_policy_checkpoint(
            str(path),
            self.params,
            self.in_height,
            self.in_width,
            json.dumps(self.metadata),
            self.hidden,
            self.channels,
        )
        return path

    @classmethod
    def load(cls, path: Union[str, Path], seed: int = 0) -> Policy:
        """Reads a trainer or policy checkpoint; ValueError if truncated or corrupted."""
        if not isinstance(path, (str, Path)):
            raise TypeError(f"path must be a str or Path, got {type(path).__name__}")
        seed = check_seed("seed", seed)
        path = Path(path)
        if path.is_dir():
            raise ValueError(f"Policy.load: {str(path)!r} is a directory, not a checkpoint file")
        ck = _core.load_checkpoint(str(path))
        metadata = _parse_metadata(ck["metadata"], path)
        metadata.setdefault("updates", ck["updates"])
        metadata.setdefault("env_steps", ck["env_steps"])
        metadata.setdefault("wall_seconds", ck["wall_seconds"])
        return cls(
            ck["params"],
            ck["in_height"],
            ck["in_width"],
            metadata,
            seed,
            ck["hidden"],
            ck["channels"],
        )

    def env_config(self, task: Optional[str] = None, **config: Any) -> _core.Config:
        """The environment this policy is evaluated in (:meth:`evaluate`): its own task
        (``metadata["task"]``, with the robots and environment fields it was trained with)
        unless ``task=`` picks another, always with the policy's observation settings
        (view, others, observation size, render); ``config`` overrides any field."""
        env = trained_env(self.metadata)
        fields: dict[str, Any] = {}
        if task is None and "task" in self.metadata:
            task = str(self.metadata["task"])
            if task not in TASKS:
                raise ValueError(
                    f"task: this policy was trained on task {task!r}, which is not "
                    "registered in this process; deepig.datasets.register_task it first, "
                    "or pass task=..."
                )
            # The training environment, less its seed (episodes bring their own).
            fields = {k: v for k, v in env.items() if k in CONFIG_FIELDS and k != "seed"}
        if task is not None:
            fields.update(task_fields(task))
        # The policy's own observation settings unless the caller overrides them.
        fields.update(self.observation_fields())
        return make_config(**{**fields, **config})

    def observation_fields(self) -> dict[str, Any]:
        """The config fields of what this network was trained to see: its input size
        (``obs_height``, ``obs_width``) and the recorded ``view``, ``others`` and
        ``render`` (each left out when the metadata does not record it, so the config's
        default, the paper's picture, applies)."""
        env = trained_env(self.metadata)
        fields = {k: env[k] for k in ("view", "others", "render") if k in env}
        fields["obs_height"] = self.in_height
        fields["obs_width"] = self.in_width
        return fields

    def evaluate(
        self,
        episodes: int = 100,
        seed: Optional[int] = None,
        greedy: bool = True,
        task: Optional[str] = None,
        shield: Optional[bool] = None,
        **config: Any,
    ) -> dict[str, Any]:
        """Mean AUC and collisions over ``episodes`` seeded episodes of a task.

        The task defaults to the policy's own (``metadata["task"]``, with the robots and
        the environment fields it was trained with); ``task=`` picks another one (the
        policy's observation settings still apply). ``config`` overrides any field.
        ``seed`` defaults to the trainer's held-out seeds (1_000_000_007 + i), or to 0 on
        a sequential dataset task (episode i on field i, as :func:`deepig.evaluate`).
        ``shield`` overrides :attr:`shield` for this evaluation (with the rule
        :attr:`shield_rule`).
        """
        episodes = check_int("episodes", episodes, 1, MAX_EPISODES)
        seed = None if seed is None else check_seed("seed", seed)
        if seed is not None and seed + episodes - 1 > 2**64 - 1:
            raise ValueError("seed + episodes - 1 must be <= 2**64 - 1")
        greedy = check_bool("greedy", greedy)
        shield = self._shield if shield is None else check_bool("shield", shield)

        cfg = self.env_config(task, **config)
        if seed is None:  # the trainer's held-out seeds; field i first on a sequential dataset
            sequential = cfg.generator == "dataset" and cfg.dataset_order == "sequential"
            seed = 0 if sequential else 1_000_000_007
        return _core.evaluate_policy(
            self._core,
            cfg,
            list(range(seed, seed + episodes)),
            greedy,
            0,
            shield,
            self._shield_rule,
        )
