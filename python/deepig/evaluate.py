"""Monte Carlo evaluation: every method on the same seeded episodes (paper Sec. V).

:func:`evaluate` runs learned policies and planners on the same fields and start
positions (episode ``i`` is ``deepig.World(config).reset(seed + i)`` for every method),
in parallel in C++, and returns an :class:`Evaluation`: per method the per-step NRMSE
curves, the AUC (mean, standard deviation, 95% confidence interval), the GP posterior
entropy curve (when asked for, or whenever a GP is involved), the collision rate and
the steps until every cell was measured. It saves to JSON (everything) and CSV
(summary and mean curves) and loads back; :mod:`deepig.plots` draws it.

How a method is named in ``methods``:

* a planner name (:data:`deepig.planners.NAMES`), or a :class:`deepig.planners.Planner`;
* a :class:`deepig.Policy`, a checkpoint path (``.ckpt``), or ``"pretrained:NAME"``
  for an agent shipped with the package (:func:`deepig.pretrained`);
* any of these policy names followed by ``+shield`` (``"pretrained:boxes-n4+shield"``):
  that policy with the rank-order collision shield on (docs/semantics.md); followed by
  ``+shield:positions``, with the shield's decentralised rule.

``methods`` is a list (labels are the names above, or ``policy.metadata["name"]``) or a
``{label: method}`` dict. The task's config (``task``, ``robots`` and any
:data:`deepig.CONFIG_FIELDS`) is the same for every method, including the estimator
that defines the NRMSE (``estimator="gp"`` scores every method with the GP mean, as in
paper Sec. V-C); a policy only brings its own observation settings (``render``, and
the observation size, from its training config).
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from deepig import _core
from deepig import gp as _gp
from deepig._checks import (
    INT32_MAX,
    MAX_EPISODES,
    UINT64_MAX,
    check_bool,
    check_int,
    check_seed,
)
from deepig.config import config_dict, make_config
from deepig.datasets import dataset_record, task_fields
from deepig.planners import NAMES, Planner, make
from deepig.policy import (
    Policy,
    check_shield_rule,
    shield_label,
    strip_shield_label,
)
from deepig.shipped import load_named

#: Seeds of the final evaluations: episode i uses DEFAULT_SEED + i. Far from the
#: trainer's learning-curve seeds (1_000_000_007 + i) and from training streams.
DEFAULT_SEED = 3_000_000_019

#: Limits of :func:`evaluate` (docs/semantics.md, "Valid ranges"); MAX_EPISODES is
#: shared with Policy.evaluate.
MAX_RESULT_BYTES = 4 * 10**9

#: The z value of a two-sided 95% normal confidence interval.
_Z95 = 1.959963984540054

_ARRAYS = ("nrmse", "auc", "collisions", "coverage", "cover_step", "entropy")


@dataclass
class MethodResult:
    """One method's episodes. Arrays are indexed by episode (and step ``t = 0..nt``)."""

    name: str
    kind: str  # "planner" or "policy"
    nrmse: np.ndarray  # (episodes, nt + 1)
    auc: np.ndarray  # (episodes,)
    collisions: np.ndarray  # (episodes,) robot-steps with a collision
    coverage: np.ndarray  # (episodes,) measured fraction at the end
    cover_step: np.ndarray  # (episodes,) first t with every cell measured, -1 if never
    entropy: Optional[np.ndarray] = None  # (episodes, nt + 1) GP posterior entropy
    info: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def episodes(self) -> int:
        """Number of episodes."""
        return int(self.auc.shape[0])

    @property
    def auc_mean(self) -> float:
        """Mean AUC (sum of e_t, t = 1..nt; lower is better)."""
        return float(np.mean(self.auc))

    @property
    def auc_std(self) -> float:
        """Standard deviation of the AUC over episodes (ddof = 1)."""
        return float(np.std(self.auc, ddof=1)) if self.episodes > 1 else 0.0

    @property
    def auc_ci95(self) -> tuple[float, float]:
        """95% normal confidence interval of the mean AUC (mean ± 1.96 std / sqrt(n))."""
        half = _Z95 * self.auc_std / math.sqrt(self.episodes)
        return self.auc_mean - half, self.auc_mean + half

    @property
    def collision_rate(self) -> float:
        """Share of episodes with at least one collision."""
        return float(np.mean(self.collisions > 0))

    @property
    def collisions_per_episode(self) -> float:
        """Mean number of robot-steps with a collision per episode."""
        return float(np.mean(self.collisions))

    @property
    def covered_share(self) -> float:
        """Share of episodes in which every cell was measured."""
        return float(np.mean(self.cover_step >= 0))

    @property
    def cover_steps_mean(self) -> float:
        """Mean steps until every cell was measured, over the episodes that got there."""
        done = self.cover_step[self.cover_step >= 0]
        return float(np.mean(done)) if done.size else float("nan")

    @property
    def nrmse_mean(self) -> np.ndarray:
        """Mean NRMSE at t = 0..nt."""
        return self.nrmse.mean(axis=0)

    @property
    def nrmse_std(self) -> np.ndarray:
        """Standard deviation of the NRMSE at t = 0..nt."""
        return self.nrmse.std(axis=0)

    @property
    def entropy_mean(self) -> Optional[np.ndarray]:
        """Mean GP posterior entropy at t = 0..nt (None when not recorded)."""
        return None if self.entropy is None else self.entropy.mean(axis=0)

    @property
    def entropy_std(self) -> Optional[np.ndarray]:
        """Standard deviation of the posterior entropy at t = 0..nt."""
        return None if self.entropy is None else self.entropy.std(axis=0)

    def summary(self) -> dict[str, Any]:
        """The scalar results as a flat dict."""
        lo, hi = self.auc_ci95
        return {
            "method": self.name,
            "kind": self.kind,
            "episodes": self.episodes,
            "auc_mean": self.auc_mean,
            "auc_std": self.auc_std,
            "auc_ci95_low": lo,
            "auc_ci95_high": hi,
            "collision_rate": self.collision_rate,
            "collisions_per_episode": self.collisions_per_episode,
            "covered_share": self.covered_share,
            "cover_steps_mean": self.cover_steps_mean,
            "final_nrmse_mean": float(self.nrmse_mean[-1]),
            "seconds": self.seconds,
        }

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready."""
        out: dict[str, Any] = {"name": self.name, "kind": self.kind, "info": self.info}
        out["seconds"] = self.seconds
        for key in _ARRAYS:
            value = getattr(self, key)
            out[key] = None if value is None else np.asarray(value).tolist()
        return out

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> MethodResult:
        """Inverse of :meth:`to_dict`; ValueError naming what is missing or malformed."""
        if not isinstance(d, Mapping):
            raise TypeError(f"d must be a mapping (MethodResult.to_dict()), got {type(d).__name__}")
        missing = [k for k in ("name", "kind", "auc", "nrmse") if k not in d]
        if missing:
            raise ValueError(f"not a MethodResult: no {', '.join(missing)}")
        if not isinstance(d["name"], str) or not isinstance(d["kind"], str):
            raise ValueError("not a MethodResult: name and kind must be str")
        dtypes = {"collisions": np.int32, "cover_step": np.int32}
        arrays = {
            k: (None if d.get(k) is None else np.asarray(d[k], dtype=dtypes.get(k, np.float64)))
            for k in _ARRAYS
        }
        return cls(
            name=d["name"],
            kind=d["kind"],
            info=dict(d.get("info", {})),
            seconds=float(d.get("seconds", 0.0)),
            **arrays,
        )


@dataclass
class Evaluation:
    """The results of :func:`evaluate`: one :class:`MethodResult` per method."""

    task: str
    robots: int
    episodes: int
    seed: int
    greedy: bool
    config: dict[str, Any]
    methods: dict[str, MethodResult]
    entropy_gp: Optional[tuple[float, float, float]] = None
    #: The rasters of a dataset task (:func:`deepig.datasets.dataset_record`: count,
    #: shape, content hash, source, order, block); None for generated fields.
    dataset: Optional[dict[str, Any]] = None
    #: The raster each episode took (dataset tasks), else None.
    field_index: Optional[np.ndarray] = None

    def __getitem__(self, name: str) -> MethodResult:
        return self.methods[name]

    def __iter__(self):  # noqa: D105
        return iter(self.methods.values())

    @property
    def names(self) -> list[str]:
        """Method labels, in evaluation order."""
        return list(self.methods)

    def ratio(self, method: str, reference: str) -> float:
        """``AUC(method) / AUC(reference)`` (paper: DeepIG / meander)."""
        return self.methods[method].auc_mean / self.methods[reference].auc_mean

    def table(self, reference: Optional[str] = "meander") -> str:
        """A Markdown table: AUC, CI, ratio to ``reference``, collisions, cover steps."""
        ref = reference if reference in self.methods else None
        head = "| method | AUC mean ± std | 95% CI |"
        rule = "|---|---:|---:|"
        if ref:
            head += f" / {ref} |"
            rule += "---:|"
        head += " collision rate | collisions/episode | steps to map all (covered) |"
        rule += "---:|---:|---:|"
        lines = [head, rule]
        for m in self.methods.values():
            lo, hi = m.auc_ci95
            row = f"| {m.name} | {m.auc_mean:.1f} ± {m.auc_std:.1f} | [{lo:.1f}, {hi:.1f}] |"
            if ref:
                row += f" {self.ratio(m.name, ref):.2f} |"
            cover = (
                f"{m.cover_steps_mean:.1f} ({_percent(m.covered_share)})"
                if m.covered_share > 0
                else "never (0%)"
            )
            row += f" {100 * m.collision_rate:.1f}% | {m.collisions_per_episode:.3f} | {cover} |"
            lines.append(row)
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Everything, JSON-ready."""
        return {
            "format": "deepig-evaluation-1",
            "task": self.task,
            "robots": self.robots,
            "episodes": self.episodes,
            "seed": self.seed,
            "greedy": self.greedy,
            "config": self.config,
            "entropy_gp": list(self.entropy_gp) if self.entropy_gp else None,
            "dataset": self.dataset,
            "field_index": None if self.field_index is None else self.field_index.tolist(),
            "methods": [m.to_dict() for m in self.methods.values()],
        }

    def save(self, path: Union[str, Path]) -> Path:
        """Writes the JSON file ``path`` (every array) and, beside it, ``<stem>_summary.csv``
        (one row per method) and ``<stem>_curves.csv`` (mean and std of NRMSE and entropy
        per step). Returns ``path``."""
        import csv

        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict()))
        os.replace(tmp, path)
        rows = [m.summary() for m in self.methods.values()]
        with open(path.with_name(path.stem + "_summary.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        with open(path.with_name(path.stem + "_curves.csv"), "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["method", "t", "nrmse_mean", "nrmse_std", "entropy_mean", "entropy_std"])
            for m in self.methods.values():
                em, es = m.entropy_mean, m.entropy_std
                for t, (mu, sd) in enumerate(zip(m.nrmse_mean, m.nrmse_std)):
                    w.writerow(
                        [m.name, t, f"{mu:.6g}", f"{sd:.6g}"]
                        + (["", ""] if em is None else [f"{em[t]:.6g}", f"{es[t]:.6g}"])
                    )
        return path

    @classmethod
    def load(cls, path: Union[str, Path]) -> Evaluation:
        """Reads a file written by :meth:`save` (ValueError if it is not one)."""
        if not isinstance(path, (str, Path)):
            raise TypeError(f"path must be a str or Path, got {type(path).__name__}")
        if not Path(path).is_file():
            raise ValueError(
                f"{path}: no such evaluation file"
                + (" (a directory)" if Path(path).is_dir() else "")
            )
        try:
            d = json.loads(Path(path).read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise ValueError(f"{path}: not an evaluation file ({e})") from None
        if not isinstance(d, dict) or d.get("format") != "deepig-evaluation-1":
            raise ValueError(f"{path}: not a deepig evaluation file")
        try:
            return cls._from_dict(d)
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise ValueError(
                f"{path}: a damaged deepig evaluation file ({type(e).__name__}: {e})"
            ) from None

    @classmethod
    def _from_dict(cls, d: dict[str, Any]) -> Evaluation:
        """The inverse of :meth:`to_dict`."""
        methods = [MethodResult.from_dict(m) for m in d["methods"]]
        gp_h = d.get("entropy_gp")
        fields = d.get("field_index")
        return cls(
            task=d["task"],
            robots=int(d["robots"]),
            episodes=int(d["episodes"]),
            seed=int(d["seed"]),
            greedy=bool(d["greedy"]),
            config=dict(d["config"]),
            methods={m.name: m for m in methods},
            entropy_gp=tuple(gp_h) if gp_h else None,
            dataset=d.get("dataset"),
            field_index=None if fields is None else np.asarray(fields, dtype=np.int64),
        )


def _percent(share: float) -> str:
    """A share as a percentage, with a decimal when it would round to 0 or 100."""
    pct = 100 * share
    return f"{pct:.1f}%" if 0 < pct < 1 or 99 < pct < 100 else f"{pct:.0f}%"


#: A method name ending in this (``"pretrained:boxes-n4+shield"``) is that policy with
#: its collision shield on (:meth:`deepig.Policy.with_shield`); ``+shield:RULE``
#: (``"pretrained:boxes-n4+shield:positions"``) also sets the rule.
SHIELD_SUFFIX = "+shield"
#: What a policy's default label ends with when it is shielded with the intent rule
#: (with another rule: " + shield (RULE)"; :func:`deepig.policy.shield_label`).
SHIELD_LABEL = shield_label("intent")


def _split_shield(text: str) -> tuple[str, Optional[str], bool]:
    """(method name, rule or None, whether a shield suffix was given) of a method name;
    a ValueError naming shield_rule for ``NAME+shield:RULE`` with an unknown RULE."""
    base, sep, rule = text.rpartition(f"{SHIELD_SUFFIX}:")
    if sep and base:
        return base, check_shield_rule(rule), True
    if text.endswith(SHIELD_SUFFIX) and text != SHIELD_SUFFIX:
        return text[: -len(SHIELD_SUFFIX)], None, True
    return text, None, False


def _resolve(method: Any) -> tuple[str, Any]:
    """(default label, Planner or Policy) for one entry of ``methods``."""
    if isinstance(method, Planner):
        return method.name, method
    if isinstance(method, Policy):
        return str(method.metadata.get("name", "DeepIG")), method
    if isinstance(method, (str, Path)):
        text = str(method)
        base, rule, shielded_name = (
            _split_shield(text) if isinstance(method, str) else (text, None, False)
        )
        if shielded_name:
            _, policy = _resolve(base)
            if not isinstance(policy, Policy):
                raise ValueError(
                    f"methods: {text!r}: the collision shield applies to learned policies, "
                    "not to planners"
                )
            shielded = policy.with_shield(True, rule)
            return str(shielded.metadata["name"]), shielded
        if text in NAMES:
            return text, make(text, seed=0)
        if text.startswith("pretrained:"):
            policy = load_named(text.split(":", 1)[1])
            return str(policy.metadata.get("name", text)), policy
        if text.endswith(".ckpt") or Path(text).is_file():
            policy = Policy.load(text)
            return str(policy.metadata.get("name", Path(text).parent.name or text)), policy
        raise ValueError(
            f"methods: unknown method {text!r}; give a planner name ({', '.join(NAMES)}), "
            "a deepig.Policy, a checkpoint path or 'pretrained:NAME'"
        )
    raise TypeError(
        f"methods: cannot evaluate a {type(method).__name__}; give a planner name, a "
        "deepig.planners.Planner, a deepig.Policy, a checkpoint path or 'pretrained:NAME'"
    )


def _with_shield(
    label: str,
    method: Any,
    shield: Optional[bool],
    default_label: bool,
    shield_rule: Optional[str] = None,
) -> tuple[str, Any]:
    """A policy with ``shield`` and ``shield_rule`` applied (None: its own setting); a
    default label ends in the shield's label exactly when the policy is shielded (a
    caller's own label is kept)."""
    if not isinstance(method, Policy):
        return label, method
    on = method.shield if shield is None else shield
    rule = method.shield_rule if shield_rule is None else shield_rule
    if on != method.shield or (on and rule != method.shield_rule):
        method = method.with_shield(on, rule)
    if default_label:
        label = strip_shield_label(label)
        if method.shield:
            label += shield_label(method.shield_rule)
    return label, method


def _policy_config(policy: Any, task_kwargs: dict[str, Any]) -> _core.Config:
    """The task's config with the policy's observation settings (they win over the
    task's: every method of one evaluation shares ``task_kwargs``, and a network can only
    see what it was trained to see; :meth:`deepig.Policy.observation_fields`)."""
    defaults = config_dict(_core.Config())  # the paper's picture, where none is recorded
    fields = {k: defaults[k] for k in ("render", "view", "others")}
    fields.update(policy.observation_fields())
    if fields["render"] == "estimate" and task_kwargs.get("estimator", "mean") != "gp":
        raise ValueError(
            "methods: this policy observes the GP estimate (render='estimate'); evaluate it "
            "with estimator='gp'"
        )
    return make_config(**{**task_kwargs, **fields})


def evaluate(
    methods: Union[Sequence[Any], Mapping[str, Any]],
    task: str = "boxes",
    robots: int = 1,
    episodes: int = 1000,
    seed: Optional[int] = None,
    entropy: Optional[bool] = None,
    greedy: bool = True,
    num_threads: Optional[int] = None,
    progress: bool = False,
    shield: Optional[bool] = None,
    shield_rule: Optional[str] = None,
    **config: Any,
) -> Evaluation:
    """Runs every method on the same ``episodes`` seeded episodes of a task.

    Args:
        methods: a list of methods or a ``{label: method}`` dict (module doc).
        task: a task of :data:`deepig.datasets.TASKS` (boxes, gaussian, gp, terrain, or
            one of :func:`deepig.datasets.register_task`).
        robots: robots per episode (N).
        episodes: how many episodes; episode ``i`` is ``World(config).reset(seed + i)``.
        seed: the first episode's seed. Default :data:`DEFAULT_SEED`; ``0`` for a dataset
            task with ``dataset_order="sequential"``, so that episode ``i`` takes raster
            ``i mod n`` (raster ``(seed + i) mod n`` for any other seed).
        entropy: record the GP posterior entropy after every step for every method, with
            one set of hyperparameters (the task's est_* ones with ``estimator="gp"``,
            else fitted on fresh fields of the task). Default: when a GP is involved
            (``estimator="gp"`` or a GP planner among the methods).
        greedy: policies take their most probable action (else they sample, each
            episode from its own seeded stream).
        num_threads: C++ threads (default: every core).
        progress: print one line per method as it finishes.
        shield: pass every policy's actions through the rank-order collision shield
            (docs/semantics.md, "Collision shield"), or not; default: each policy's own
            :attr:`deepig.Policy.shield` (off unless set, e.g. by ``Policy.with_shield``).
            Planners are not shielded.
        shield_rule: the rule of every policy's shield, ``"intent"`` or ``"positions"``
            (:attr:`deepig.Policy.shield_rule`), and every policy is shielded; default:
            each policy's own. With ``shield=False`` it is refused.
        **config: any :data:`deepig.CONFIG_FIELDS` (``rows``, ``noise_std``, ...).

    Returns:
        an :class:`Evaluation`.
    """
    robots = check_int("robots", robots, 1, INT32_MAX)
    episodes = check_int("episodes", episodes, 1, MAX_EPISODES)
    if seed is not None:
        seed = check_seed("seed", seed)
        if seed + episodes - 1 > UINT64_MAX:
            raise ValueError(f"seed + episodes - 1 must be <= 2**64 - 1, got {seed + episodes - 1}")
    greedy = check_bool("greedy", greedy)
    progress = check_bool("progress", progress)
    if shield is not None:
        shield = check_bool("shield", shield)
    if shield_rule is not None:
        shield_rule = check_shield_rule(shield_rule)
        if shield is False:
            raise ValueError("shield_rule: set only with the shield on (shield=True or None)")
        shield = True
    if entropy is not None:
        entropy = check_bool("entropy", entropy)
    if num_threads is None:
        num_threads = os.cpu_count() or 1
    num_threads = check_int("num_threads", num_threads, 1, 1024)
    if not isinstance(methods, (Mapping, list, tuple)):
        raise TypeError(
            "methods: expected a list of methods or a {label: method} dict, got "
            f"{type(methods).__name__} ({methods!r}); e.g. ['meander', 'pretrained:boxes-n1']"
        )
    if isinstance(methods, Mapping):
        items = [(str(k), v) for k, v in methods.items()]
        resolved = [
            _with_shield(label, _resolve(m)[1], shield, False, shield_rule) for label, m in items
        ]
    else:
        resolved = [_with_shield(*_resolve(m), shield, True, shield_rule) for m in methods]
    if not resolved:
        raise ValueError("methods: give at least one method")
    labels = [label for label, _ in resolved]
    if len(set(labels)) != len(labels):
        raise ValueError(f"methods: labels must be unique, got {labels}; pass a dict")

    task_kwargs = {**task_fields(task), "num_robots": int(robots), **config}
    base = make_config(**task_kwargs)
    # Per method: NRMSE (and entropy) curves of every episode, in float64.
    need = len(resolved) * episodes * (base.nt + 1) * 8 * (2 if entropy is not False else 1)
    if need > MAX_RESULT_BYTES:
        raise ValueError(
            f"episodes: {episodes} episodes of nt={base.nt} for {len(resolved)} method(s) "
            f"would hold {need / 1e9:.1f} GB of curves, more than the {MAX_RESULT_BYTES / 1e9:.0f}"
            " GB limit; evaluate fewer episodes at a time"
        )
    dataset = dataset_record(base, task)
    if seed is None:
        seed = 0 if dataset is not None and base.dataset_order == "sequential" else DEFAULT_SEED
    # Fix the estimator's hyperparameters once, so every method sees the same ones.
    if base.estimator == "gp":
        for name in ("est_lengthscale", "est_sigma_f", "est_sigma_n"):
            task_kwargs[name] = getattr(base, name)
    if entropy is None:
        entropy = base.estimator == "gp" or any(
            isinstance(m, Planner) and m.name in ("gp_entropy", "gp_mi") for _, m in resolved
        )
    entropy_gp: Optional[tuple[float, float, float]] = None
    if entropy:
        if base.estimator == "gp":
            entropy_gp = (base.est_lengthscale, base.est_sigma_f, base.est_sigma_n)
        else:
            hyper = _gp.fit(_gp.sample_config_fields(base, 32, _gp.DEFAULT_FIT_SEED))
            entropy_gp = tuple(float(v) for v in hyper)  # type: ignore[assignment]
    seeds = [int(seed) + i for i in range(int(episodes))]
    field_index = None
    if dataset is not None:  # which raster each episode takes (a reset is cheap)
        world = _core.World(base)
        field_index = np.empty(len(seeds), dtype=np.int64)
        for i, s in enumerate(seeds):
            world.reset(s)
            field_index[i] = world.field_index

    results: dict[str, MethodResult] = {}
    for label, method in resolved:
        start = time.perf_counter()
        if isinstance(method, Planner):
            cfg = base
            core = method.core(cfg)
            out = core.evaluate(seeds, int(num_threads), entropy_gp)
            kind, info = "planner", {"planner": method.name, "options": method.options}
        else:
            cfg = _policy_config(method, task_kwargs)
            out = _core.evaluate_policy_episodes(
                method.core,
                cfg,
                seeds,
                greedy,
                0,
                int(num_threads),
                entropy_gp,
                method.shield,
                method.shield_rule,
            )
            kind = "policy"
            info = {k: v for k, v in method.metadata.items() if k in _POLICY_INFO}
            info["shield"] = bool(method.shield)
            if method.shield:
                info["shield_rule"] = method.shield_rule
        results[label] = MethodResult(
            name=label,
            kind=kind,
            nrmse=np.asarray(out["nrmse"]),
            auc=np.asarray(out["auc"]),
            collisions=np.asarray(out["collisions"]),
            coverage=np.asarray(out["coverage"]),
            cover_step=np.asarray(out["cover_step"]),
            entropy=np.asarray(out["entropy"]) if "entropy" in out else None,
            info=info,
            seconds=time.perf_counter() - start,
        )
        if progress:
            r = results[label]
            print(
                f"  {label}: AUC {r.auc_mean:.1f} ± {r.auc_std:.1f} "
                f"({r.episodes} episodes, {r.seconds:.1f} s)",
                flush=True,
            )
    return Evaluation(
        task=task,
        robots=int(robots),
        episodes=int(episodes),
        seed=int(seed),
        greedy=greedy,
        config=config_dict(base),
        methods=results,
        entropy_gp=entropy_gp,
        dataset=dataset,
        field_index=field_index,
    )


#: Policy metadata carried into the results (how the agent was trained).
_POLICY_INFO = ("name", "task", "robots", "env_steps", "updates", "wall_seconds", "trained_on")


def record_episode(
    method: Any, seed: int = 0, task: str = "boxes", robots: int = 1, **config: Any
) -> tuple[Any, list[np.ndarray]]:
    """Runs one episode with ``method`` (as in :func:`deepig.evaluate`) on a World.

    Returns ``(world, frames)``: the finished :class:`deepig.World` (field, estimate,
    position history, NRMSE history) and the rendered RGB frames, one per step.
    """
    seed = check_seed("seed", seed)
    robots = check_int("robots", robots, 1, 64)
    if not isinstance(task, str):
        raise TypeError(f"task must be a task name (str), got {type(task).__name__}")
    _, agent = _resolve(method)
    kwargs = {**task_fields(task), "num_robots": robots, **config}
    cfg = make_config(**kwargs) if isinstance(agent, Planner) else _policy_config(agent, kwargs)
    world = _core.World(cfg)
    world.reset(seed)
    if isinstance(agent, Planner):
        state = agent.initial_state(world)
    else:
        state = agent.initial_state(world.num_robots)
    frames = [_core.render_rgb(world, 32, True)]
    while not world.truncated:
        if isinstance(agent, Planner):
            actions, state = agent.act(world.observations(), state, greedy=True)
        else:
            actions, state = agent.act(world.observations(), state, greedy=True, world=world)
        world.step(np.asarray(actions, dtype=np.int32))
        frames.append(_core.render_rgb(world, 32, True))
    return world, frames
