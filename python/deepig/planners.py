"""The paper's baseline planners, and the one interface every decision-maker follows.

Planners (paper Sec. V-B, V-C; behaviour spec, section Baselines), all in C++:

``random``
    uniform over the moves to a neighbouring cell.
``smart_random``
    the "intelligent random walk": uniform over moves to cells no robot has measured
    yet, else uniform.
``meander``
    a boustrophedon sweep; with N robots the rows are split into N strips of
    contiguous rows, given to the robots in order of their start cells (top first).
    A robot first walks to the corner of its strip nearest to its start (shortest
    path, vertical moves first), then sweeps the strip line by line (rows x cols - 1
    steps from a corner for one robot), then sweeps it back in reverse.
``gp_entropy``
    greedily to the neighbouring cell with the largest GP posterior variance.
``gp_mi``
    greedily to the neighbouring cell with the largest mutual-information gain of
    Krause, Singh & Guestrin (2008), ``sigma^2(y | A) / sigma^2(y | Abar)``,
    ``Abar`` = the cells neither measured nor ``y``.
``oracle``
    knows the field; picks the move that maximises the discounted NRMSE reduction of
    the world's estimate over a lookahead of ``depth = 4`` moves, ``discount = 0.9``
    (the ceiling, not deployable).
``posterior`` (ours, boxes with noise-free measurements only)
    sees only what the robots measured, as a learned agent does, and knows how the
    boxes generator makes its fields: each decision draws ``samples = 64`` fields from
    the exact posterior given the measurements and scores every sequence of ``depth``
    moves by the oracle's rule on each, averaged, plus the best cell beyond the horizon
    discounted by ``tail_discount = 0.9`` per step (docs/semantics.md, Baselines, "posterior").

With N > 1 robots every planner decides sequentially in robot order: a robot treats the
cells chosen by earlier robots this step as measured and never moves onto a cell held
by another robot (an earlier robot's target, a later robot's current cell), so no two
robots ever share a cell (collision-free by construction for eta = 0). Ties are broken
at random with the planner's own seeded stream.

Options (:func:`make`): ``seed`` (all); ``lengthscale``, ``sigma_f``, ``sigma_n`` (the GP
planners; when not given they are learned with :func:`deepig.gp.fit` on ``fit_fields``
(default 32) fresh fields of the task, seeds from ``fit_seed`` (default
:data:`deepig.gp.DEFAULT_FIT_SEED`), when the planner first meets a task); ``depth`` and
``discount`` (oracle, posterior); ``samples`` and ``tail_discount`` (posterior);
``num_threads`` (threads that decide for a batch of environments).

The agent interface
-------------------
Every decision-maker (these planners, and a learned ``Policy``) is driven the same way,
so that comparisons cannot differ in how they were run::

    state = agent.initial_state(env)
    while ...:
        actions, state = agent.act(observations, state, greedy=True)
        observations, ... = env.step(actions)

``initial_state(env)`` is called once after ``env.reset`` (:func:`initial_state` also
covers a ``Policy``, whose ``initial_state(num_envs, num_robots)`` takes batch sizes);
``act`` returns actions in the
environment's own format: (B, N) int32 for a :class:`deepig.VecEnv` (or its ``core``),
(N,) int32 for a :class:`deepig.World`, ``{agent: action}`` for
:func:`deepig.parallel_env`. A planner ignores ``observations`` and ``greedy`` and reads
the world(s) its state is bound to; a policy reads only ``observations``. Planners follow
autoresets by themselves (each one notices a new episode from its world's history).
:func:`run_episodes` is that loop for a VecEnv; :meth:`Planner.evaluate` runs the same
episodes entirely in C++ (in parallel) for speed.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Optional, Protocol, Sequence

import numpy as np

from deepig import _core
from deepig import gp as _gp
from deepig._checks import check_bool, check_float, check_int, check_seed
from deepig.config import config_dict, make_config
from deepig.datasets import fingerprint
from deepig.vector import VecEnv

#: Every planner name, in the paper's order (ours last).
NAMES: tuple[str, ...] = tuple(_core.PLANNER_NAMES)
#: The planners that model the boxes generator and refuse other tasks.
BOXES_ONLY: tuple[str, ...] = ("posterior",)

_GP_KEYS = ("lengthscale", "sigma_f", "sigma_n")
_OPTIONS = {
    "random": {"seed", "num_threads"},
    "smart_random": {"seed", "num_threads"},
    "meander": {"seed", "num_threads"},
    "gp_entropy": {"seed", "num_threads", "fit_fields", "fit_seed", *_GP_KEYS},
    "gp_mi": {"seed", "num_threads", "fit_fields", "fit_seed", *_GP_KEYS},
    "oracle": {"seed", "num_threads", "depth", "discount"},
    "posterior": {"seed", "num_threads", "depth", "discount", "samples", "tail_discount"},
}


class Agent(Protocol):
    """What the evaluation code drives: planners here, learned policies elsewhere."""

    def initial_state(self, env: Any) -> Any:
        """State for a freshly reset ``env``."""
        ...

    def act(self, observations: Any, state: Any, greedy: bool = True) -> tuple[Any, Any]:
        """``(actions, new_state)`` for the current step."""
        ...


@dataclass
class PlannerState:
    """A planner bound to one environment (returned by :meth:`Planner.initial_state`)."""

    env: Any
    core: _core.Planner
    kind: str  # "vec", "world" or "parallel"
    steps: int = field(default=0)


def _config_key(config: _core.Config) -> tuple:
    """What a cached core or fitted GP depends on: every field, the rasters included
    (by content hash: two datasets with the same fields differ only there)."""
    rasters = config.dataset if config.generator == "dataset" else None
    data = fingerprint(rasters) if rasters is not None else None
    return (*sorted(config_dict(config).items()), ("dataset", data))


#: Checks of the planners' options (docs/semantics.md, "Valid ranges").
_OPTION_CHECKS: dict[str, Any] = {
    "seed": check_seed,
    "num_threads": lambda k, v: check_int(k, v, 1, 1024),
    "depth": lambda k, v: check_int(k, v, 1, 8),
    "discount": lambda k, v: check_float(k, v, 0.0, 1.0, lo_open=True),
    "samples": lambda k, v: check_int(k, v, 1, 4096),
    "tail_discount": lambda k, v: check_float(k, v, 0.0, 1.0),
    "fit_fields": lambda k, v: check_int(k, v, 1, 100_000),
    "fit_seed": check_seed,
    "lengthscale": lambda k, v: check_float(k, v, 1e-3, 1e6),
    "sigma_f": lambda k, v: check_float(k, v, 1e-9, 1e9),
    "sigma_n": lambda k, v: check_float(k, v, 1e-9, 1e9),
}


class Planner:
    """A baseline planner; build one with :func:`make`."""

    def __init__(self, name: str, **options: Any) -> None:
        """See :func:`make`."""
        if name not in NAMES:
            raise ValueError(f"unknown planner {name!r}; known planners: {', '.join(NAMES)}")
        unknown = set(options) - _OPTIONS[name]
        if unknown:
            valid = ", ".join(sorted(_OPTIONS[name]))
            raise ValueError(
                f"planner {name!r} takes no option(s) {', '.join(sorted(unknown))}; "
                f"its options: {valid}"
            )
        given = [k for k in _GP_KEYS if k in options]
        if given and len(given) != 3:
            raise ValueError("give all of lengthscale, sigma_f and sigma_n, or none (to fit)")
        for key, check in _OPTION_CHECKS.items():
            if key in options:
                options[key] = check(key, options[key])
        self._name = name
        self._options = dict(options)
        self._num_threads = int(options.get("num_threads", 1))
        self._cores: dict[tuple, _core.Planner] = {}
        self._hyper: dict[tuple, _gp.Hyperparameters] = {}

    @property
    def name(self) -> str:
        """The planner's name (one of :data:`NAMES`)."""
        return self._name

    @property
    def options(self) -> dict[str, Any]:
        """The options given to :func:`make`."""
        return dict(self._options)

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self._options.items())
        return f"deepig.planners.make({self._name!r}{', ' if opts else ''}{opts})"

    def hyperparameters(self, config: Optional[_core.Config] = None, **kwargs: Any) -> Any:
        """The GP hyperparameters used on a task (given, or fitted on first use)."""
        if self._name not in ("gp_entropy", "gp_mi"):
            return None
        config = config if config is not None else make_config(**kwargs)
        key = _config_key(config)
        if key not in self._hyper:
            if all(k in self._options for k in _GP_KEYS):
                hyper = _gp.Hyperparameters(*(float(self._options[k]) for k in _GP_KEYS))
            else:
                fields = _gp.sample_config_fields(
                    config,
                    int(self._options.get("fit_fields", 32)),
                    int(self._options.get("fit_seed", _gp.DEFAULT_FIT_SEED)),
                )
                hyper = _gp.fit(fields)
            self._hyper[key] = hyper
        return self._hyper[key]

    def core(self, config: _core.Config) -> _core.Planner:
        """The C++ planner for worlds of ``config`` (built, and cached, on first use)."""
        key = _config_key(config)
        if key not in self._cores:
            kwargs: dict[str, Any] = {}
            if "seed" in self._options:
                kwargs["seed"] = int(self._options["seed"])
            for k in ("depth", "discount", "samples", "tail_discount"):
                if k in self._options:
                    kwargs[k] = self._options[k]
            hyper = self.hyperparameters(config)
            if hyper is not None:
                kwargs.update(hyper._asdict())
            self._cores[key] = _core.Planner(self._name, config, **kwargs)
        return self._cores[key]

    def initial_state(self, env: Any) -> PlannerState:
        """Binds a fresh planner state to ``env``: a VecEnv, World or parallel env.

        Every state owns its own C++ planner(s) (one per environment of a VecEnv), so
        several environments can be driven by one :class:`Planner` at once.
        """
        if hasattr(env, "core") and isinstance(env.core, _core.VecEnv):
            return PlannerState(env.core, self.core(env.config).clone(), "vec")
        if isinstance(env, _core.VecEnv):
            return PlannerState(env, self.core(env.config).clone(), "vec")
        if isinstance(env, _core.World):
            return PlannerState(env, self.core(env.config).clone(), "world")
        if hasattr(env, "world") and isinstance(env.world, _core.World):
            return PlannerState(env, self.core(env.world.config).clone(), "parallel")
        raise TypeError(
            "a planner drives a deepig.VecEnv, a deepig.World or a deepig.parallel_env, got "
            f"{type(env).__name__}"
        )

    def act(self, observations: Any, state: PlannerState, greedy: bool = True) -> tuple[Any, Any]:
        """``(actions, state)``: the next actions of the environment bound in ``state``.

        ``observations`` and ``greedy`` are ignored (they are the policy's inputs).
        """
        del observations, greedy
        if not isinstance(state, PlannerState):
            raise TypeError("state must come from planner.initial_state(env)")
        state.steps += 1
        if state.kind == "vec":
            return state.core.act_batch(state.env, self._num_threads), state
        if state.kind == "world":
            return state.core.act(state.env), state
        actions = state.core.act(state.env.world)
        agents = state.env.agents
        return {a: int(actions[int(a.rsplit("_", 1)[1])]) for a in agents}, state

    def evaluate(
        self,
        seeds: Sequence[int],
        num_threads: Optional[int] = None,
        entropy: bool = False,
        **config: Any,
    ) -> dict[str, Any]:
        """Runs one episode per seed in C++ on ``num_threads`` threads.

        ``config`` takes any :data:`deepig.CONFIG_FIELDS` name. Episode ``i`` is the one
        ``deepig.World(config).reset(seeds[i])`` starts (environment ``i`` of
        ``deepig.VecEnv(...).reset(seed=s)`` when ``seeds[i] = s + i``). Returns
        ``nrmse`` (B, nt + 1), ``auc`` (B,), ``collisions`` (B,), ``coverage`` (B,),
        ``auc_mean`` and ``auc_std``; with ``entropy``, also ``entropy`` (B, nt + 1): the
        GP posterior entropy (:meth:`deepig.gp.GP.entropy`, paper Fig. 7c) after every
        step, with the planner's hyperparameters for the GP planners and hyperparameters
        fitted on fresh fields of the task for the others.
        """
        cfg = make_config(**config)
        if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
            raise TypeError(f"seeds must be a sequence of ints, got {type(seeds).__name__}")
        seeds = [check_seed(f"seeds[{i}]", s) for i, s in enumerate(seeds)]
        if not seeds:
            raise ValueError("seeds: give at least one seed")
        if num_threads is not None:
            num_threads = check_int("num_threads", num_threads, 1, 1024)
        entropy = check_bool("entropy", entropy)
        if num_threads is None:
            num_threads = max(1, min(os.cpu_count() or 1, len(seeds)))
        entropy_gp = None
        if entropy:
            hyper = self.hyperparameters(cfg)
            if hyper is None:
                hyper = _gp.fit(_gp.sample_config_fields(cfg, 32, _gp.DEFAULT_FIT_SEED))
            entropy_gp = tuple(hyper)
        out = dict(self.core(cfg).evaluate(seeds, int(num_threads), entropy_gp))
        out["auc_mean"] = float(np.mean(out["auc"]))
        out["auc_std"] = float(np.std(out["auc"]))
        return out


