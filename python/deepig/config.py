"""Environment configuration: keyword arguments to a validated C++ ``Config``."""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from deepig import _core
from deepig._checks import INT32_MAX, UINT64_MAX
from deepig.gp import DEFAULT_FIT_SEED, Hyperparameters, fit, sample_config_fields

#: Every configurable field, with its default (the behaviour spec's defaults): the C++
#: field table (``Config::Fields()``, docs/architecture.md) plus the dataset rasters.
CONFIG_FIELDS: dict[str, Any] = {
    **{name: getattr(_core.Config(), name) for name, _ in _core.config_fields()},
    "dataset": None,
}


def make_config(**kwargs: Any) -> _core.Config:
    """Builds and validates a :class:`deepig.Config` from keyword arguments.

    Unknown names raise ``TypeError``; values of the wrong type raise ``TypeError``
    naming the field; invalid values raise ``ValueError`` naming the field.
    """
    config = _core.Config()
    for key, value in kwargs.items():
        if key not in CONFIG_FIELDS:
            valid = ", ".join(sorted(CONFIG_FIELDS))
            raise TypeError(f"unknown config field {key!r}; valid fields are: {valid}")
        _check_value_kind(key, value)
        try:
            setattr(config, key, value)
        except TypeError:
            expected = type(CONFIG_FIELDS[key]).__name__ if key != "dataset" else "array"
            raise TypeError(
                f"invalid config field {key!r}: expected {expected}, got "
                f"{type(value).__name__} ({value!r})"
            ) from None
    if config.estimator == "gp" and 0.0 in (
        config.est_lengthscale,
        config.est_sigma_f,
        config.est_sigma_n,
    ):
        # Every other field is checked before the (expensive) fit: placeholders for the
        # hyperparameters still to be learned.
        probe = copy.copy(config)
        for name in ("est_lengthscale", "est_sigma_f", "est_sigma_n"):
            if getattr(probe, name) == 0.0:
                setattr(probe, name, 1.0)
        probe.validate()
        # MB-DeepIG: learn the GP hyperparameters before the task, on fresh sample
        # fields of that task (never the evaluation seeds).
        task = {k: v for k, v in kwargs.items() if not k.startswith("est") and k != "estimator"}
        hyper = fit_task(**task)
        for name, value in zip(("est_lengthscale", "est_sigma_f", "est_sigma_n"), hyper):
            if getattr(config, name) == 0.0:
                setattr(config, name, float(value))
    config.validate()
    return config


def _check_value_kind(key: str, value: Any) -> None:
    """A clear error naming the field for a value of the wrong kind: TypeError for a
    non-bool given to a bool field or a bool given to a number field, ValueError for an int
    the C++ field cannot hold (instead of pybind11's "incompatible function arguments")."""
    default = CONFIG_FIELDS[key]
    if isinstance(default, bool) and not isinstance(value, (bool, np.bool_)):
        # pybind11 would turn 1, 2**64 or None into a bool without a word.
        raise TypeError(
            f"invalid config field {key!r}: expected bool, got {type(value).__name__} ({value!r})"
        )
    numeric = isinstance(default, (int, float)) and not isinstance(default, bool)
    if numeric and isinstance(value, (bool, np.bool_)):
        raise TypeError(
            f"invalid config field {key!r}: expected {type(default).__name__}, got bool ({value!r})"
        )
    if isinstance(default, float) and isinstance(value, (int, np.integer)):
        if abs(int(value)) > 1.7e308:
            raise ValueError(
                f"invalid config field {key!r}: {value} is beyond the float range (see "
                "docs/semantics.md, 'Valid ranges')"
            )
        return
    if not isinstance(default, int) or isinstance(default, bool):
        return
    if not isinstance(value, (int, np.integer)):
        return  # the setter's TypeError names the field and the expected type
    v = int(value)
    lo, hi = (0, UINT64_MAX) if key == "seed" else (-INT32_MAX - 1, INT32_MAX)
    if not lo <= v <= hi:
        what = "a seed in [0, 2**64 - 1]" if key == "seed" else "a 32-bit integer"
        raise ValueError(
            f"invalid config field {key!r}: must be {what} (see docs/semantics.md, "
            f"'Valid ranges'), got {v}"
        )


def config_dict(config: _core.Config) -> dict[str, Any]:
    """The config's fields as a plain dict (the dataset rasters excluded)."""
    if not isinstance(config, _core.Config):
        raise TypeError(
            f"config must be a deepig.Config (deepig.make_config(...)), got {type(config).__name__}"
        )
    return {k: getattr(config, k) for k in CONFIG_FIELDS if k != "dataset"}


def sample_fields(num_fields: int, seed: int = DEFAULT_FIT_SEED, **config: Any) -> np.ndarray:
    """``num_fields`` fields from the task's own generator, ``(F, rows, cols)``.

    Field i is the one an episode reset with ``seed + i`` would map; ``config`` takes any
    :data:`deepig.CONFIG_FIELDS` name.
    """
    return sample_config_fields(make_config(**config), num_fields, seed)


def fit_task(num_fields: int = 32, seed: int = DEFAULT_FIT_SEED, **config: Any) -> Hyperparameters:
    """Fits the hyperparameters of a task on ``num_fields`` fresh sample fields."""
    return fit(sample_fields(num_fields, seed, **config))
