"""Distributed MR-A3C on a local Ray instance, and its two C++ halves without Ray.

One short run with two workers serves several checks (updates from both workers, the
learning curve, a loadable checkpoint, a worker killed mid-run that Ray restarts while
training goes on); a second run resumes from its checkpoint.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import deepig
import numpy as np
import pytest
from deepig import _core
from deepig.curves import read_learning_curve

# A small task keeps rollouts and evaluations fast (8 x 8 observations, 12-step episodes).
SMALL = dict(rows=6, cols=6, nt=12, obs_height=8, obs_width=8)
# The trainers get the paper preset: these tests are about the distributed machinery, and
# the tuned preset's egocentric view needs observations of at least 11 x 11 here.
TRAIN = dict(SMALL, preset="paper")
# The Ray trainer's curve: the local trainer's first six columns (docs/distributed.md).
CURVE_HEADER = "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate"


# ----------------------------------------------------------------------------------
# The C++ halves, without Ray.


def _small_config(robots: int = 2) -> _core.Config:
    return deepig.make_config(num_robots=robots, **SMALL)


def test_adam_options_split_table_i_with_the_rollout_options():
    """The server takes exactly the C++ trainer's Adam options, every one a Table I name;
    the workers take the rest of Table I."""
    from deepig import distributed

    adam = _core.adam_option_names()
    assert set(adam) == {"lr", "beta1", "beta2", "eps"}
    assert set(adam) <= set(deepig.TABLE_I)
    assert set(distributed._ROLLOUT_OPTIONS) == set(deepig.TABLE_I) - set(adam)
    _core.ParameterServer(**{k: deepig.TABLE_I[k] for k in adam})
    with pytest.raises(TypeError, match="unknown ParameterServer option 'gamma'"):
        _core.ParameterServer(gamma=0.9)  # a rollout option, refused by the server


def test_first_adam_step_moves_every_parameter_with_a_gradient_by_lr():
    """A pushed gradient reaches the shared Adam: Adam's first step is lr * sign(g)."""
    server = _core.ParameterServer(8, 8, seed=0, lr=1e-3)
    worker = _core.GradientWorker(_small_config(), index=0, units_per_thread=2, tmax=5)
    before = server.params()
    worker.set_params(before)
    grad, agent_steps, episodes, loss = worker.rollout()
    assert grad.dtype == np.float32 and grad.shape == (server.num_params,)
    assert agent_steps == 5 * 2 * 2 and episodes == 0 and np.isfinite(loss)
    assert np.linalg.norm(grad) <= 50.0 * (1 + 1e-5)  # clipped to Table I's norm
    assert server.apply(grad, agent_steps, episodes) == 1
    step = server.params() - before
    # |step| = lr |g| / (|g| + eps) with eps = 1e-8: lr wherever |g| >> eps, 0 where g = 0.
    clear = np.abs(grad) > 1e-5
    assert clear.sum() > 1000
    np.testing.assert_allclose(np.abs(step[clear]), 1e-3, rtol=1e-2)
    assert np.all(np.sign(step[clear]) == -np.sign(grad[clear]))
    assert np.all(step[grad == 0] == 0)
    assert (server.updates, server.env_steps, server.episodes) == (1, agent_steps, 0)


def test_rollouts_follow_the_parameters_and_count_episodes():
    config = _small_config()
    server = _core.ParameterServer(8, 8, seed=1)
    a = _core.GradientWorker(config, index=0, units_per_thread=2, tmax=5)
    b = _core.GradientWorker(config, index=0, units_per_thread=2, tmax=5)
    a.set_params(server.params())
    b.set_params(server.params() * 1.5)
    ga, _, _, _ = a.rollout()
    gb, _, _, _ = b.rollout()
    assert np.linalg.norm(ga - gb) > 1e-3 * np.linalg.norm(ga)
    # Episodes of nt = 12 with tmax = 5: rollouts of 5, 5 and 2 steps, then a reset.
    results = [a.rollout() for _ in range(2)]
    assert [r[1] for r in results] == [5 * 4, 2 * 4]
    assert [r[2] for r in results] == [0, 2]


