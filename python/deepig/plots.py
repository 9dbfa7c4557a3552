"""Figures from the library's own results (matplotlib, headless-safe)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from deepig._checks import check_bool, check_int
from deepig.curves import (
    CURVE_AXES,
    PathLike,
    _check_mapping,
    _check_out,
    _check_references,
    _check_title,
    _check_x,
    _pyplot,
    _read_curve,
    _save,
    plot_learning_curves,
)
from deepig.evaluate import Evaluation, record_episode
from deepig.video import save_gif, save_video

__all__ = [
    "CURVE_AXES",
    "plot_auc_bars",
    "plot_auc_vs_time",
    "plot_entropy",
    "plot_episode",
    "plot_learning_curves",
    "plot_nrmse",
    "plot_seed_spread",
    "plot_training_stats",
    "record_episode",
]

#: The most interpolation points plot_seed_spread draws per run.
MAX_POINTS = 100_000
#: Suffixes plot_episode writes an animation to.
ANIMATION_SUFFIXES = (".gif", ".avi", ".mp4")


def _check_evaluation(evaluation: Any, methods: Any) -> list[str]:
    """The method names to draw from a :class:`deepig.Evaluation`."""
    if not isinstance(evaluation, Evaluation):
        raise TypeError(f"evaluation must be a deepig.Evaluation, got {type(evaluation).__name__}")
    if methods is None:
        return list(evaluation.names)
    if isinstance(methods, (str, bytes)) or not isinstance(methods, Sequence):
        raise TypeError(f"methods must be a list of method names, got {methods!r}")
    for m in methods:
        if not isinstance(m, str) or m not in evaluation.names:
            raise ValueError(
                f"methods: {m!r} is not a method of this evaluation ({', '.join(evaluation.names)})"
            )
    return list(methods)


def plot_seed_spread(
    runs: Mapping[str, Sequence[PathLike]],
    out: PathLike,
    references: Optional[Mapping[str, float]] = None,
    title: str = "Learning curves over seeds",
    x: str = "env_steps",
    points: int = 60,
) -> Path:
    """Several runs per label (e.g. one per seed): the mean over runs of the held-out AUC
    as a line, the runs' min-max as a band, each run as a thin line.

    The runs' curves are interpolated onto a common grid of ``x`` (agent-steps, or
    ``x="wall_seconds"`` for wall time in minutes) up to the shortest run's end.
    """
    _check_mapping(runs, "runs", "labels to lists of learning-curve CSV paths")
    x, out, references = _check_x(x), _check_out(out), _check_references(references)
    points = check_int("points", points, 2, MAX_POINTS)
    _check_title(title)
    read: dict[str, list[dict[str, list[float]]]] = {}
    for label, paths in runs.items():
        if isinstance(paths, (str, bytes, Path)) or not isinstance(paths, Sequence):
            raise TypeError(f"runs[{label!r}] must be a list of learning-curve CSV paths")
        read[label] = [_read_curve(p, f"runs[{label!r}][{j}]") for j, p in enumerate(paths)]
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, (label, curves) in enumerate(read.items()):
        curves = [c for c in curves if c and len(c[x]) > 1]
        if not curves:
            continue
        scale = 1 / 60 if x == "wall_seconds" else 1.0
        end = min(c[x][-1] for c in curves) * scale
        grid = np.linspace(0, end, points)
        ys = np.array([np.interp(grid, np.array(c[x]) * scale, c["mean_auc"]) for c in curves])
        colour = f"C{i}"
        for y in ys:
            ax.plot(grid, y, color=colour, lw=0.6, alpha=0.5)
        ax.plot(grid, ys.mean(0), color=colour, lw=2, label=f"{label} ({len(curves)} runs)")
        ax.fill_between(grid, ys.min(0), ys.max(0), color=colour, alpha=0.15)
    for j, (label, value) in enumerate(references.items()):
        ax.axhline(value, ls="--", color=f"C{len(runs) + j}", label=label)
    ax.set_xlabel("wall time (min)" if x == "wall_seconds" else "agent-steps")
    ax.set_ylabel("AUC of NRMSE (held-out seeds)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, out)


#: The training statistics of a curve row that :func:`plot_training_stats` draws.
TRAINING_STATS = (
    "mean_auc",
    "entropy",
    "policy_loss",
    "value_loss",
    "value_error",
    "grad_norm",
    "mean_reward",
    "steps_per_second",
)

#: Drawn as well when a curve has them (several robots: the training collision rate and
#: the probability the policy puts on unsafe moves, docs/training.md "Learned avoidance").
TEAM_STATS = ("train_collision_rate", "unsafe_mass")

#: Drawn as well when a curve trained with a teacher (docs/training.md, "Learning from a
#: teacher"): the probability the policy puts on the teacher's move.
TEACHER_STATS = ("teacher_prob",)


def plot_training_stats(
    curves: Mapping[str, PathLike], out: PathLike, title: str = "Training statistics"
) -> Path:
    """One panel per training statistic (held-out AUC, policy entropy, losses, value
    error, gradient norm, reward, agent-steps/s; with curves that have them, the
    training collision rate and the unsafe mass, and the probability on a teacher's
    move) against agent-steps, one line per run."""
    _check_mapping(curves, "curves", "labels to learning-curve CSV paths")
    out = _check_out(out)
    _check_title(title)
    read = {label: _read_curve(path, f"curves[{label!r}]") for label, path in curves.items()}
    # The team panels only for curves that have the column and saw other robots (with one
    # robot both statistics are 0 throughout).
    team = any(
        c
        and "unsafe_mass" in c
        and any(v > 0 for v in c["unsafe_mass"] + c["train_collision_rate"])
        for c in read.values()
    )
    taught = any(c and any(v > 0 for v in c.get("teacher_prob", [])) for c in read.values())
    keys = TRAINING_STATS + (TEAM_STATS if team else ()) + (TEACHER_STATS if taught else ())
    cols = (len(keys) + 1) // 2
    plt = _pyplot()
    fig, axes = plt.subplots(2, cols, figsize=(3.5 * cols, 6))
    for i, (label, c) in enumerate(read.items()):
        if not c or "entropy" not in c:
            continue
        xs = np.array(c["env_steps"][1:])
        for ax, key in zip(axes.flat, keys):
            if key in c:  # one colour per run, also where a run lacks a column
                ax.plot(xs, c[key][1:], label=label, lw=1, color=f"C{i % 10}")
    for ax, key in zip(axes.flat, keys):
        ax.set_title(key, fontsize=9)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(keys) :]:  # an odd number of panels leaves one empty
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out)


def plot_nrmse(
    evaluation: Any,
    out: PathLike,
    methods: Optional[Sequence[str]] = None,
    title: Optional[str] = None,
    band: bool = True,
) -> Path:
    """NRMSE against time, mean ± 1 standard deviation per method (paper Figs. 6c-d,
    7a-b, 8b, 9b), from a :class:`deepig.Evaluation`."""
    names, out = _check_evaluation(evaluation, methods), _check_out(out)
    _check_title(title)
    band = check_bool("band", band)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, name in enumerate(names):
        m = evaluation[name]
        mean, std = m.nrmse_mean, m.nrmse_std
        t = np.arange(mean.shape[0])
        ax.plot(t, mean, color=f"C{i}", label=f"{name} (AUC {m.auc_mean:.1f})")
        if band:
            ax.fill_between(t, mean - std, mean + std, color=f"C{i}", alpha=0.15)
    ax.set_xlabel("time step t")
    ax.set_ylabel("NRMSE $e_t$")
    ax.set_ylim(bottom=0)
    ax.set_title(title or _title(evaluation))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_entropy(
    evaluation: Any,
    out: PathLike,
    methods: Optional[Sequence[str]] = None,
    title: Optional[str] = None,
) -> Path:
    """GP posterior entropy against time, mean ± 1 std per method (paper Fig. 7c).

    ValueError when the evaluation recorded no entropy (``evaluate(..., entropy=True)``).
    """
    out = _check_out(out)
    _check_title(title)
    names = [n for n in _check_evaluation(evaluation, methods) if evaluation[n].entropy is not None]
    if not names:
        raise ValueError("evaluation: no method has an entropy curve; use entropy=True")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, name in enumerate(names):
        m = evaluation[name]
        mean, std = m.entropy_mean, m.entropy_std
        t = np.arange(mean.shape[0])
        ax.plot(t, mean, color=f"C{i}", label=name)
        ax.fill_between(t, mean - std, mean + std, color=f"C{i}", alpha=0.15)
    ax.set_xlabel("time step t")
    ax.set_ylabel("GP posterior entropy (nats)")
    ax.set_title(title or _title(evaluation, "posterior entropy"))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_auc_bars(evaluation: Any, out: PathLike, title: Optional[str] = None) -> Path:
    """Mean AUC with 95% confidence intervals, one bar per method."""
    names, out = _check_evaluation(evaluation, None), _check_out(out)
    _check_title(title)
    plt = _pyplot()
    means = [evaluation[n].auc_mean for n in names]
    lo = [evaluation[n].auc_mean - evaluation[n].auc_ci95[0] for n in names]
    fig, ax = plt.subplots(figsize=(max(4.0, 1.1 * len(names) + 1.5), 3.6))
    ax.bar(names, means, yerr=lo, capsize=4, color=[f"C{i}" for i in range(len(names))])
    for i, v in enumerate(means):
        ax.text(i, v, f"{v:.1f}", ha="center", va="bottom", fontsize=8)
    ax.set_ylabel("AUC of NRMSE (lower is better)")
    ax.set_title(title or _title(evaluation))
    ax.tick_params(axis="x", rotation=20)
    fig.tight_layout()
    return _save(fig, out)


def _title(evaluation: Any, what: str = "NRMSE") -> str:
    return f"{what}: {evaluation.task}, N={evaluation.robots}, {evaluation.episodes} episodes"


def plot_episode(
    method: Any,
    out: PathLike,
    seed: int = 0,
    task: str = "boxes",
    robots: int = 1,
    animation: Optional[PathLike] = None,
    **config: Any,
) -> Path:
    """One episode as a picture: ground truth, the final estimate, and the robots' paths
    over the truth; with ``animation`` (``.gif``, or a video suffix) also every step."""
    out = _check_out(out)
    if animation is not None:
        anim = _check_out(animation, "animation", figure=False)
        if anim.suffix.lower() not in ANIMATION_SUFFIXES:
            raise ValueError(
                f"animation must end in {', '.join(ANIMATION_SUFFIXES)}, got {str(anim)!r}"
            )
    world, frames = record_episode(method, seed, task, robots, **config)
    cfg = world.config
    truth = np.asarray(world.field)
    estimate = np.asarray(world.estimate).reshape(cfg.rows, cfg.cols)
    hist = np.asarray(world.position_history).reshape(-1, cfg.num_robots, 2)
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), constrained_layout=True)
    vmin, vmax = min(truth.min(), cfg.phi), max(truth.max(), 0.0)
    for ax, img, name in zip(axes, (truth, estimate, truth), ("ground truth", "estimate", "")):
        im = ax.imshow(img, cmap="viridis", vmin=vmin, vmax=vmax, origin="upper")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(name, fontsize=10)
    axes[1].set_title(f"estimate, t={world.t}, NRMSE {world.nrmse:.3f}", fontsize=10)
    for m in range(cfg.num_robots):
        ys, xs = hist[:, m, 0], hist[:, m, 1]
        axes[2].plot(xs, ys, "-", color=f"C{m + 1}", lw=1.5, alpha=0.9)
        axes[2].plot(xs[0], ys[0], "o", color=f"C{m + 1}", ms=7)
        axes[2].plot(xs[-1], ys[-1], "s", color=f"C{m + 1}", ms=7)
    axes[2].set_title(f"paths (o start, s end), AUC {world.auc:.1f}", fontsize=10)
    fig.colorbar(im, ax=axes, shrink=0.8)
    if animation is not None:
        (save_gif if anim.suffix == ".gif" else save_video)(frames, anim, fps=10)
    return _save(fig, out)


def plot_auc_vs_time(
    curves: Mapping[str, Mapping[str, Sequence[float]]],
    out: PathLike,
    references: Optional[Mapping[str, float]] = None,
    title: str = "AUC on held-out seeds against training wall time",
) -> Path:
    """Greedy evaluation AUC (lower is better) against training wall time, one line per learner.

    ``curves`` maps a learner's name to columns ``wall_seconds`` and ``mean_auc`` (and
    optionally ``std_auc``, drawn as a band); ``references`` draws horizontal lines (e.g.
    the meander's AUC on the same seeds). Writes ``out`` (PNG) and returns its path.
    """
    _check_mapping(curves, "curves", "learner names to columns")
    if not curves:
        raise ValueError("curves must name at least one learner")
    out, references = _check_out(out), _check_references(references)
    _check_title(title)
    for name, cols in curves.items():
        if not isinstance(cols, Mapping):
            raise TypeError(f"curves[{name!r}] must be a mapping of column names to values")
        for key in ("wall_seconds", "mean_auc"):
            if key not in cols:
                raise ValueError(f"curves[{name!r}] has no {key!r} column")
        lengths = set()
        for key in ("wall_seconds", "mean_auc", "std_auc"):
            if key in cols:
                try:
                    col = np.asarray(cols[key], float)
                except (TypeError, ValueError):
                    raise TypeError(f"curves[{name!r}][{key!r}] must be numbers") from None
                if col.ndim != 1 or not np.isfinite(col).all():
                    raise ValueError(f"curves[{name!r}][{key!r}] must be finite numbers, 1-D")
                lengths.add(col.shape[0])
        if len(lengths) > 1:
            raise ValueError(f"curves[{name!r}]: the columns differ in length")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for name, cols in curves.items():
        t = np.asarray(cols["wall_seconds"], float) / 60.0
        auc = np.asarray(cols["mean_auc"], float)
        (line,) = ax.plot(t, auc, marker="o", markersize=3, label=name)
        if "std_auc" in cols:
            std = np.asarray(cols["std_auc"], float)
            ax.fill_between(t, auc - std, auc + std, color=line.get_color(), alpha=0.15)
    for i, (name, value) in enumerate(references.items()):
        color = f"C{len(curves) + i}"
        label = f"{name} ({value:.1f})"
        ax.axhline(value, color=color, linestyle="--", linewidth=1, label=label)
    ax.set_xlabel("training wall time [min] (evaluation excluded)")
    ax.set_ylabel("AUC = sum of NRMSE over the episode (lower is better)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)
