"""Teacher-guided training (``imitation_coef``, docs/training.md "Learning from a
teacher"): the trainer's option end to end. The term and its gradient are checked by
finite differences in cpp/deepig/a3c/imitation_test.cc, and against the worker without
it (same worlds, loss larger by the term) in cpp/deepig/a3c/gradient_worker_test.cc."""

from __future__ import annotations

import deepig
import numpy as np
import pytest
from deepig.cli import main

SMALL = dict(
    task="boxes",
    robots=1,
    threads=1,
    units=4,
    eval_episodes=4,
    rows=6,
    cols=6,
    obs_height=16,
    obs_width=16,
    progress=False,
    seed=2,
)


def _late_teacher_prob(trainer: deepig.Trainer) -> float:
    """pi's mean probability on the teacher's move over the second half of the training rows."""
    rows = [r for r in trainer.rows if r["train_updates"] > 0]
    assert len(rows) >= 2, trainer.rows
    late = rows[len(rows) // 2 :]
    return sum(r["teacher_prob"] for r in late) / len(late)


def test_the_term_teaches_the_teachers_moves() -> None:
    """The same run (seed, worlds, budget) with the meander as teacher at a coefficient
    too small to act (1e-6: the statistic is measured, the policy learns by the reward)
    and at 1.0: with the term, pi's probability on the teacher's move climbs from the
    uniform 0.25 to well above the run's without it (0.44 against 0.23 when measured)."""
    runs, first = {}, {}
    for coef in (1e-6, 1.0):
        t = deepig.Trainer(agent_steps=40_000, eval_interval=0.5, lr=1e-3, imitation_coef=coef,
                           imitation_teacher="meander", **SMALL)
        t.train()
        first[coef] = next(r for r in t.rows if r["train_updates"] > 0)["teacher_prob"]
        runs[coef] = t
    # Without the term the policy stays near uniform on the teacher's move. With it, the
    # first row's mean may already have climbed (a fast CPU makes ~17k agent-steps
    # before it, 0.36 on an AVX-512 EPYC), so it is only required to climb further.
    assert abs(first[1e-6] - 0.25) < 0.1, runs[1e-6].rows
    plain, taught = _late_teacher_prob(runs[1e-6]), _late_teacher_prob(runs[1.0])
    assert taught > first[1.0], (taught, first[1.0])
    assert taught > 0.35, runs[1.0].rows
    assert taught > plain + 0.1, (taught, plain)
    assert runs[1.0].metadata["trainer"]["imitation_coef"] == 1.0
    assert runs[1.0].metadata["trainer"]["imitation_teacher"] == "meander"


def test_without_a_teacher_the_statistic_is_zero() -> None:
    t = deepig.Trainer(agent_steps=2_000, eval_interval=0.2, **SMALL)
    t.train()
    assert all(r["teacher_prob"] == 0.0 for r in t.rows)


def test_the_cli_flags_reach_the_trainer(tmp_path) -> None:
    rc = main(["train", "--agent-steps", "2000", "--threads", "1", "--units", "2", "--rows",
               "6", "--eval-episodes", "2", "--imitation-coef", "0.5", "--imitation-teacher",
               "smart_random", "--out", str(tmp_path / "run")])
    assert rc == 0
    policy = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert policy.metadata["trainer"]["imitation_coef"] == 0.5
    assert policy.metadata["trainer"]["imitation_teacher"] == "smart_random"
    # The curve carries the statistic.
    header = (tmp_path / "run" / "learning_curve.csv").read_text().splitlines()[0]
    assert header.endswith(",unsafe_mass,teacher_prob,lr")


def test_the_record_names_the_teacher_and_a_resume_that_switches_it_warns(tmp_path) -> None:
    """A run with a coefficient records its teacher, the default one too; resuming a
    checkpoint taught by another teacher with the term but no teacher named warns that
    the run now imitates the oracle; naming the teacher, or dropping the term, does not."""
    import warnings

    t = deepig.Trainer(agent_steps=1_000, imitation_coef=0.5, **SMALL)
    assert t.metadata["trainer"]["imitation_teacher"] == "oracle"
    t = deepig.Trainer(agent_steps=1_000, imitation_coef=0.5, imitation_teacher="meander",
                       out=tmp_path / "run", **SMALL)
    t.train()
    ckpt = tmp_path / "run" / "checkpoint.ckpt"
    with pytest.warns(UserWarning, match="imitation_teacher='meander'"):
        deepig.Trainer(resume=ckpt, agent_steps=100, imitation_coef=0.5, **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        deepig.Trainer(resume=ckpt, agent_steps=100, imitation_coef=0.5,
                       imitation_teacher="meander", **SMALL)
        deepig.Trainer(resume=ckpt, agent_steps=100, **SMALL)


def test_bad_imitation_options_are_refused_by_name() -> None:
    for bad in (-1.0, 101.0, float("nan")):
        with pytest.raises(ValueError, match="imitation_coef"):
            deepig.Trainer(agent_steps=100, imitation_coef=bad, **SMALL)
    with pytest.raises(TypeError, match="imitation_coef"):
        deepig.Trainer(agent_steps=100, imitation_coef="some", **SMALL)
    for bad_name in ("gp_mi", "deepig", ""):
        with pytest.raises(ValueError, match="imitation_teacher"):
            deepig.Trainer(agent_steps=100, imitation_coef=1.0, imitation_teacher=bad_name,
                           **SMALL)
    with pytest.raises((TypeError, ValueError), match="imitation_teacher"):
        deepig.Trainer(agent_steps=100, imitation_teacher=3, **SMALL)
    # A teacher other than the default needs the term that it teaches.
    with pytest.raises(ValueError, match="imitation_teacher.*needs one of them > 0"):
        deepig.Trainer(agent_steps=100, imitation_teacher="meander", **SMALL)
    # The posterior planner scores its moves, so it can teach through the value term
    # alone.
    deepig.Trainer(agent_steps=100, imitation_teacher="posterior", teacher_value_coef=1.0,
                   **SMALL)


def test_the_teacher_preset_is_tuned_with_the_oracle_and_resumes_with_it(tmp_path) -> None:
    """``preset="teacher"`` is ``tuned`` plus the oracle at coefficient 1 (the shipped
    ``boxes-n1``'s recipe); the CLI takes it; a resume without a preset keeps the
    checkpoint's (the teacher with it), and an explicit coefficient overrides it."""
    assert deepig.PRESETS["teacher"] == {
        **deepig.PRESETS["tuned"], "imitation_coef": 1.0, "imitation_teacher": "oracle"
    }
    rc = main(["train", "--preset", "teacher", "--agent-steps", "2000", "--threads", "1",
               "--units", "2", "--rows", "6", "--eval-episodes", "2", "--out",
               str(tmp_path / "run")])
    assert rc == 0
    ckpt = tmp_path / "run" / "checkpoint.ckpt"
    meta = deepig.Policy.load(ckpt).metadata
    assert meta["preset"] == "teacher"
    assert meta["trainer"]["imitation_coef"] == 1.0
    assert meta["trainer"]["imitation_teacher"] == "oracle"
    assert meta["trainer"]["entropy_coef"] == deepig.PRESETS["tuned"]["entropy_coef"]
    small = dict(task="boxes", robots=1, threads=1, eval_episodes=2, rows=6, progress=False)
    resumed = deepig.Trainer(resume=ckpt, agent_steps=1_000, units=2, eval_interval=0.2, **small)
    resumed.train()
    assert resumed.metadata["preset"] == "teacher"
    assert resumed.metadata["trainer"]["imitation_coef"] == 1.0
    trained = [r for r in resumed.rows if r["train_updates"] > 0]
    assert trained and all(r["teacher_prob"] > 0 for r in trained), resumed.rows
    plain = deepig.Trainer(resume=ckpt, agent_steps=1_000, units=2, eval_interval=0.2,
                           imitation_coef=0.0, **small)
    plain.train()
    assert plain.metadata["trainer"]["imitation_coef"] == 0.0
    trained = [r for r in plain.rows if r["train_updates"] > 0]
    assert trained and all(r["teacher_prob"] == 0 for r in trained), plain.rows


def test_the_value_term_reaches_the_trainer_and_changes_what_it_learns() -> None:
    """``teacher_value_coef`` alone (no move imitation): the same run (one thread, the
    same worlds) without the term and with it at 200. With it the oracle teaches (its
    statistic is measured), the run records the coefficient, and the trained network
    differs. What the term does to the learning is measured in RESULTS.md section 28:
    here, as there, it makes the policy worse, which no test asserts."""
    runs = {}
    for coef in (0.0, 200.0):
        t = deepig.Trainer(agent_steps=20_000, eval_interval=5.0, lr=1e-3,
                           teacher_value_coef=coef, **SMALL)
        runs[coef] = (t, t.train())
    plain, taught = runs[0.0], runs[200.0]
    assert all(r["teacher_prob"] == 0.0 for r in plain[0].rows)
    assert any(r["teacher_prob"] > 0.0 for r in taught[0].rows if r["train_updates"] > 0)
    trainer = taught[0].metadata["trainer"]
    assert trainer["teacher_value_coef"] == 200.0
    assert trainer.get("imitation_coef", 0.0) == 0.0
    assert np.abs(np.asarray(plain[1].params) - np.asarray(taught[1].params)).max() > 1e-3


def test_the_value_term_needs_the_oracle() -> None:
    with pytest.raises(ValueError, match="teacher_value_coef.*needs imitation_teacher 'oracle'"):
        deepig.Trainer(agent_steps=100, teacher_value_coef=1.0, imitation_coef=1.0,
                       imitation_teacher="meander", **SMALL)
    with pytest.raises(ValueError, match=r"teacher_value_coef.*\[0, 10000\]"):
        deepig.Trainer(agent_steps=100, teacher_value_coef=-1.0, **SMALL)
    with pytest.raises((TypeError, ValueError), match="teacher_value_coef"):
        deepig.Trainer(agent_steps=100, teacher_value_coef="x", **SMALL)


def test_the_posterior_teachers_sample_count_reaches_it(tmp_path) -> None:
    """``teacher_samples`` end to end: a run taught by the posterior planner records how
    many fields it drew (the default 64 too), and the CLI flag reaches it. That the count
    reaches the teacher (other labels on the same worlds) is checked on the worker in
    cpp/deepig/a3c/gradient_worker_test.cc, where a rollout is deterministic."""
    for samples in (None, 16):
        extra = {} if samples is None else {"teacher_samples": samples}
        t = deepig.Trainer(agent_steps=1_000, eval_interval=60.0, imitation_coef=1.0,
                           imitation_teacher="posterior", **extra, **SMALL)
        t.train()
        assert t.metadata["trainer"]["teacher_samples"] == (64 if samples is None else samples)
    rc = main(["train", "--agent-steps", "1000", "--threads", "1", "--units", "2", "--rows",
               "6", "--eval-episodes", "2", "--imitation-coef", "1", "--imitation-teacher",
               "posterior", "--teacher-samples", "8", "--out", str(tmp_path / "run")])
    assert rc == 0
    policy = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert policy.metadata["trainer"]["teacher_samples"] == 8


def test_bad_teacher_samples_are_refused_by_name() -> None:
    for bad in (0, 4097, -3):
        with pytest.raises(ValueError, match=r"teacher_samples.*\[1, 4096\]"):
            deepig.Trainer(agent_steps=100, imitation_coef=1.0, imitation_teacher="posterior",
                           teacher_samples=bad, **SMALL)
    for bad in (2.5, "64", True):
        with pytest.raises(TypeError, match="teacher_samples"):
            deepig.Trainer(agent_steps=100, imitation_coef=1.0, imitation_teacher="posterior",
                           teacher_samples=bad, **SMALL)
    # Only the posterior planner draws fields: another count for another teacher is a
    # forgotten imitation_teacher.
    with pytest.raises(ValueError, match="teacher_samples.*needs imitation_teacher 'posterior'"):
        deepig.Trainer(agent_steps=100, imitation_coef=1.0, teacher_samples=128, **SMALL)
    deepig.Trainer(agent_steps=100, imitation_coef=1.0, teacher_samples=64, **SMALL)


def test_the_posterior_teacher_is_refused_off_boxes_when_the_trainer_is_made() -> None:
    """The posterior planner models the boxes generator with noise-free measurements; on
    another task the trainer's config check refuses it by name, before any worker is
    built (and so before train())."""
    small = {**SMALL, "task": "gaussian"}
    with pytest.raises(ValueError, match="imitation_teacher.*'posterior' cannot teach"):
        deepig.Trainer(agent_steps=100, imitation_coef=1.0, imitation_teacher="posterior",
                       **small)
    with pytest.raises(ValueError, match="imitation_teacher.*noise_std"):
        deepig.Trainer(agent_steps=100, teacher_value_coef=1.0, imitation_teacher="posterior",
                       noise_std=0.1, **SMALL)


def test_a_resume_that_drops_the_posteriors_sample_count_warns(tmp_path) -> None:
    """Resuming a run whose posterior teacher drew another count than the default, with
    the teacher but not the count named, warns that the run draws 64 (the move-value term
    alone counts as taught); naming the count does not. The default count named beside
    the oracle is not recorded, as it draws nothing."""
    import warnings

    t = deepig.Trainer(agent_steps=1_000, teacher_value_coef=10.0, imitation_teacher="posterior",
                       teacher_samples=8, out=tmp_path / "run", **SMALL)
    t.train()
    ckpt = tmp_path / "run" / "checkpoint.ckpt"
    assert deepig.Policy.load(ckpt).metadata["trainer"]["teacher_samples"] == 8
    with pytest.warns(UserWarning, match="teacher_samples=8"):
        deepig.Trainer(resume=ckpt, agent_steps=100, teacher_value_coef=10.0,
                       imitation_teacher="posterior", **SMALL)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        deepig.Trainer(resume=ckpt, agent_steps=100, teacher_value_coef=10.0,
                       imitation_teacher="posterior", teacher_samples=8, **SMALL)
    t = deepig.Trainer(agent_steps=100, imitation_coef=1.0, teacher_samples=64, **SMALL)
    assert "teacher_samples" not in t.metadata["trainer"]
