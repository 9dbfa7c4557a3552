"""Argument checks shared by the Python API (docs/semantics.md, "Valid ranges").

Each check raises ``TypeError`` for a value of the wrong kind and ``ValueError`` for one
outside its range, with a message that names the parameter and the valid range, before
anything reaches C++ (whose generic conversion errors say neither).
"""

from __future__ import annotations

import math
import numbers
from typing import Any, Optional

import numpy as np

INT32_MAX = 2**31 - 1
UINT64_MAX = 2**64 - 1
#: The most episodes one evaluation runs (deepig.evaluate, Policy.evaluate).
MAX_EPISODES = 10**7


def check_int(name: str, value: Any, lo: int, hi: int) -> int:
    """``value`` as an int in ``[lo, hi]`` (bools refused)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(
            f"{name} must be an integer in [{lo}, {hi}], got {type(value).__name__} ({value!r})"
        )
    v = int(value)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


def check_seed(name: str, value: Any) -> int:
    """A seed: an int in ``[0, 2**64 - 1]``."""
    return check_int(name, value, 0, UINT64_MAX)


def check_float(
    name: str,
    value: Any,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_open: bool = False,
) -> float:
    """``value`` as a finite float in ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``)."""
    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} ({value!r})")
    v = float(value)
    below = v <= lo if lo_open else v < lo
    if not math.isfinite(v) or below or v > hi:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{name} must be finite and in {interval}, got {v!r}")
    return v


def check_bool(name: str, value: Any) -> bool:
    """``value`` as a bool (Python or numpy bools only)."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool, got {type(value).__name__} ({value!r})")
    return bool(value)


def check_optional_int(name: str, value: Optional[Any], lo: int, hi: int) -> Optional[int]:
    """None, or :func:`check_int`."""
    return None if value is None else check_int(name, value, lo, hi)
