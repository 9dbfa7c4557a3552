"""Tests of the research tools in tools/ that compute results (not only print them)."""

from __future__ import annotations

import sys
from pathlib import Path

import deepig
import numpy as np
import pytest
from deepig import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from average_weights import average  # noqa: E402


def _policy(value: float, steps: int, h: int = 6, w: int = 6) -> deepig.Policy:
    size = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(h, w))
    params = np.full(size, value, np.float32)
    params[0] = steps  # tells the checkpoints apart beyond their mean
    return deepig.Policy(params, h, w, {"env_steps": steps, "name": f"at {steps}"})


def test_average_is_the_mean_of_the_checkpoints_in_training_order(tmp_path):
    """The averaged policy's parameters are the element-wise mean (hand-computed); its
    metadata is the last checkpoint's by agent-steps, whatever the file names, with the
    counters of the checkpoints it averaged."""
    paths = []
    for name, value, steps in (("b", 1.0, 300), ("a", 4.0, 100), ("c", -2.0, 200)):
        paths.append(_policy(value, steps).save(tmp_path / f"{name}.ckpt"))
    avg = average(paths)
    expected = np.full(avg.params.size, (1.0 + 4.0 - 2.0) / 3, np.float32)
    expected[0] = (300 + 100 + 200) / 3
    np.testing.assert_allclose(avg.params, expected, rtol=1e-6)
    assert avg.metadata["name"] == "at 300"
    assert avg.metadata["averaged_from"] == {"checkpoints": 3, "env_steps": [100, 200, 300]}


def test_average_refuses_networks_of_different_sizes(tmp_path):
    """Checkpoints of different observation sizes cannot be averaged: a ValueError."""
    a = _policy(1.0, 1).save(tmp_path / "a.ckpt")
    b = _policy(1.0, 2, 8, 8).save(tmp_path / "b.ckpt")
    with pytest.raises(ValueError, match="different sizes"):
        average([a, b])
    with pytest.raises(ValueError, match="at least one"):
        average([])