def test_server_checkpoint_is_the_trainers_format(tmp_path):
    server = _core.ParameterServer(8, 8, seed=4, metadata=json.dumps({"task": "boxes"}))
    worker = _core.GradientWorker(_small_config(), index=1, units_per_thread=1, tmax=4)
    for _ in range(3):
        worker.set_params(server.params())
        grad, steps, episodes, _ = worker.rollout()
        server.apply(grad, steps, episodes)
    server.wall_seconds = 3.5
    path = tmp_path / "server.ckpt"
    server.save(str(path))
    policy = deepig.Policy.load(path)
    np.testing.assert_array_equal(policy.params, server.params())
    assert policy.metadata["updates"] == 3 and policy.metadata["task"] == "boxes"
    trainer = deepig.Trainer(
        robots=2, agent_steps=100, progress=False, eval_episodes=1, resume=path, **TRAIN
    )
    assert trainer.updates == 3
    np.testing.assert_array_equal(trainer.policy().params, server.params())
    again = _core.ParameterServer(8, 8, seed=0)
    again.resume(str(path))
    assert (again.updates, again.env_steps, again.wall_seconds) == (3, server.env_steps, 3.5)


def test_bad_input_is_a_value_error_naming_the_parameter(tmp_path):
    config = _small_config()
    server = _core.ParameterServer(8, 8)
    worker = _core.GradientWorker(config, units_per_thread=1, tmax=3)
    with pytest.raises(ValueError, match="set_params"):
        worker.rollout()
    with pytest.raises(ValueError, match="params has 3 values"):
        worker.set_params(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="params contains NaN"):
        worker.set_params(np.full(server.num_params, np.nan, np.float32))
    with pytest.raises(ValueError, match="params must be 1-D"):
        worker.set_params(np.zeros((2, 3), np.float32))
    with pytest.raises(ValueError, match="grad has"):
        server.apply(np.zeros(5, np.float32))
    with pytest.raises(ValueError, match="agent_steps"):
        server.apply(np.zeros(server.num_params, np.float32), -1)
    with pytest.raises(ValueError, match="'tmax'"):
        _core.GradientWorker(config, tmax=0)
    with pytest.raises(ValueError, match="'max_grad_norm'"):
        _core.GradientWorker(config, max_grad_norm=-1.0)
    with pytest.raises(ValueError, match="index"):
        _core.GradientWorker(config, index=-1)
    with pytest.raises(ValueError, match="seed"):
        _core.GradientWorker(config, seed=-1)
    with pytest.raises(ValueError, match="'lr'"):
        _core.ParameterServer(8, 8, lr=0.0)
    with pytest.raises(ValueError, match="wall_seconds"):
        server.wall_seconds = -1.0
    with pytest.raises(ValueError, match="cannot open checkpoint"):
        server.resume(str(tmp_path / "missing.ckpt"))
    # The driver checks everything before it touches Ray.
    from deepig.distributed import DistributedTrainer

    with pytest.raises(ValueError, match="budget"):
        DistributedTrainer(workers=2)
    with pytest.raises(ValueError, match="workers"):
        DistributedTrainer(workers=0, minutes=1)
    with pytest.raises(ValueError, match="resume"):
        DistributedTrainer(minutes=1, resume=tmp_path / "missing.ckpt")
    with pytest.raises(ValueError, match="'tmax'"):
        DistributedTrainer(minutes=1, tmax=0)
    with pytest.raises(ValueError, match="threads"):
        DistributedTrainer(minutes=1, threads=4)
    with pytest.raises(ValueError, match="shield: the collision shield is an option of the local"):
        DistributedTrainer(minutes=1, shield=True)
    with pytest.raises(ValueError, match="shield_penalty: the collision shield is an option"):
        DistributedTrainer(minutes=1, shield_penalty=1.0)
    with pytest.raises(ValueError, match="shield_rule: the collision shield is an option"):
        DistributedTrainer(minutes=1, shield_rule="positions")
    with pytest.raises(ValueError, match="avoidance_coef: learned avoidance is an option"):
        DistributedTrainer(minutes=1, avoidance_coef=0.5)
    with pytest.raises(ValueError, match="imitation_coef: teacher-guided training is an"):
        DistributedTrainer(minutes=1, imitation_coef=0.5)
    with pytest.raises(ValueError, match="imitation_teacher: teacher-guided training is an"):
        DistributedTrainer(minutes=1, imitation_teacher="meander")
    with pytest.raises(ValueError, match="imitation_coef: .*preset='teacher' turns it on"):
        DistributedTrainer(minutes=1, preset="teacher")
    with pytest.raises(ValueError, match="avoidance_rule: learned avoidance is an option"):
        DistributedTrainer(minutes=1, avoidance_rule="moves")
    with pytest.raises(ValueError, match="hidden: this run.s network has an LSTM of 64 units"):
        DistributedTrainer(minutes=1, hidden=64)
    with pytest.raises(ValueError, match="channels: this run.s network has 64 filters"):
        DistributedTrainer(minutes=1, channels=64)
    other = tmp_path / "16x16.ckpt"
    _core.ParameterServer(16, 16).save(str(other))
    with pytest.raises(ValueError, match="resume: checkpoint is for another architecture"):
        DistributedTrainer(minutes=1, resume=other, **TRAIN)


