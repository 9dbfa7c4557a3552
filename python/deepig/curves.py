"""Learning curves: the trainers' CSV, its reader, and its figure.

Both trainers (:class:`deepig.Trainer`, :class:`deepig.distributed.DistributedTrainer`)
write ``learning_curve.csv`` (one row per held-out evaluation, columns in
docs/training.md) and, at the end of a run, ``learning_curve.png`` from
:func:`plot_learning_curves`. The figure helpers here (``_pyplot``, ``_save``, the
argument checks) are the base of :mod:`deepig.plots` too; matplotlib (the ``plot``
extra) is imported only when a figure is drawn.
"""

from __future__ import annotations

import csv
import warnings
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np

PathLike = Union[str, Path]

#: The x axes of the learning-curve plots.
CURVE_AXES = ("wall_seconds", "env_steps")


def read_learning_curve(path: Union[str, Path]) -> dict[str, list[float]]:
    """The trainer's CSV as columns (an empty file: no columns).

    TypeError for a path of the wrong kind; ValueError naming the file when it is missing,
    a directory, or not a learning-curve CSV (a header row, then rows of numbers).
    """
    if not isinstance(path, (str, Path)):
        raise TypeError(f"path must be a str or Path, got {type(path).__name__}")
    if not Path(path).is_file():
        raise ValueError(f"no learning-curve CSV at {str(path)!r}")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
        return {k: [float(r[k]) for r in rows] for k in (rows[0] if rows else {})}
    except (OSError, UnicodeDecodeError, ValueError, TypeError, csv.Error):
        raise ValueError(
            f"{str(path)!r} is not a learning-curve CSV (a header row, then rows of numbers)"
        ) from None


def _check_out(out: Any, name: str = "out", figure: bool = True) -> Path:
    """``out``: a str or Path that is not a directory. For a ``figure``, matplotlib picks
    the format from the suffix (refusing unknown ones with a ValueError) and writes a PNG
    without one, so ``.png`` is added here and the path returned is the file written."""
    if not isinstance(out, (str, Path)):
        raise TypeError(f"{name} must be a str or a pathlib.Path, got {type(out).__name__}")
    path = Path(out)
    if path.is_dir():
        raise ValueError(f"{name} {str(path)!r} is a directory; give a file name such as x.png")
    if not path.suffix and figure:
        path = path.with_name(path.name + ".png")
        if path.is_dir():
            raise ValueError(f"{name} {str(path)!r} is a directory")
    return path


def _check_title(title: Any, name: str = "title") -> None:
    if title is not None and not isinstance(title, str):
        raise TypeError(f"{name} must be a str or None, got {type(title).__name__}")


def _check_x(x: Any) -> str:
    if not isinstance(x, str) or x not in CURVE_AXES:
        raise ValueError(f"x must be one of {', '.join(map(repr, CURVE_AXES))}, got {x!r}")
    return x


def _check_mapping(value: Any, name: str, what: str) -> Mapping[Any, Any]:
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a mapping of {what}, got {type(value).__name__}")
    for label in value:
        if not isinstance(label, str):
            raise TypeError(f"{name}: labels must be str, got {type(label).__name__} ({label!r})")
    return value


def _check_references(references: Any) -> Mapping[str, float]:
    """None or label -> a finite AUC."""
    if references is None:
        return {}
    _check_mapping(references, "references", "labels to AUC values")
    for label, value in references.items():
        if isinstance(value, (bool, str)) or not isinstance(value, (int, float, np.number)):
            raise TypeError(f"references[{label!r}] must be a number, got {value!r}")
        if not np.isfinite(float(value)):
            raise ValueError(f"references[{label!r}] must be finite, got {value!r}")
    return references


def _read_curve(path: Any, name: str) -> dict[str, list[float]]:
    """A trainer learning-curve CSV, with errors that name the entry and the file."""
    try:
        curve = read_learning_curve(path)
    except (TypeError, ValueError) as e:
        raise type(e)(f"{name}: {e}") from None
    if curve and not {"env_steps", "wall_seconds", "mean_auc", "std_auc"} <= set(curve):
        raise ValueError(
            f"{name}: {str(path)!r} is not a learning-curve CSV (it lacks the columns "
            "env_steps, wall_seconds, mean_auc, std_auc)"
        )
    return curve


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: PathLike) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    _pyplot().close(fig)
    return out


def plot_learning_curves(
    curves: Mapping[str, PathLike],
    out: PathLike,
    references: Optional[Mapping[str, float]] = None,
    title: str = "Learning curve",
    x: str = "wall_seconds",
) -> Path:
    """Mean evaluation AUC against wall time (or ``x="env_steps"``), one line per CSV.

    ``references`` draws horizontal lines (e.g. the meander's AUC on the same seeds).
    """
    _check_mapping(curves, "curves", "labels to learning-curve CSV paths")
    x, out, references = _check_x(x), _check_out(out), _check_references(references)
    _check_title(title)
    read = {label: _read_curve(path, f"curves[{label!r}]") for label, path in curves.items()}
    plt = _pyplot()

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for label, c in read.items():
        if not c:
            continue
        xs = [v / 60 for v in c[x]] if x == "wall_seconds" else c[x]
        mean, std = c["mean_auc"], c["std_auc"]
        ax.plot(xs, mean, label=label)
        ax.fill_between(
            xs, [m - s for m, s in zip(mean, std)], [m + s for m, s in zip(mean, std)], alpha=0.2
        )
    for i, (label, value) in enumerate(references.items()):
        ax.axhline(value, ls="--", color=f"C{i + 3}", label=label)
    ax.set_xlabel("wall time (min)" if x == "wall_seconds" else "agent-steps")
    ax.set_ylabel("AUC of NRMSE (held-out seeds)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_run_curve(curve: Path, label: str, title: str, stacklevel: int = 3) -> None:
    """A trainer's end-of-run ``learning_curve.png`` beside its CSV ``curve``. Optional
    (matplotlib is the ``plot`` extra): a failure warns and never replaces the
    training's own outcome (docs/training.md)."""
    try:
        plot_learning_curves({label: curve}, curve.with_suffix(".png"), title=title)
    except Exception as e:  # noqa: BLE001 - ImportError, a backend error, a full disk
        warnings.warn(
            f"{curve.with_suffix('.png').name} not written ({type(e).__name__}: {e}); the "
            f"curve is in {curve}",
            stacklevel=stacklevel,
        )
