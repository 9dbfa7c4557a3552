"""Training logs for TensorBoard (docs/training.md, "Training logs").

The C++ trainer computes, for every learning-curve row, the held-out evaluation and the
means of what its updates saw since the previous row (policy entropy, policy and value
loss, value error, gradient norm before clipping, mean reward, collision rate,
agent-steps/s). :class:`TensorBoardLogger` writes each row once as scalars, with the
agent-step count as the step, through tensorboardX (``pip install deepig[tensorboard]``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Union

#: Curve-row key -> TensorBoard tag.
TAGS: dict[str, str] = {
    "mean_auc": "eval/auc_mean",
    "std_auc": "eval/auc_std",
    "collision_rate": "eval/collision_rate",
    "entropy": "train/entropy",
    "policy_loss": "train/policy_loss",
    "value_loss": "train/value_loss",
    "value_error": "train/value_error",
    "grad_norm": "train/grad_norm",
    "mean_reward": "train/mean_reward",
    "train_collision_rate": "train/collision_rate",
    "unsafe_mass": "train/unsafe_mass",
    "teacher_prob": "train/teacher_prob",
    "lr": "train/lr",
    "steps_per_second": "perf/agent_steps_per_second",
}


class TensorBoardLogger:
    """Writes the trainer's learning-curve rows to a TensorBoard event file in ``logdir``."""

    def __init__(self, logdir: Union[str, Path]) -> None:
        """Opens a writer in ``logdir`` (ImportError naming the extra if tensorboardX is
        missing)."""
        try:
            from tensorboardX import SummaryWriter
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError(
                "TensorBoard logging needs tensorboardX: pip install 'deepig[tensorboard]'"
            ) from e
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self._writer = SummaryWriter(str(self.logdir))
        self._seen: set[tuple[float, int]] = set()

    def log_row(self, row: dict[str, Any]) -> bool:
        """Writes one curve row (a dict of the trainer's rows); False if already written."""
        key = (round(float(row["wall_seconds"]), 3), int(row["env_steps"]))
        if key in self._seen:
            return False
        self._seen.add(key)
        step = int(row["env_steps"])
        trained = row.get("train_updates", 0) > 0
        for name, tag in TAGS.items():
            if name not in row:
                continue
            if tag.startswith(("train/", "perf/")) and not trained:
                continue  # a run's first row: nothing trained since the last one
            self._writer.add_scalar(tag, float(row[name]), step, walltime=None)
        self._writer.add_scalar("eval/wall_minutes", float(row["wall_seconds"]) / 60, step)
        self._writer.flush()
        return True

    def progress(self, p: dict[str, Any]) -> bool:
        """A progress callback: logs the latest row when it is new; always continues."""
        self.log_row(p["last_eval"])
        return True

    def flush(self) -> None:
        """Writes what is buffered to the event file."""
        self._writer.flush()

    def close(self) -> None:
        """Flushes and closes the event file."""
        self._writer.close()