# ----------------------------------------------------------------------------------
# On Ray.


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    started = not ray.is_initialized()
    if started:
        ray.init(num_cpus=3, include_dashboard=False, log_to_driver=False)
    yield ray
    if started:
        ray.shutdown()


class _KillOneWorker:
    """Progress callback: kills worker 1 once both workers have pushed, then stops the
    run once the restarted worker has pushed again (or the budget ends it)."""

    def __init__(self, ray: Any, no_restart: bool = False) -> None:
        self.ray = ray
        self.no_restart = no_restart
        self.trainer: Any = None
        self.at_kill: dict[int, int] = {}
        self.total_at_kill = 0
        self.kill_time = 0.0

    def __call__(self, p: dict[str, Any]) -> bool:
        by_worker = p["updates_by_worker"]
        if not self.at_kill:
            if len(by_worker) == 2 and min(by_worker.values()) >= 5:
                self.at_kill = dict(by_worker)
                self.total_at_kill = p["updates"]
                self.kill_time = time.monotonic()
                self.ray.kill(self.trainer.workers[1], no_restart=self.no_restart)
            return True
        restarted = p["incarnations"].get(1, 1) >= 2
        return not (restarted and by_worker[1] >= self.at_kill[1] + 5)


@pytest.fixture(scope="module")
def first_run(local_ray, tmp_path_factory):
    from deepig.distributed import DistributedTrainer

    out = tmp_path_factory.mktemp("ray_run")
    killer = _KillOneWorker(local_ray)
    trainer = DistributedTrainer(
        workers=2,
        robots=2,
        units=2,
        # A ceiling: the callback ends the run once the checks can be made (seconds on an
        # idle machine; a loaded one may need a minute for Ray to restart the worker).
        minutes=3.0,
        out=out,
        eval_interval=1.0,
        eval_episodes=3,
        checkpoint_minutes=0.02,
        progress=killer,
        **TRAIN,
    )
    killer.trainer = trainer
    start = time.monotonic()
    policy = trainer.train()
    return {
        "trainer": trainer,
        "policy": policy,
        "out": out,
        "killer": killer,
        "seconds": time.monotonic() - start,
    }


def test_updates_come_from_both_workers(first_run):
    stats = first_run["trainer"].stats
    by_worker = stats["updates_by_worker"]
    assert set(by_worker) == {0, 1}
    assert by_worker[0] > 0 and by_worker[1] > 0
    assert sum(by_worker.values()) == stats["updates"]
    assert stats["env_steps"] > 0 and stats["episodes"] > 0


def test_a_killed_worker_is_restarted_and_training_goes_on(first_run):
    killer, stats = first_run["killer"], first_run["trainer"].stats
    assert killer.at_kill, "the run ended before both workers had pushed"
    assert stats["incarnations"][1] >= 2, "Ray did not restart worker 1"
    assert stats["incarnations"][0] == 1
    # The restarted worker pushed again, and the other one never stopped.
    assert stats["updates_by_worker"][1] >= killer.at_kill[1] + 5
    assert stats["updates_by_worker"][0] > killer.at_kill[0]
    assert stats["updates"] > killer.total_at_kill
    assert first_run["seconds"] < 170  # ended by the callback, not the 180 s ceiling


def test_a_worker_that_cannot_be_restarted_is_replaced(local_ray):
    from deepig.distributed import DistributedTrainer

    killer = _KillOneWorker(local_ray, no_restart=True)
    trainer = DistributedTrainer(
        workers=2,
        robots=1,
        units=2,
        minutes=3.0,  # a ceiling, as above
        eval_interval=100.0,
        eval_episodes=0,
        max_restarts=0,
        progress=killer,
        **TRAIN,
    )
    killer.trainer = trainer
    start = time.monotonic()
    trainer.train()
    stats = trainer.stats
    assert killer.at_kill, "the run ended before both workers had pushed"
    assert trainer.worker_failures == 1  # the driver saw it die and started another
    assert stats["incarnations"] == {0: 1, 1: 2}
    assert stats["updates_by_worker"][1] >= killer.at_kill[1] + 5
    assert stats["updates_by_worker"][0] > killer.at_kill[0]
    assert time.monotonic() - start < 170  # ended by the callback, not the ceiling