def make(name: str, **options: Any) -> Planner:
    """Builds the planner ``name`` (one of :data:`NAMES`) with ``options`` (module doc)."""
    return Planner(name, **options)


def initial_state(agent: Any, env: Any) -> Any:
    """``agent``'s state for a freshly reset ``env`` (a :class:`deepig.VecEnv`).

    A planner binds to the environment (:meth:`Planner.initial_state`); any other agent
    (a learned ``deepig.Policy``, batched over leading dimensions) gets
    ``agent.initial_state(num_envs, num_robots)``, one recurrent state per robot.
    """
    if isinstance(agent, Planner):
        return agent.initial_state(env)
    return agent.initial_state(env.num_envs, env.num_robots)


def run_episodes(
    agent: Any, env: Any, seed: Optional[int] = None, greedy: bool = True
) -> dict[str, np.ndarray]:
    """Runs one episode in every environment of a :class:`deepig.VecEnv` with ``agent``.

    The evaluation loop shared by planners and learned policies: reset,
    :func:`initial_state`, then ``actions, state = agent.act(observations, state,
    greedy)`` and ``env.step(actions)`` for ``nt`` steps, actions of shape (B, N).
    Returns ``nrmse`` (B, nt + 1), ``auc`` (B,) and ``collisions`` (B,).
    """
    if not isinstance(env, VecEnv):
        raise TypeError(f"env must be a deepig.VecEnv, got {type(env).__name__}")
    if not (callable(getattr(agent, "act", None)) and hasattr(agent, "initial_state")):
        raise TypeError(
            "agent must be a planner (deepig.planners.make(name)) or a deepig.Policy, got "
            f"{type(agent).__name__}"
        )
    greedy = check_bool("greedy", greedy)
    if seed is not None:
        seed = check_int("seed", seed, 0, 2**64 - env.num_envs)
    obs, info = env.reset(seed=seed)
    state = initial_state(agent, env)
    nt = env.config.nt
    nrmse = np.empty((env.num_envs, nt + 1))
    nrmse[:, 0] = info["nrmse"]
    for t in range(1, nt + 1):
        actions, state = agent.act(obs, state, greedy=greedy)
        obs, _, _, _, info = env.step(actions)
        nrmse[:, t] = info["nrmse"]
    return {
        "nrmse": nrmse,
        "auc": np.array(info["episode_auc"], copy=True),
        "collisions": np.array(info["episode_collisions"], copy=True),
    }
