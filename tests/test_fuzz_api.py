"""Runs the property-based tests of tests/fuzz/api_targets.py in a subprocess, one
group per test: a segfault or an abort in C++ fails that group here (with the output)
instead of killing pytest. ``make fuzz`` runs them with the deep profile."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("hypothesis")

TARGETS = Path(__file__).resolve().parent / "fuzz" / "api_targets.py"
GROUPS = [
    "test_make_config_and_world",
    "test_vec_env_constructor_and_reset",
    "test_vec_env_step_is_clean_and_atomic",
    "test_gp",
    "test_gp_fit",
    "test_policy_act",
    "test_policy_load_of_damaged_files",
    "test_evaluate",
    "test_cut_fields_and_register_task",
    "test_load_raster_of_junk_files",
    "test_parallel_env",
    "test_planners",
    "test_trainer_constructor",
    "test_world_methods",
    "test_gp_methods",
    "test_evaluation_load_of_junk_files",
    "test_sb3_adapter",
    "test_gym_adapter",
    "test_rllib_and_torchrl_adapters",
    "test_learning_curve_plots",
    "test_evaluation_plots",
    "test_episode_plot",
    "test_video",
    "test_tune_arguments",
    "test_tune_command_line_values",
    "test_distributed_trainer_constructor",
    "test_remaining_public_functions",
]


@pytest.mark.parametrize("group", GROUPS)
def test_fuzz(group: str) -> None:
    env = dict(os.environ)
    env.setdefault("DEEPIG_FUZZ_PROFILE", "ci")
    timeout = 3600 if env["DEEPIG_FUZZ_PROFILE"] == "deep" else 300
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-x",
            "-p",
            "no:cacheprovider",
            f"{TARGETS}::{group}",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )
    tail = (out.stdout + out.stderr)[-6000:]
    assert out.returncode == 0, (
        f"{group} failed (exit {out.returncode}; a negative code is a signal):\n{tail}"
    )
