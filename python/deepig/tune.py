"""Hyperparameter studies of the MR-A3C trainer on Ray Tune (``deepig tune``).

:func:`tune_trainer` runs one Ray Tune trial per configuration and seed: each trial
trains a :class:`deepig.Trainer` for a fixed agent-step budget and reports every new
learning-curve row (held-out greedy AUC as the metric ``auc``, lower is better) to Tune.
An ASHA scheduler, whose clock is the agent-step count, stops the trials that are behind
at its rungs: a stopped trial's ``tune.report`` raises inside the trainer's progress
callback, which then returns False (the trainer stops cleanly) and re-raises the
exception once the trainer has returned. The study is summarised as ``results.csv`` /
``results.md`` (one row per configuration: means, standard deviations and per-seed
values over the seeds), ``trials.csv`` and ``curves.png``.

Ray is imported only when a study runs (``pip install 'ray[tune]'``).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np

from deepig import datasets
from deepig._checks import check_float, check_int, check_seed
from deepig.config import CONFIG_FIELDS
from deepig.curves import _pyplot, _save
from deepig.datasets import TASKS
from deepig.train import MAX_EVAL_EPISODES, Trainer, _format_seconds

PathLike = Union[str, Path]

#: Learning-curve row fields reported to Tune, and the names they are reported under.
REPORTED_METRICS: dict[str, str] = {
    "mean_auc": "auc",
    "std_auc": "auc_std",
    "env_steps": "agent_steps",
    "wall_seconds": "wall_seconds",
    "updates": "updates",
    "collision_rate": "collision_rate",
    "steps_per_second": "steps_per_second",
    "entropy": "entropy",
    "policy_loss": "policy_loss",
    "value_loss": "value_loss",
    "value_error": "value_error",
    "grad_norm": "grad_norm",
    "mean_reward": "mean_reward",
    "train_collision_rate": "train_collision_rate",
    "unsafe_mass": "unsafe_mass",
    "teacher_prob": "teacher_prob",
    "lr": "lr",
    "train_updates": "train_updates",
}


def _trainer_option_types() -> dict[str, type]:
    """The trainer options (``deepig.train``'s, whatever it accepts now) and their types."""
    import importlib

    train = importlib.import_module("deepig.train")  # deepig.train is also a function
    defaults = {
        **train.TABLE_I,
        **getattr(train, "EXTRA_OPTIONS", {}),
        "units_per_thread": 1,
        "eval_greedy": True,
    }
    names = getattr(train, "_TRAINER_OPTIONS", set(defaults))
    return {k: type(defaults[k]) if k in defaults else object for k in sorted(names)}


def _trainer_argument_types() -> dict[str, type]:
    """Named ``Trainer`` arguments a study may fix or sweep (those it has)."""
    import inspect

    params = inspect.signature(Trainer.__init__).parameters
    wanted = {"checkpoint_minutes": float, "preset": str}
    return {k: v for k, v in wanted.items() if k in params}


#: Trainer options a study may sweep or fix, besides the environment config fields.
_TRAINER_KEYS: dict[str, type] = {**_trainer_option_types(), **_trainer_argument_types()}
#: ``Trainer`` arguments a search space may sweep (one per trial) or ``fixed`` may set.
_TRIAL_KEYS: dict[str, type] = {"task": str, "robots": int, "units": int}
#: Config fields a study may not set: the trainer sets them from its own arguments.
_RESERVED_FIELDS = {"seed", "num_robots", "generator", "dataset", "dataset_block"}


def _require_ray() -> Any:
    try:
        import ray
        from ray import tune  # noqa: F401
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("deepig.tune needs Ray Tune: pip install 'ray[tune]'") from e
    return ray


def _key_type(key: str) -> type:
    """The expected type of a study key; ValueError naming the key when unknown."""
    if key in _TRAINER_KEYS:
        return _TRAINER_KEYS[key]
    if key in _TRIAL_KEYS:
        return _TRIAL_KEYS[key]
    if key in CONFIG_FIELDS and key not in _RESERVED_FIELDS:
        return type(CONFIG_FIELDS[key])
    if key == "seed":
        raise ValueError("'seed' is not a search-space key: give the seeds as seeds=(...)")
    valid = sorted(set(_TRAINER_KEYS) | set(_TRIAL_KEYS) | (set(CONFIG_FIELDS) - _RESERVED_FIELDS))
    raise ValueError(f"unknown study key {key!r}; valid keys are: {', '.join(valid)}")


def _candidates(value: Any) -> Optional[list[Any]]:
    """Values of a search-space entry to validate: a grid's values, one sample of a
    distribution, the constant itself; None when it cannot be sampled here."""
    if isinstance(value, Mapping) and set(value) == {"grid_search"}:
        return list(value["grid_search"])
    if hasattr(value, "sample") and callable(value.sample):
        try:
            return [value.sample()]
        except Exception:  # noqa: BLE001 - e.g. sample_from(spec -> ...): checked in the trial
            return None
    return [value]


def _validate(
    search_space: Mapping[str, Any],
    fixed: Mapping[str, Any],
    base: Mapping[str, Any],
) -> None:
    """Checks every key and, by building a Trainer (milliseconds), every swept value."""

    for key in list(search_space) + list(fixed):
        _key_type(key)
    both = set(search_space) & set(fixed)
    if both:
        raise ValueError(f"keys both swept and fixed: {', '.join(sorted(both))}")
    values = {k: _candidates(v) for k, v in search_space.items()}
    first = {k: v[0] for k, v in values.items() if v}
    checks = [first] + [{**first, k: x} for k, vs in values.items() if vs for x in vs[1:]]
    for point in checks:
        kwargs = {**base, **fixed, **point}
        if kwargs.get("estimator") == "gp":
            continue  # make_config would fit the GP hyperparameters first (slow)
        try:
            Trainer(agent_steps=1, progress=False, eval_episodes=1, **kwargs)
        except (TypeError, ValueError) as e:
            where = ", ".join(f"{k}={v!r}" for k, v in point.items() if k in search_space)
            raise ValueError(
                f"invalid study configuration ({where or 'fixed options'}): {e}"
            ) from None


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def config_label(config: Mapping[str, Any]) -> str:
    """``"entropy_coef=0.01, gamma=0.7"``: a configuration's swept values (seed excluded)."""
    return ", ".join(f"{k}={_fmt(config[k])}" for k in sorted(config) if k != "seed") or "-"


def _trial_dirname(config: Mapping[str, Any], trial_id: str) -> str:
    scalar = (str, int, float, bool)  # not the placeholders of unresolved sample_from values
    parts = [
        f"{k}={_fmt(config[k])}"
        for k in sorted(config)
        if k != "seed" and isinstance(config[k], scalar)
    ]
    parts.append(f"seed={_fmt(config.get('seed'))}")
    slug = re.sub(r"[^A-Za-z0-9._=+-]", "-", "_".join(parts))[:150]
    return f"{slug}_{trial_id}"


def _dirname_creator(trial: Any) -> str:
    return _trial_dirname(trial.config, trial.trial_id)


def _trial_name(trial: Any) -> str:
    return f"mr_a3c_{trial.trial_id}"


def _run_trial(config: dict[str, Any], settings: dict[str, Any]) -> None:
    """The Tune trainable: one configuration, one seed, one ``deepig.Trainer``."""
    from ray import tune

    for t, (fields, source) in settings.get("user_tasks", {}).items():
        fields = dict(fields)
        datasets.register_task(
            t,
            fields.pop("dataset"),
            block=fields.pop("dataset_block"),
            order=fields.pop("dataset_order"),
            source=source,
            overwrite=True,
            **{k: v for k, v in fields.items() if k != "generator"},
        )
    options = dict(config)
    seed = int(options.pop("seed"))
    trial_args = {k: options.pop(k, settings[k]) for k in _TRIAL_KEYS}
    # The directory Tune made with _dirname_creator (from the config before sample_from
    # values were resolved): the name of the trial's own directory.
    ctx = tune.get_context()
    own = ctx.get_trial_dir()
    name = Path(own).name if own else _trial_dirname(config, ctx.get_trial_id())
    trial_dir = Path(settings["experiment_dir"]) / name
    last: list[Any] = [None]
    stopped: list[BaseException] = []

    def report(row: Mapping[str, Any]) -> None:
        key = (row["wall_seconds"], row["env_steps"])
        if key == last[0]:
            return
        last[0] = key
        # Blocks until Tune has seen the row; raises SystemExit once the scheduler has
        # stopped the trial.
        tune.report({name: row[k] for k, name in REPORTED_METRICS.items() if k in row})

    def progress(p: Mapping[str, Any]) -> bool:
        try:
            report(p["last_eval"])
        except BaseException as e:  # SystemExit: the scheduler stopped the trial
            # Returning False stops the trainer cleanly (final row, checkpoint); the
            # exception is re-raised after that, for Tune. (Raising through the C++
            # trainer instead loses the final row and checkpoint.)
            stopped.append(e)
            return False
        return True

    trainer = Trainer(
        threads=settings["threads"],
        agent_steps=settings["agent_steps"],
        seed=seed,
        eval_interval=settings["eval_interval"],
        eval_episodes=settings["eval_episodes"],
        progress=progress,
        out=trial_dir,
        **trial_args,
        **settings["fixed"],
        **options,
    )
    trainer.train()
    if stopped:
        raise stopped[0]
    report(trainer.rows[-1])  # the row at the end of the budget (after the last tick)


def _make_scheduler(scheduler: Any, agent_steps: int, grace: int, reduction_factor: float) -> Any:
    if scheduler is None or scheduler in ("fifo", "none"):
        return None
    if scheduler == "asha":
        from ray.tune.schedulers import ASHAScheduler

        return ASHAScheduler(
            time_attr="agent_steps",
            max_t=agent_steps,
            grace_period=grace,
            reduction_factor=reduction_factor,
        )
    return scheduler  # a Tune scheduler instance (tune_trainer checked the argument)


@dataclass
class TuneResults:
    """What :func:`tune_trainer` returns (and wrote under ``out``).

    Attributes:
        configurations: one dict per configuration, best first (the rows of
            ``results.csv``): the swept values, ``seeds``, ``auc_at_budget_mean/std``,
            ``auc_final_mean/std``, ``wall_seconds_mean/std``, ``agent_steps_min``,
            ``stopped_early``, ``errors`` and per seed ``auc_at_budget_seed{S}``,
            ``auc_final_seed{S}``, ``wall_seconds_seed{S}``, ``agent_steps_seed{S}``,
            ``status_seed{S}``.
        trials: one dict per trial (``trials.csv``): config, seed, status (``done``,
            ``stopped`` by the scheduler, ``error``), final values, trial directory.
        curves: trial id -> the reported learning curve as columns (``agent_steps``,
            ``auc``, ``auc_std``, ``wall_seconds``, ...).
        budget_agent_steps: the agent-step budget of the ``auc_at_budget`` columns.
        result_grid: Ray Tune's ``ResultGrid``.
        out: the study directory.
    """

    configurations: list[dict[str, Any]]
    trials: list[dict[str, Any]]
    curves: dict[str, dict[str, list[float]]]
    budget_agent_steps: int
    result_grid: Any = field(repr=False)
    out: Path

    @property
    def best(self) -> dict[str, Any]:
        """The configuration with the lowest mean AUC at the comparison budget."""
        return self.configurations[0]

    def dataframe(self) -> Any:
        """``configurations`` as a pandas DataFrame (pandas comes with Ray Tune)."""
        import pandas as pd

        return pd.DataFrame(self.configurations)


def _curve_at(curve: Mapping[str, Sequence[float]], steps: float) -> float:
    """The AUC at ``steps`` agent-steps, linearly interpolated; NaN beyond the curve."""
    xs, ys = curve.get("agent_steps", []), curve.get("auc", [])
    if not xs or steps > xs[-1] or steps < xs[0]:
        return math.nan
    return float(np.interp(steps, xs, ys))


def _stats(values: Sequence[float]) -> tuple[float, float]:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else math.nan


def _error_line(error: BaseException) -> str:
    """The last line of a trial's error (``ValueError: ...``), without terminal colours."""
    lines = [x.strip() for x in re.sub(r"\x1b\[[0-9;]*m", "", str(error)).splitlines()]
    return next((x for x in reversed(lines) if x), type(error).__name__)[:300]


def _summarise(
    result_grid: Any, agent_steps: int, budget: int, seeds: Sequence[Any]
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, dict[str, list[float]]]]:
    trials: list[dict[str, Any]] = []
    curves: dict[str, dict[str, list[float]]] = {}
    groups: dict[str, list[dict[str, Any]]] = {}
    configs: dict[str, dict[str, Any]] = {}
    for r in result_grid:
        config = dict(r.config or {})
        swept = {k: v for k, v in config.items() if k != "seed"}
        key = json.dumps(swept, sort_keys=True, default=str)
        configs[key] = swept
        df = r.metrics_dataframe
        curve: dict[str, list[float]] = {}
        if df is not None and len(df) and "agent_steps" in df:
            df = df.sort_values("agent_steps")
            curve = {c: [float(x) for x in df[c]] for c in REPORTED_METRICS.values() if c in df}
        trial_id = str(
            (r.metrics or {}).get("trial_id") or "_".join(Path(r.path).name.rsplit("_", 2)[-2:])
        )
        curves[trial_id] = curve
        reached = int(curve["agent_steps"][-1]) if curve else 0
        if r.error is not None:
            status = "error"
        elif reached < agent_steps:
            status = "stopped"
        else:
            status = "done"
        trial = {
            "trial_id": trial_id,
            "configuration": config_label(config),
            **{k: v for k, v in config.items() if k != "seed"},
            "seed": config.get("seed"),
            "status": status,
            "agent_steps": reached,
            "auc_final": curve["auc"][-1] if curve else math.nan,
            "auc_at_budget": _curve_at(curve, budget),
            "wall_seconds": curve["wall_seconds"][-1] if curve else math.nan,
            "evaluations": len(curve.get("auc", [])),
            "error": "" if r.error is None else _error_line(r.error),
            "path": str(r.path),
        }
        trials.append(trial)
        groups.setdefault(key, []).append(trial)
    rows = []
    for key, members in groups.items():
        ok = [t for t in members if t["status"] != "error"]
        row: dict[str, Any] = dict(sorted(configs[key].items()))
        row["configuration"] = members[0]["configuration"]
        row["seeds"] = len(members)
        for name in ("auc_at_budget", "auc_final", "wall_seconds"):
            row[f"{name}_mean"], row[f"{name}_std"] = _stats([t[name] for t in ok])
        row["agent_steps_min"] = min((t["agent_steps"] for t in ok), default=0)
        row["stopped_early"] = sum(t["status"] == "stopped" for t in members)
        row["errors"] = len(members) - len(ok)
        by_seed = {t["seed"]: t for t in members}
        for s in seeds:
            t = by_seed.get(s, {})
            for name in ("auc_at_budget", "auc_final", "wall_seconds", "agent_steps", "status"):
                row[f"{name}_seed{s}"] = t.get(name, math.nan if name != "status" else "")
        rows.append(row)

    def rank(row: Mapping[str, Any]) -> tuple[float, float]:
        a, f = row["auc_at_budget_mean"], row["auc_final_mean"]
        return (a if np.isfinite(a) else math.inf, f if np.isfinite(f) else math.inf)

    rows.sort(key=rank)
    return rows, trials, curves


