"""Training survives faults (issue 20): a SIGKILL mid-run loses at most one checkpoint
interval, an output directory that cannot be written is reported, and two trainers on
one output directory are refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import deepig
import pytest

SMALL = dict(rows=5, cols=5, nt=20, obs_height=10, obs_width=10)
ARGS = ["--rows", "5", "--preset", "paper", "--threads", "2", "--units", "2"]


def _train_cmd(out: Path, minutes: float, *extra: str) -> list[str]:
    """``deepig train`` on the small task into ``out`` for at most ``minutes``."""
    cmd = [sys.executable, "-m", "deepig.cli", "train", "--out", str(out)]
    return cmd + ["--minutes", str(minutes), "--eval-episodes", "2", *extra, *ARGS]


def _steps(path: Path) -> int:
    return int(deepig._core.load_checkpoint(str(path))["env_steps"])


def test_sigkill_then_resume_loses_at_most_one_checkpoint_interval(tmp_path):
    out = tmp_path / "run"
    interval = 1.0  # seconds between checkpoints
    cmd = _train_cmd(out, 5, "--checkpoint-minutes", str(interval / 60), "--eval-interval", "0.5")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ckpt = out / "checkpoint.ckpt"
    deadline = time.monotonic() + 120
    while not ckpt.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert ckpt.exists(), "no checkpoint was written"
    time.sleep(3 * interval)  # several checkpoints later
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    # The checkpoint is whole (atomic rename) and at most one interval old (plus the
    # time one save and one learning-curve evaluation take on a busy machine).
    assert killed_at - ckpt.stat().st_mtime <= interval + 2.0
    before = _steps(ckpt)
    assert before > 0
    assert not list(out.glob("*.tmp"))
    policy = deepig.Trainer(
        resume=ckpt,
        out=out,
        agent_steps=2_000,
        eval_interval=100,
        eval_episodes=2,
        progress=False,
        preset="paper",
        units=2,
        rows=5,  # the CLI run's task: 5 x 5, nt 140, 42 x 42 observations
        cols=5,
    ).train()
    assert _steps(ckpt) >= before + 2_000  # the counters go on from the checkpoint
    assert policy.metadata["task"] == "boxes"


def test_an_output_directory_that_cannot_be_written_is_reported(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(ValueError, match="out: cannot create the output directory"):
        deepig.Trainer(out=blocker / "run", agent_steps=100, progress=False, **SMALL)


def test_a_checkpoint_that_cannot_be_saved_is_reported_and_the_last_one_kept(tmp_path):
    out = tmp_path / "run"
    trainer = deepig.Trainer(
        out=out, agent_steps=400, progress=False, preset="paper", eval_episodes=2, units=2, **SMALL
    )
    trainer.train()
    good = (out / "checkpoint.ckpt").read_bytes()
    # What a full disk does to the next save: the temporary file cannot be written.
    (out / "checkpoint.ckpt.tmp").mkdir()
    with pytest.raises(ValueError, match="checkpoint"):
        trainer.train()
    assert (out / "checkpoint.ckpt").read_bytes() == good  # the previous one is intact
    assert deepig.Policy.load(out / "checkpoint.ckpt").params.size > 0
    assert trainer.policy().params.size > 0  # the network is still there to save elsewhere


def test_two_trainers_on_one_output_directory_are_refused(tmp_path):
    out = tmp_path / "run"
    cmd = _train_cmd(out, 2, "--eval-interval", "100")
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lock = out / ".deepig-train.lock"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (lock.exists() and lock.read_text()):
            time.sleep(0.2)
        second = deepig.Trainer(
            out=out,
            agent_steps=100,
            progress=False,
            preset="paper",
            eval_episodes=2,
            units=2,
            **SMALL,
        )
        with pytest.raises(ValueError, match=f"in use by another trainer \\(pid {first.pid}\\)"):
            second.train()
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=60)
    # Once the first has gone, the directory is free again.
    second.train()
    assert json.loads((out / "config.json").read_text())["task"] == "boxes"
    assert os.path.exists(out / "checkpoint.ckpt")


def test_training_without_matplotlib_warns_instead_of_failing(tmp_path, monkeypatch):
    """Plotting after training is optional: without matplotlib (the plot extra) train()
    returns its policy and warns; it never raises from its clean-up."""
    import builtins

    real_import = builtins.__import__

    def no_matplotlib(name, *args, **kwargs):
        if name == "deepig.plots" or name.startswith("matplotlib"):
            raise ModuleNotFoundError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    trainer = deepig.Trainer(
        out=tmp_path / "run",
        agent_steps=300,
        progress=False,
        preset="paper",
        eval_episodes=2,
        units=2,
        **SMALL,
    )
    monkeypatch.setattr(builtins, "__import__", no_matplotlib)
    with pytest.warns(UserWarning, match="learning_curve.png not written"):
        policy = trainer.train()
    assert policy.params.size > 0
    assert (tmp_path / "run" / "checkpoint.ckpt").exists()
    assert not (tmp_path / "run" / "learning_curve.png").exists()