def test_an_error_in_the_callback_saves_and_frees_the_cluster(local_ray, tmp_path):
    from deepig.distributed import DistributedTrainer

    def fail(p: dict[str, Any]) -> bool:
        if p["updates"] >= 3:
            raise RuntimeError("callback failed")
        return True

    trainer = DistributedTrainer(
        workers=2, units=1, minutes=0.5, out=tmp_path, eval_episodes=0, progress=fail, **TRAIN
    )
    with pytest.raises(RuntimeError, match="callback failed"):
        trainer.train()
    assert deepig.Policy.load(tmp_path / "checkpoint.ckpt").metadata["updates"] >= 3
    deadline = time.monotonic() + 10
    while local_ray.available_resources().get("CPU", 0) < 3 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert local_ray.available_resources().get("CPU", 0) == 3  # no actor left behind


def test_learning_curve_is_written_in_the_trainers_format(first_run):
    path = first_run["out"] / "learning_curve.csv"
    assert path.read_text().splitlines()[0] == CURVE_HEADER
    curve = read_learning_curve(path)
    assert len(curve["updates"]) >= 3  # start, at least one interval, end
    assert curve["updates"][0] == 0
    assert curve["updates"][-1] == first_run["trainer"].stats["updates"]
    assert all(np.diff(curve["updates"]) >= 0) and all(np.diff(curve["wall_seconds"]) >= 0)
    assert all(a > 0 for a in curve["mean_auc"])
    # `deepig plot-curve` reads the run directory.
    from deepig.cli import main

    assert main(["plot-curve", str(first_run["out"]), "--reference", "random"]) == 0
    assert (first_run["out"] / "learning_curve.png").stat().st_size > 0


def test_checkpoint_loads_as_the_returned_policy(first_run):
    loaded = deepig.Policy.load(first_run["out"] / "checkpoint.ckpt")
    np.testing.assert_array_equal(loaded.params, first_run["policy"].params)
    assert loaded.metadata["updates"] == first_run["trainer"].stats["updates"]
    assert loaded.metadata["robots"] == 2
    obs = np.zeros((3, 1, 8, 8), np.float32)
    actions, _ = loaded.act(obs, loaded.initial_state(3))
    assert actions.shape == (3,)


def test_resume_continues_the_counters(first_run, tmp_path):
    from deepig.distributed import train

    first = first_run["trainer"].stats
    checkpoint = Path(first_run["out"]) / "checkpoint.ckpt"
    out = tmp_path / "resumed"
    policy = train(
        workers=2,
        robots=2,
        units=2,
        agent_steps=1500,
        out=out,
        resume=checkpoint,
        eval_interval=30.0,
        eval_episodes=2,
        progress=False,
        **TRAIN,
    )
    curve = read_learning_curve(out / "learning_curve.csv")
    assert curve["updates"][0] == first["updates"]
    assert curve["env_steps"][0] == first["env_steps"]
    assert abs(curve["wall_seconds"][0] - first["wall_seconds"]) <= 1e-3  # CSV rounding
    assert curve["updates"][-1] > first["updates"]
    assert curve["env_steps"][-1] >= first["env_steps"] + 1500
    resumed = deepig.Policy.load(out / "checkpoint.ckpt")
    assert resumed.metadata["updates"] == curve["updates"][-1]
    np.testing.assert_array_equal(resumed.params, policy.params)


def test_workers_get_the_rasters_of_a_task_registered_in_the_driver(local_ray, tmp_path):
    """Ray workers are other processes: a register_task task reaches them with the spec."""
    from deepig import datasets
    from deepig.distributed import DistributedTrainer

    fields = np.random.default_rng(1).uniform(size=(3, 8, 8))
    name = datasets.register_task("ray_fields", fields, source="unit", rows=6, cols=6)
    try:
        trainer = DistributedTrainer(
            task=name,
            workers=2,
            units=2,
            agent_steps=2_000,
            out=tmp_path,
            eval_interval=100.0,
            eval_episodes=2,
            progress=False,
            **{k: v for k, v in TRAIN.items() if k not in ("rows", "cols")},
        )
        trainer.train()
    finally:
        datasets.unregister_task(name)
    assert trainer.agent_steps_done >= 2_000
    meta = json.loads((tmp_path / "config.json").read_text())
    assert meta["task"] == name
    assert meta["dataset"]["sha256"] == datasets.fingerprint(fields)