def _write_csv(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    names: list[str] = []
    for row in rows:
        names += [k for k in row if k not in names]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=names)
        w.writeheader()
        for row in rows:
            w.writerow(
                {k: ("" if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
            )
    return path


def _pm(mean: float, std: float, digits: int = 2) -> str:
    if not np.isfinite(mean):
        return "-"
    return f"{mean:.{digits}f}" + (f" ± {std:.{digits}f}" if np.isfinite(std) else "")


def _markdown(
    rows: Sequence[Mapping[str, Any]],
    swept: Sequence[str],
    seeds: Sequence[Any],
    budget: int,
    header: str,
) -> str:
    cols = [
        "#",
        *swept,
        f"AUC @ {budget:,} agent-steps",
        "final AUC",
        "agent-steps (min)",
        "wall time",
        f"per seed: AUC @ {budget:,} / final",
        "stopped early",
    ]
    lines = [
        header,
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "---:|" * (len(cols) - 2) + "---|---:|",
    ]
    for i, r in enumerate(rows, 1):
        wall = r["wall_seconds_mean"]
        wall_text = "-" if not np.isfinite(wall) else _format_seconds(wall)
        if np.isfinite(r["wall_seconds_std"]):
            wall_text += f" ± {_format_seconds(r['wall_seconds_std'])}"
        per_seed = "; ".join(
            f"s{s}: {_pm(r[f'auc_at_budget_seed{s}'], math.nan)} / "
            f"{_pm(r[f'auc_final_seed{s}'], math.nan)}"
            + ("" if r[f"status_seed{s}"] in ("done", "") else f" ({r[f'status_seed{s}']})")
            for s in seeds
        )
        cells = [
            str(i),
            *(_fmt(r.get(k, "")) for k in swept),
            _pm(r["auc_at_budget_mean"], r["auc_at_budget_std"]),
            _pm(r["auc_final_mean"], r["auc_final_std"]),
            f"{r['agent_steps_min']:,}",
            wall_text,
            per_seed,
            f"{r['stopped_early']}/{r['seeds']}",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_study(
    results: TuneResults,
    out: PathLike,
    title: Optional[str] = None,
) -> Path:
    """Held-out AUC against agent-steps for every trial, one colour per configuration.

    Thin lines are the seeds (an ``x`` marks a trial the scheduler stopped), the thick
    line is the mean over the seeds where all of them have data, with their min-max
    spread as a band; the dashed line is the comparison budget.
    """

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    by_config: dict[str, list[dict[str, Any]]] = {}
    for t in results.trials:
        by_config.setdefault(t["configuration"], []).append(t)
    order = [r["configuration"] for r in results.configurations]
    for i, label in enumerate(order):
        color = f"C{i % 10}"
        members = [t for t in by_config.get(label, []) if results.curves.get(t["trial_id"])]
        curves = [results.curves[t["trial_id"]] for t in members]
        for t, c in zip(members, curves):
            ax.plot(c["agent_steps"], c["auc"], color=color, lw=0.8, alpha=0.35)
            if t["status"] == "stopped":
                ax.plot(c["agent_steps"][-1], c["auc"][-1], "x", color=color, ms=6)
        if not curves:
            continue
        end = min(c["agent_steps"][-1] for c in curves)
        xs = np.unique(np.concatenate([c["agent_steps"] for c in curves]))
        xs = xs[xs <= end]
        ys = np.array([np.interp(xs, c["agent_steps"], c["auc"]) for c in curves])
        row = next(r for r in results.configurations if r["configuration"] == label)
        ax.plot(
            xs,
            ys.mean(axis=0),
            color=color,
            lw=2,
            label=f"{label} ({_pm(row['auc_final_mean'], math.nan, 1)})",
        )
        if len(curves) > 1:
            ax.fill_between(xs, ys.min(axis=0), ys.max(axis=0), color=color, alpha=0.15)
    ax.axvline(
        results.budget_agent_steps,
        color="0.4",
        ls="--",
        lw=1,
        label=f"table's budget ({results.budget_agent_steps:,})",
    )
    ax.set_xlabel("agent-steps")
    ax.set_ylabel("AUC of NRMSE (held-out seeds)")
    ax.set_title(title or "Hyperparameter study: held-out AUC (lower is better)")
    ax.grid(alpha=0.3)
    ax.legend(
        fontsize=7 if len(order) > 4 else None, title="final AUC, mean over seeds", title_fontsize=7
    )
    fig.tight_layout()
    return _save(fig, out)


def tune_trainer(
    search_space: Mapping[str, Any],
    *,
    task: str = "boxes",
    robots: int = 1,
    agent_steps: int,
    seeds: Sequence[int] = (0, 1),
    threads: int = 2,
    units: int = 8,
    eval_interval: float = 30.0,
    eval_episodes: int = 50,
    scheduler: Any = "asha",
    grace_agent_steps: Optional[int] = None,
    reduction_factor: float = 4,
    compare_agent_steps: Optional[int] = None,
    num_samples: int = 1,
    address: Optional[str] = None,
    max_concurrent: Optional[int] = None,
    out: PathLike,
    name: str = "tune",
    verbose: int = 1,
    **fixed_options: Any,
) -> TuneResults:
    """Runs a hyperparameter study of the MR-A3C trainer on Ray Tune.

    Every configuration of ``search_space`` is trained once per seed (the seed is a
    ``tune.grid_search`` over ``seeds``), each trial a :class:`deepig.Trainer` with a
    budget of ``agent_steps`` that reports every new learning-curve row to Tune as the
    metric ``auc`` (the held-out greedy AUC, mode ``min``) with ``agent_steps``,
    ``wall_seconds``, ``updates``, ``entropy``, ``value_loss``, ``grad_norm``, ...
    (:data:`REPORTED_METRICS`).

    Args:
        search_space: a Ray Tune param space over Trainer options and config fields
            (``{"entropy_coef": tune.grid_search([0.01, 0.001]), "lr": tune.loguniform(
            1e-5, 1e-3)}``; constants allowed). ``task``, ``robots`` and ``units`` may be
            swept too.
        task, robots, threads, units, eval_interval, eval_episodes: as for
            :class:`deepig.Trainer` (every trial uses ``threads`` CPUs).
        agent_steps: the budget of a trial (and ASHA's ``max_t``).
        seeds: the training seeds of every configuration.
        scheduler: ``"asha"`` (ASHA on the agent-step count), ``"fifo"``/None (every
            trial runs its whole budget), or a Tune scheduler instance.
        grace_agent_steps: ASHA's grace period (first rung), default ``agent_steps // 4``.
        reduction_factor: ASHA's reduction factor: at each rung only the best
            ``1 / reduction_factor`` of the trials seen so far go on.
        compare_agent_steps: the budget of the table's "AUC at budget" columns, default
            the grace period with ASHA (every trial gets there), else ``agent_steps``.
        num_samples: Tune's ``num_samples`` (for random search; the seeds of one sample
            share its sampled values).
        address: None: a local Ray instance and one trial at a time; ``"auto"`` or
            ``"ray://HOST:10001"``: that cluster, as many trials as its CPUs allow (give
            an ``out`` on a shared filesystem for the per-trial files).
        max_concurrent: overrides the number of concurrent trials.
        out: the study directory: ``results.csv``, ``results.md``, ``trials.csv``,
            ``curves.png``, and ``out/name/<trial>/`` per trial (``learning_curve.csv``,
            ``checkpoint.ckpt``, ``config.json``, Tune's ``progress.csv`` and TensorBoard
            events).
        name: the Tune experiment name (a directory under ``out``).
        verbose: Tune's console verbosity (0 silent, 1 status tables, 2 every result).
        **fixed_options: Trainer options and config fields every trial uses
            (``view="egocentric"``, ``rows=8``, ``checkpoint_minutes=1``...).

    Returns:
        :class:`TuneResults` (configurations best first). RuntimeError when every
        trial failed; ValueError for an unknown key or an invalid value before any
        trial starts.
    """
    if not isinstance(search_space, Mapping):
        raise TypeError(
            "search_space must be a mapping of Trainer options / config fields to values or "
            f"Tune distributions, got {type(search_space).__name__}"
        )
    agent_steps = check_int("agent_steps", agent_steps, 1, 2**62)
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, Sequence):
        raise TypeError(f"seeds must be a list of ints, got {type(seeds).__name__} ({seeds!r})")
    if not seeds:
        raise ValueError("seeds must name at least one seed")
    seeds = [check_seed("seeds[]", s) for s in seeds]
    eval_episodes = check_int("eval_episodes", eval_episodes, 1, MAX_EVAL_EPISODES)
    eval_interval = check_float("eval_interval", eval_interval, 0.0, 1e9, lo_open=True)
    num_samples = check_int("num_samples", num_samples, 1, 2**31 - 1)
    verbose = check_int("verbose", verbose, 0, 3)
    reduction_factor = check_float("reduction_factor", reduction_factor, 1.0, 1e6, lo_open=True)
    if max_concurrent is not None:
        max_concurrent = check_int("max_concurrent", max_concurrent, 1, 2**31 - 1)
    if address is not None and not isinstance(address, str):
        raise TypeError(f"address must be None, 'auto' or 'ray://HOST:PORT', got {address!r}")
    if not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a str or Path, got {type(out).__name__}")
    if not isinstance(name, str) or not name or "/" in name or name in (".", ".."):
        raise ValueError(
            f"name must be a directory name (a non-empty str without '/'), got {name!r}"
        )
    if isinstance(scheduler, str) and scheduler not in ("asha", "fifo", "none"):
        raise ValueError(
            f"scheduler must be 'asha', 'fifo', None or a Tune scheduler, got {scheduler!r}"
        )
    if not (
        scheduler is None or isinstance(scheduler, str) or hasattr(scheduler, "on_trial_result")
    ):
        raise TypeError(
            f"scheduler must be 'asha', 'fifo', None or a Tune scheduler, got {scheduler!r}"
        )
    grace = (
        check_int("grace_agent_steps", grace_agent_steps, 1, agent_steps)
        if grace_agent_steps is not None
        else max(agent_steps // 4, 1)
    )
    if compare_agent_steps is not None:
        compare_agent_steps = check_int("compare_agent_steps", compare_agent_steps, 1, agent_steps)
    asha = scheduler == "asha"
    budget = int(compare_agent_steps or (grace if asha else agent_steps))
    search_space = dict(search_space)
    _validate(
        search_space, fixed_options, dict(task=task, robots=robots, threads=threads, units=units)
    )

    ray = _require_ray()
    from ray import tune
    from ray.tune.search.basic_variant import BasicVariantGenerator

    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    settings = dict(
        task=task,
        robots=robots,
        units=units,
        threads=threads,
        agent_steps=int(agent_steps),
        eval_interval=float(eval_interval),
        eval_episodes=int(eval_episodes),
        fixed=dict(fixed_options),
        experiment_dir=str(out / name),
        # Tasks of deepig.datasets.register_task live in this process only: the trials
        # (other processes, other machines) register them again from these fields.
        user_tasks={
            t: (dict(datasets.TASKS[t]), datasets.SOURCES.get(t))
            for t in {task, *(_candidates(search_space.get("task")) or [])}
            if isinstance(t, str) and t in datasets.TASKS and t not in datasets.BUILTIN_TASKS
        },
    )
    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=max(os.cpu_count() or 1, threads), include_dashboard=False)
        else:
            ray.init(address=address)
    if max_concurrent is None and address is None:
        max_concurrent = 1
    try:
        trainable = tune.with_resources(
            tune.with_parameters(_run_trial, settings=settings), {"cpu": threads}
        )
        tuner = tune.Tuner(
            trainable,
            param_space={**search_space, "seed": tune.grid_search(list(seeds))},
            tune_config=tune.TuneConfig(
                metric="auc",
                mode="min",
                scheduler=_make_scheduler(scheduler, int(agent_steps), grace, reduction_factor),
                search_alg=BasicVariantGenerator(
                    max_concurrent=max_concurrent or 0, constant_grid_search=True
                ),
                num_samples=num_samples,
                trial_dirname_creator=_dirname_creator,
                trial_name_creator=_trial_name,
            ),
            run_config=tune.RunConfig(name=name, storage_path=str(out), verbose=verbose),
        )
        grid = tuner.fit()
    finally:
        if started:
            ray.shutdown()

    configurations, trials, curves = _summarise(grid, int(agent_steps), budget, list(seeds))
    results = TuneResults(configurations, trials, curves, budget, grid, out)
    swept = sorted({k for r in configurations for k in r if k in search_space})
    _write_csv(configurations, out / "results.csv")
    _write_csv(trials, out / "trials.csv")
    sched = (
        f"ASHA on agent-steps (grace {grace:,}, reduction factor {reduction_factor:g})"
        if asha
        else f"scheduler {scheduler}"
    )
    fixed_text = ", ".join(f"{k}={_fmt(v)}" for k, v in sorted(fixed_options.items()))
    preset = getattr(sys.modules["deepig.train"], "DEFAULT_PRESET", None)
    if preset and "preset" not in fixed_options and "preset" not in search_space:
        fixed_text = ", ".join(filter(None, [fixed_text, f"preset={preset} (the default)"]))
    header = (
        f"# Hyperparameter study `{name}`\n\n"
        f"MR-A3C on `{task}`, N={robots}, {threads} threads x {units} units, "
        f"{agent_steps:,} agent-steps per trial, seeds {', '.join(map(str, seeds))}; "
        f"{sched}. Fixed options: {fixed_text or 'none'}.\n"
        f"AUC: mean greedy AUC of NRMSE on {eval_episodes} held-out episodes (lower is "
        f"better); mean ± sample std over the seeds; 'final' is each trial's last "
        f"evaluation (where the scheduler stopped it, if it did). Best first."
    )
    (out / "results.md").write_text(_markdown(configurations, swept, list(seeds), budget, header))
    if any(curves.values()):
        plot_study(
            results,
            out / "curves.png",
            title=f"Tune: MR-A3C on {task}, N={robots}, {len(configurations)} configs "
            f"x {len(seeds)} seeds",
        )
    if all(t["status"] == "error" for t in trials):
        first = next((t["error"] for t in trials if t["error"]), "unknown error")
        raise RuntimeError(f"every trial failed (see {out / name}); first error: {first}")
    return results


# ----------------------------------------------------------------------------------
# deepig tune


def parse_value(key: str, text: str) -> Any:
    """A command-line value for ``key``, typed as the Trainer option or config field is."""
    kind = _key_type(key)
    if kind is object:  # an option without a known default: the most specific reading
        for guess in (int, float):
            try:
                return guess(text)
            except ValueError:
                pass
        return text
    if kind is bool:
        low = text.strip().lower()
        if low not in ("true", "false", "1", "0", "yes", "no"):
            raise ValueError(f"{key}: expected true or false, got {text!r}")
        return low in ("true", "1", "yes")
    try:
        return kind(text)
    except ValueError:
        raise ValueError(f"{key}: expected {kind.__name__}, got {text!r}") from None


def parse_assignments(items: Sequence[str], grid: bool) -> dict[str, Any]:
    """``["gamma=0.7,0.95"]`` -> ``{"gamma": tune.grid_search([0.7, 0.95])}`` (``grid``),
    ``["view=egocentric"]`` -> ``{"view": "egocentric"}``."""
    if isinstance(items, (str, bytes)) or not isinstance(items, Sequence):
        raise TypeError(f"items must be a list of 'KEY=VALUE' strings, got {items!r}")
    result: dict[str, Any] = {}
    for item in items:
        if not isinstance(item, str):
            raise TypeError(f"items: expected a 'KEY=VALUE' string, got {item!r}")
        key, sep, text = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key or not text:
            raise ValueError(f"expected KEY=VALUE{',VALUE...' if grid else ''}, got {item!r}")
        if grid:
            values = [parse_value(key, t) for t in text.split(",") if t.strip()]
            result[key] = {"grid_search": values}  # what tune.grid_search(values) returns
        else:
            result[key] = parse_value(key, text)
    return result


def add_tune_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Adds the ``tune`` command to the ``deepig`` command's subparsers; returns it."""

    t = subparsers.add_parser(
        "tune",
        help="hyperparameter study of MR-A3C on Ray Tune (ASHA early stopping)",
        description="Trains every configuration of --grid once per seed on Ray Tune and "
        "writes results.csv, results.md, trials.csv and curves.png to --out.",
    )
    t.add_argument(
        "--grid",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=V1,V2",
        help="a swept Trainer option or config field (all combinations)",
    )
    t.add_argument(
        "--set",
        nargs="+",
        action="extend",
        default=[],
        metavar="KEY=V",
        help="a fixed Trainer option or config field of every trial",
    )
    t.add_argument("--task", default="boxes", choices=list(TASKS))
    t.add_argument("--robots", type=int, default=1)
    t.add_argument("--agent-steps", type=int, required=True, help="budget of each trial")
    t.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    t.add_argument("--out", type=Path, required=True)
    t.add_argument("--name", default="tune", help="Tune experiment name (under --out)")
    t.add_argument("--threads", type=int, default=2, help="threads (CPUs) per trial")
    t.add_argument("--units", type=int, default=8, help="basic units per thread")
    t.add_argument("--eval-interval", type=float, default=30.0, help="seconds between rows")
    t.add_argument("--eval-episodes", type=int, default=50)
    t.add_argument("--scheduler", choices=["asha", "fifo"], default="asha")
    t.add_argument(
        "--grace-agent-steps",
        type=int,
        default=None,
        help="ASHA's first rung (default: a quarter of --agent-steps)",
    )
    t.add_argument("--reduction-factor", type=float, default=4)
    t.add_argument(
        "--compare-agent-steps",
        type=int,
        default=None,
        help="budget of the table's 'AUC @' column (default: the grace period)",
    )
    t.add_argument(
        "--address",
        default=None,
        help="a Ray cluster (auto, ray://HOST:10001); default: local, one trial at a time",
    )
    t.add_argument("--max-concurrent", type=int, default=None)
    t.add_argument("--verbose", type=int, default=1, choices=[0, 1, 2])
    return t


def cli_tune(args: argparse.Namespace) -> int:
    """``deepig tune ...``: runs :func:`tune_trainer` and prints the results table."""
    try:
        space = parse_assignments(args.grid, grid=True)
        fixed = parse_assignments(args.set, grid=False)
        results = tune_trainer(
            space,
            task=args.task,
            robots=args.robots,
            agent_steps=args.agent_steps,
            seeds=tuple(args.seeds),
            threads=args.threads,
            units=args.units,
            eval_interval=args.eval_interval,
            eval_episodes=args.eval_episodes,
            scheduler=args.scheduler,
            grace_agent_steps=args.grace_agent_steps,
            reduction_factor=args.reduction_factor,
            compare_agent_steps=args.compare_agent_steps,
            address=args.address,
            max_concurrent=args.max_concurrent,
            out=args.out,
            name=args.name,
            verbose=args.verbose,
            **fixed,
        )
    except (ValueError, RuntimeError) as e:
        print(f"deepig tune: {e}", file=sys.stderr)
        return 1
    except TypeError as e:  # e.g. --set robots=2 (a named argument: use --robots)
        print(f"deepig tune: {e}", file=sys.stderr)
        return 1
    print((results.out / "results.md").read_text())
    print(
        f"wrote {results.out}/results.csv, results.md, trials.csv, curves.png and "
        f"{results.out / args.name}/<trial>/learning_curve.csv"
    )
    return 0
