"""Learned collision avoidance (``avoidance_coef``, docs/training.md "Learned
avoidance"): the trainer's option end to end. The worker's gradient is checked against a
torch replay in tests/test_learner_check.py, the safe moves and the term by hand in
cpp/deepig/a3c/avoidance_test.cc."""

from __future__ import annotations

import deepig
import pytest
from deepig.cli import main
from deepig.shipped import AGENTS_DIR

SMALL = dict(
    task="boxes",
    robots=3,
    threads=1,
    units=4,
    eval_episodes=4,
    rows=6,
    cols=6,
    obs_height=16,
    obs_width=16,
    progress=False,
    preset="paper",
)


def _late_unsafe_mass(trainer: deepig.Trainer) -> float:
    """The mean unsafe mass of the second half of a run's training rows."""
    rows = [r for r in trainer.rows if r["train_updates"] > 0]
    assert len(rows) >= 2, trainer.rows
    late = rows[len(rows) // 2 :]
    return sum(r["unsafe_mass"] for r in late) / len(late)


def test_the_term_pulls_the_policy_off_the_unsafe_moves() -> None:
    """The shipped three-robot network (trained without the term), trained on at N = 4 with
    the same seed and budget: with a large avoidance_coef the probability it puts on
    unsafe moves (reachable rule) falls to less than half the run's without the term
    (about 0.3 of it when measured). An untrained network cannot tell where the others
    are, so the test starts from a trained one."""
    runs = {}
    for coef in (0.0, 5.0):
        t = deepig.Trainer(task="boxes", robots=4, threads=1, units=4, eval_episodes=4,
                           progress=False, resume=AGENTS_DIR / "boxes-n3.ckpt", lr=3e-4,
                           agent_steps=36_000, eval_interval=0.5, avoidance_coef=coef, seed=3)
        t.train()
        runs[coef] = t
    plain, taught = _late_unsafe_mass(runs[0.0]), _late_unsafe_mass(runs[5.0])
    assert plain > 0.005, plain
    assert taught < 0.5 * plain, (taught, plain)
    assert runs[5.0].metadata["trainer"]["avoidance_coef"] == 5.0
    assert runs[0.0].metadata["trainer"]["avoidance_coef"] == 0.0


def test_the_cli_flag_reaches_the_trainer_and_a_resume_without_it_warns(tmp_path) -> None:
    rc = main(["train", "--robots", "2", "--agent-steps", "2000", "--threads", "1", "--units",
               "2", "--rows", "6", "--eval-episodes", "2", "--avoidance-coef", "0.25",
               "--out", str(tmp_path / "run")])
    assert rc == 0
    policy = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert policy.metadata["trainer"]["avoidance_coef"] == 0.25
    assert not policy.shield  # the network acts alone
    with pytest.warns(UserWarning, match="trained with avoidance_coef=0.25"):
        deepig.Trainer(resume=tmp_path / "run" / "checkpoint.ckpt", robots=2, agent_steps=100,
                       progress=False)
    # The shipped boxes-n4 was trained by the moves rule: keeping the coefficient but not
    # naming the rule warns, naming it does not.
    shipped = AGENTS_DIR / "boxes-n4.ckpt"
    with pytest.warns(UserWarning, match="avoidance_rule='moves'"):
        deepig.Trainer(resume=shipped, robots=4, agent_steps=100, progress=False,
                       avoidance_coef=5.0)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        deepig.Trainer(resume=shipped, robots=4, agent_steps=100, progress=False,
                       avoidance_coef=5.0, avoidance_rule="moves")


def test_bad_avoidance_coefs_are_refused_by_name() -> None:
    for bad in (-1.0, 101.0, float("nan")):
        with pytest.raises(ValueError, match="avoidance_coef"):
            deepig.Trainer(agent_steps=100, avoidance_coef=bad, **SMALL)
    with pytest.raises(TypeError, match="avoidance_coef"):
        deepig.Trainer(agent_steps=100, avoidance_coef="some", **SMALL)
