"""``deepig train`` stopped by a signal saves a checkpoint and exits with 130 (docs/training.md)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import deepig
import pytest


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_saves_a_checkpoint(tmp_path: Path, sig: int) -> None:
    """SIGTERM, and SIGINT sent to a run started with SIGINT ignored (how a non-interactive
    shell starts a background job), stop the run after it saved its checkpoint."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "deepig.cli", "train", "--robots", "1", "--rows", "6",
           "--agent-steps", "100000000", "--threads", "1", "--units", "2",
           "--eval-episodes", "2", "--checkpoint-minutes", "100", "--out", str(out)]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN),
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / "learning_curve.csv").exists() and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.2)
        time.sleep(1.0)  # a few updates in
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted: saved" in err
    policy = deepig.Policy.load(out / "checkpoint.ckpt")
    assert policy.metadata["env_steps"] > 0
