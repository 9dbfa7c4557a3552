"""``deepig.tune``: a real, small Ray Tune study end to end, and the ``deepig tune`` CLI.

The study sweeps the episode length ``nt`` (30 vs 120 steps) so that ASHA's decision is
known in advance: the AUC is the sum of the NRMSE over the episode, so an episode four
times as long has a far larger AUC (about 27 vs 108 at initialisation, whatever the
seed). Trials run one at a time in Tune's grid order (``nt`` before ``seed``: the
grid keys are sorted and the first varies fastest): nt=30/seed 0, nt=120/seed 0,
nt=30/seed 1, nt=120/seed 1. With a reduction factor of 4 the only rung below the
budget is the grace period, where each nt=120 trial is behind the recorded nt=30 ones
and is stopped, and neither nt=30 trial can be (it is never worse than the 75th
percentile of values that include a nt=120 one).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import deepig
import numpy as np
import pytest
from deepig.curves import read_learning_curve

ray = pytest.importorskip("ray")
tune = pytest.importorskip("ray.tune")

SMALL = dict(rows=5, cols=5, obs_height=10, obs_width=10, lr=1e-3)
# Agent-steps per trial. One thread with one unit makes rows (every 0.5 s) a few thousand
# agent-steps apart, so a trial reports at the grace rung and then trains on for seconds
# while ASHA's stop reaches it. With 2 threads x 8 units an AVX-512 CPU ran the whole
# budget before its first row (about 52k agent-steps in 0.6 s), and nothing was stopped.
BUDGET = 40_000  # about 4 s of training on an AVX-512 EPYC, longer on slower CPUs
GRACE = 10_000


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from deepig.tune import tune_trainer

    out = tmp_path_factory.mktemp("tune")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        results = tune_trainer(
            {"nt": tune.grid_search([30, 120])},
            task="boxes",
            agent_steps=BUDGET,
            seeds=(0, 1),
            threads=1,
            units=1,
            eval_interval=0.5,
            eval_episodes=10,
            grace_agent_steps=GRACE,
            reduction_factor=4,
            out=out,
            name="study",
            verbose=0,
            **SMALL,
        )
    finally:
        if started:
            ray.shutdown()
    return out, results


def _read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_results_table_has_one_row_per_configuration(study):
    out, results = study
    rows = _read_csv(out / "results.csv")
    assert [int(r["nt"]) for r in rows] == [30, 120]  # best (lowest AUC) first
    for r in rows:
        assert int(r["seeds"]) == 2 and int(r["errors"]) == 0
        for name in ("auc_final", "auc_at_budget", "wall_seconds"):
            values = [float(r[f"{name}_seed{s}"]) for s in (0, 1)]
            assert all(math.isfinite(v) and v > 0 for v in values), (name, values)
            assert float(r[f"{name}_mean"]) == pytest.approx(np.mean(values))
            assert float(r[f"{name}_std"]) == pytest.approx(np.std(values, ddof=1))
    short, long = rows
    # The AUC sums the NRMSE over the episode: four times the steps, a far larger AUC.
    assert float(long["auc_at_budget_mean"]) > 2 * float(short["auc_at_budget_mean"])
    assert results.best["nt"] == 30 and results.dataframe().shape[0] == 2
    md = (out / "results.md").read_text()
    table = [line for line in md.splitlines() if line.startswith("| ")]
    assert len(table) == 3 and "| 1 | 30 |" in table[1] and "| 2 | 120 |" in table[2]
    assert f"AUC @ {GRACE:,} agent-steps" in table[0]
    assert (out / "curves.png").stat().st_size > 10_000


def test_asha_stops_the_worse_configuration_before_its_budget(study):
    out, results = study
    trials = {(int(t["nt"]), int(t["seed"])): t for t in _read_csv(out / "trials.csv")}
    assert sorted(trials) == [(30, 0), (30, 1), (120, 0), (120, 1)]
    for seed in (0, 1):
        done, stopped = trials[(30, seed)], trials[(120, seed)]
        assert done["status"] == "done" and int(done["agent_steps"]) >= BUDGET
        assert stopped["status"] == "stopped"
        # Stopped at the grace rung: its first row past GRACE was its last.
        assert GRACE <= int(stopped["agent_steps"]) < BUDGET
        curve = results.curves[stopped["trial_id"]]["agent_steps"]
        assert sum(s >= GRACE for s in curve) == 1
    rows = {r["nt"]: r for r in results.configurations}
    assert rows[30]["stopped_early"] == 0 and rows[120]["stopped_early"] == 2


def test_trials_write_their_curves_into_per_trial_directories(study):
    out, results = study
    dirs = sorted(p for p in (out / "study").iterdir() if p.is_dir())
    assert len(dirs) == 4
    for t in results.trials:
        path = out / "study" / Path(t["path"]).name
        assert path in dirs and path.name.startswith(f"nt={t['nt']}_seed={t['seed']}_")
        curve = read_learning_curve(path / "learning_curve.csv")
        # Every reported row is in the trainer's CSV (which may hold one more: the row
        # after a stop), and Tune saw the same AUCs.
        reported = results.curves[t["trial_id"]]
        n = len(reported["auc"])
        assert len(curve["mean_auc"]) >= n >= 2
        np.testing.assert_allclose(curve["mean_auc"][:n], reported["auc"], rtol=1e-5)
        assert curve["env_steps"][:n] == reported["agent_steps"]
        assert (path / "progress.csv").exists()  # Tune's own record of the trial
    finished = [t for t in results.trials if t["status"] == "done"]
    for t in finished:
        policy = deepig.Policy.load(Path(t["path"]) / "checkpoint.ckpt")
        assert policy.metadata["env"]["nt"] == 30


def test_bad_study_keys_and_values_fail_before_ray_starts(tmp_path):
    from deepig.tune import tune_trainer

    kwargs = dict(agent_steps=100, out=tmp_path, verbose=0)
    with pytest.raises(ValueError, match="unknown study key 'gama'"):
        tune_trainer({"gama": tune.grid_search([0.5])}, **kwargs)
    with pytest.raises(ValueError, match="seeds="):
        tune_trainer({"seed": tune.grid_search([0, 1])}, **kwargs)
    with pytest.raises(ValueError, match=r"gamma=2\.0.*'gamma'"):
        tune_trainer({"gamma": tune.grid_search([0.5, 2.0])}, **kwargs)
    with pytest.raises(ValueError, match="'view'"):
        tune_trainer({}, view="ego", **kwargs)
    with pytest.raises(ValueError, match="grace_agent_steps"):
        tune_trainer({}, grace_agent_steps=200, **kwargs)
    assert not list(tmp_path.iterdir())


def test_cli_maps_its_arguments_onto_tune_trainer(monkeypatch, tmp_path):
    import deepig.tune as dtune

    seen = {}

    def fake(space, **kwargs):
        seen.update(space=space, **kwargs)
        raise RuntimeError("stop here")

    monkeypatch.setattr(dtune, "tune_trainer", fake)
    parser = argparse.ArgumentParser(prog="deepig")
    dtune.add_tune_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(
        [
            "tune",
            "--agent-steps",
            "2000000",
            "--seeds",
            "0",
            "1",
            "2",
            "--out",
            str(tmp_path),
            "--grid",
            "entropy_coef=0.01,0.001",
            "gamma=0.7,0.95",
            "--grid",
            "tmax=5,20",
            "--set",
            "view=egocentric",
            "rows=8",
            "eval_greedy=false",
            "--grace-agent-steps",
            "500000",
            "--address",
            "auto",
        ]
    )
    assert dtune.cli_tune(args) == 1
    assert seen["space"] == {
        "entropy_coef": tune.grid_search([0.01, 0.001]),
        "gamma": tune.grid_search([0.7, 0.95]),
        "tmax": tune.grid_search([5, 20]),
    }
    assert isinstance(seen["space"]["tmax"]["grid_search"][0], int)
    assert (seen["view"], seen["rows"], seen["eval_greedy"]) == ("egocentric", 8, False)
    assert seen["agent_steps"] == 2_000_000 and seen["seeds"] == (0, 1, 2)
    assert seen["grace_agent_steps"] == 500_000 and seen["address"] == "auto"
    assert seen["scheduler"] == "asha" and seen["max_concurrent"] is None
    with pytest.raises(ValueError, match="rows: expected int"):
        dtune.parse_assignments(["rows=5.5"], grid=False)
    with pytest.raises(ValueError, match="KEY=VALUE"):
        dtune.parse_assignments(["gamma"], grid=True)


def test_trials_see_a_task_registered_in_the_driver(tmp_path):
    """Tune's trials run in other processes: a register_task task reaches them."""
    from deepig import datasets
    from deepig.tune import tune_trainer

    fields = np.random.default_rng(0).uniform(size=(4, 5, 5))
    name = datasets.register_task("tune_fields", fields, source="unit", rows=5, cols=5)
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        results = tune_trainer(
            {"lr": 1e-3},
            task=name,
            agent_steps=2_000,
            seeds=(0,),
            threads=2,
            units=2,
            eval_interval=0.5,
            eval_episodes=4,
            out=tmp_path,
            name="user_task",
            verbose=0,
            obs_height=10,
            obs_width=10,
        )
    finally:
        if started:
            ray.shutdown()
        datasets.unregister_task(name)
    (trial,) = results.trials
    assert trial["status"] == "done", trial["error"]
