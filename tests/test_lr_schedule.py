"""The learning-rate schedule (``lr_schedule``, ``lr_final``; docs/training.md, "MR-A3C"):
the trainer's option end to end. The schedules' values are checked against hand-computed
ones in cpp/deepig/a3c/lr_schedule_test.cc, the rate Adam then uses in
cpp/deepig/a3c/global_network_test.cc, and the progress ticks' rate against the formula in
cpp/deepig/a3c/trainer_test.cc."""

from __future__ import annotations

import csv
import math
import warnings

import deepig
import pytest
from deepig.cli import main
from deepig.distributed import DistributedTrainer

SMALL = dict(
    task="boxes",
    robots=1,
    threads=1,
    units=4,
    eval_episodes=2,
    rows=6,
    cols=6,
    obs_height=16,
    obs_width=16,
    progress=False,
    seed=3,
)


def _cosine(lr: float, end: float, f: float) -> float:
    return end + (lr - end) * (1 + math.cos(math.pi * f)) / 2


def test_the_rows_follow_the_schedule_and_the_curve_records_it(tmp_path) -> None:
    """Every periodic row's rate is the cosine at the row's own fraction of the time
    budget (the trainer sets the rate and makes the row from one clock reading); the start
    row's is lr, the last row's the last tick's; the CSV's lr column holds the rows'
    rates, and the record names the schedule."""
    t = deepig.Trainer(minutes=0.05, eval_interval=0.3, lr=1e-3, lr_schedule="cosine",
                       lr_final=1e-4, out=tmp_path / "run", **SMALL)
    t.train()
    rows = t.rows
    assert len(rows) >= 3, rows
    assert rows[0]["lr"] == 1e-3
    for r in rows[1:-1]:
        f = r["wall_seconds"] / 3.0
        assert r["lr"] == pytest.approx(_cosine(1e-3, 1e-4, f), rel=1e-9), (r, f)
    assert 1e-4 <= rows[-1]["lr"] <= rows[-2]["lr"]
    rates = [r["lr"] for r in rows]
    assert rates == sorted(rates, reverse=True), rates
    with open(tmp_path / "run" / "learning_curve.csv", newline="") as f:
        read = list(csv.DictReader(f))
    assert [float(x["lr"]) for x in read] == pytest.approx(rates, rel=1e-5)
    assert t.metadata["trainer"]["lr_schedule"] == "cosine"
    assert t.metadata["trainer"]["lr_final"] == 1e-4


def test_the_default_is_constant() -> None:
    t = deepig.Trainer(agent_steps=1_000, eval_interval=0.2, **SMALL)
    t.train()
    assert {r["lr"] for r in t.rows} == {deepig.PRESETS["tuned"]["lr"]}
    assert t.metadata["trainer"].get("lr_schedule", "constant") == "constant"


def test_the_cli_flags_reach_the_trainer(tmp_path) -> None:
    rc = main(["train", "--agent-steps", "2000", "--threads", "1", "--units", "2", "--rows",
               "6", "--eval-episodes", "2", "--lr-schedule", "linear", "--lr-final", "2e-5",
               "--out", str(tmp_path / "run")])
    assert rc == 0
    policy = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert policy.metadata["trainer"]["lr_schedule"] == "linear"
    assert policy.metadata["trainer"]["lr_final"] == 2e-5
    header = (tmp_path / "run" / "learning_curve.csv").read_text().splitlines()[0]
    assert header.endswith(",teacher_prob,lr")
    with pytest.raises(SystemExit):  # argparse's choices
        main(["train", "--agent-steps", "10", "--lr-schedule", "step"])


@pytest.mark.parametrize(
    "options, match",
    [
        (dict(lr_schedule="step"), "lr_schedule must be one of constant, linear, cosine"),
        (dict(lr_schedule=3), "lr_schedule"),
        (dict(lr_schedule="linear", lr_final=2e-4, lr=1e-4), r"lr_final.*\[0, 0.0001\]"),
        (dict(lr_schedule="cosine", lr_final=-1e-5), "lr_final"),
        (dict(lr_schedule="cosine", lr_final=float("nan")), "lr_final"),
        (dict(lr_final=1e-5), "lr_final.*needs lr_schedule linear or cosine"),
        (dict(lr_schedule="linear", lr_final="small"), "lr_final"),
    ],
)
def test_bad_values_are_refused_by_name(options, match) -> None:
    with pytest.raises((TypeError, ValueError), match=match):
        deepig.Trainer(agent_steps=100, **{**SMALL, **options})


def test_the_ray_trainer_refuses_a_schedule() -> None:
    with pytest.raises(ValueError, match="lr_schedule: the learning-rate schedule is an option"):
        DistributedTrainer(minutes=1, lr_schedule="cosine", lr_final=1e-5)
    # The defaults are accepted (and dropped): nothing to refuse.
    DistributedTrainer(minutes=1, lr_schedule="constant", lr_final=0.0)


def test_a_resume_that_drops_the_schedule_warns(tmp_path) -> None:
    """A scheduled run's checkpoint, resumed without naming the schedule, trains at a
    constant lr and says so; naming it again is quiet and schedules again from lr."""
    t = deepig.Trainer(agent_steps=1_000, lr_schedule="linear", lr_final=1e-5,
                       out=tmp_path / "run", **SMALL)
    t.train()
    ckpt = tmp_path / "run" / "checkpoint.ckpt"
    with pytest.warns(UserWarning, match="lr_schedule='linear'.*constant lr=0.0001"):
        plain = deepig.Trainer(agent_steps=500, resume=ckpt, **SMALL)
    plain.train()
    assert {r["lr"] for r in plain.rows} == {1e-4}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        again = deepig.Trainer(minutes=0.02, resume=ckpt, lr_schedule="linear",
                               lr_final=1e-5, **SMALL)
    again.train()
    assert again.rows[0]["lr"] == 1e-4 and again.rows[-1]["lr"] < 1e-4
