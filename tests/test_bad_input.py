"""Bad input raises a clear ValueError/TypeError naming the problem and changes nothing."""

import deepig
import numpy as np
import pytest


def _snapshot(vec):
    core = vec.core
    return [
        np.array(x, copy=True)
        for x in (core.observations, core.rewards, core.nrmse, core.positions, core.steps)
    ]


def _assert_same(a, b):
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


BAD_ACTIONS = [
    (np.full((2, 3), 4), ValueError, r"actions\[0, 0\] = 4"),
    (np.array([[0, 0, 0], [0, -1, 0]]), ValueError, r"actions\[1, 1\] = -1"),
    (np.array([[0, 0, 0], [0, 0, np.nan]]), ValueError, "NaN"),
    (np.array([[0, 0, 0], [0, 0.5, 0]]), ValueError, "whole number"),
    (np.zeros((2, 2), int), ValueError, r"shape \(2, 3\)"),
    (np.zeros(6, int), ValueError, "shape"),
    (np.full((2, 3), "up"), TypeError, "dtype"),
    (np.zeros((2, 3), object), TypeError, "dtype"),
    (np.zeros((2, 3), bool), TypeError, "dtype"),
    (np.full((2, 3), 2**40), ValueError, "not a valid action"),
    ("left", TypeError, "dtype"),
]


@pytest.mark.parametrize("actions,error,match", BAD_ACTIONS)
def test_vec_env_bad_actions_leave_state_unchanged(actions, error, match):
    vec = deepig.VecEnv(num_envs=2, num_robots=3)
    vec.reset(seed=0)
    vec.step(np.ones((2, 3), int))
    before = _snapshot(vec)
    with pytest.raises(error, match=match):
        vec.step(actions)
    _assert_same(before, _snapshot(vec))
    vec.step(np.zeros((2, 3), int))  # still usable


def test_vec_env_accepts_whole_floats_and_lists():
    vec = deepig.VecEnv(num_envs=2, num_robots=3)
    vec.reset(seed=0)
    vec.step(np.full((2, 3), 2.0))
    vec.step([[0, 1, 2], [3, 2, 1]])
    vec.step(np.ones((2, 3), np.uint8))
    vec.step(np.ones((3, 2), np.int16).T)  # non-contiguous input is fine


@pytest.mark.parametrize(
    "out,error,match",
    [
        (np.zeros((2, 3, 1, 42, 42), np.float64), TypeError, "float32"),
        (np.zeros((2, 3, 1, 42, 41), np.float32), ValueError, "shape"),
        (np.zeros((2, 3, 1, 42, 84), np.float32)[..., ::2], ValueError, "C-contiguous"),
        ([0.0] * 10, TypeError, "numpy array"),
    ],
)
def test_vec_env_bad_output_buffers(out, error, match):
    vec = deepig.VecEnv(num_envs=2, num_robots=3)
    vec.reset(seed=0)
    before = _snapshot(vec)
    with pytest.raises(error, match=match):
        vec.step(np.zeros((2, 3), int), out=out)
    _assert_same(before, _snapshot(vec))


def test_vec_env_read_only_output_buffer():
    vec = deepig.VecEnv(num_envs=1, num_robots=1)
    vec.reset(seed=0)
    out = np.zeros((1, 1, 1, 42, 42), np.float32)
    out.flags.writeable = False
    with pytest.raises(ValueError, match="read-only"):
        vec.step([[0]], out=out)
    with pytest.raises(ValueError, match="read-only"):
        vec.step([[0]], out=vec.observations)  # our own views are read-only too


def test_step_before_reset_and_after_truncation():
    vec = deepig.VecEnv(num_envs=1, num_robots=1)
    with pytest.raises(ValueError, match="before reset"):
        vec.step([[0]])
    env = deepig.parallel_env(nt=2)
    with pytest.raises(ValueError, match="reset"):
        env.step({"robot_0": 0})
    env.reset(seed=0)
    env.step({"robot_0": 0})
    env.step({"robot_0": 0})
    world_t = env.world.t
    with pytest.raises(ValueError, match="truncated"):
        env.step({"robot_0": 0})
    assert env.world.t == world_t
    world = deepig.World(deepig.make_config(nt=1))
    world.reset(seed=0)
    world.step([0])
    with pytest.raises(ValueError, match="truncated"):
        world.step([0])


@pytest.mark.parametrize(
    "actions,error,match",
    [
        ({"robot_0": 4, "robot_1": 0}, ValueError, "robot_0 is 4"),
        ({"robot_0": -1, "robot_1": 0}, ValueError, "robot_0 is -1"),
        ({"robot_0": float("nan"), "robot_1": 0}, ValueError, "NaN"),
        ({"robot_0": 1.5, "robot_1": 0}, ValueError, "whole number"),
        ({"robot_0": "up", "robot_1": 0}, TypeError, "robot_0"),
        ({"robot_0": True, "robot_1": 0}, TypeError, "bool"),
        ({"robot_0": 0}, ValueError, "missing.*robot_1"),
        ({"robot_0": 0, "robot_1": 0, "robot_7": 0}, ValueError, "unknown.*robot_7"),
        ([0, 0], TypeError, "dict"),
    ],
)
def test_parallel_env_bad_actions(actions, error, match):
    env = deepig.parallel_env(num_robots=2)
    env.reset(seed=3)
    before = (env.world.positions, env.world.t, env.world.estimate)
    with pytest.raises(error, match=match):
        env.step(actions)
    after = (env.world.positions, env.world.t, env.world.estimate)
    for x, y in zip(before, after):
        np.testing.assert_array_equal(x, y)
    env.step({"robot_0": np.int64(1), "robot_1": np.array(2)})


@pytest.mark.parametrize(
    "kwargs,error,field",
    [
        (dict(rows=0), ValueError, "rows"),
        (dict(num_robots=101), ValueError, "num_robots"),
        (dict(eta=-1.0), ValueError, "eta"),
        (dict(noise_std=-0.5), ValueError, "noise_std"),
        (dict(obs_height=5), ValueError, "obs_height"),
        (dict(generator="plasma"), ValueError, "generator"),
        (dict(reward_mode="greedy"), ValueError, "reward_mode"),
        (dict(rows=2.5), TypeError, "rows"),
        (dict(rows="10"), TypeError, "rows"),
        (dict(seed=-1), ValueError, "seed"),
        (dict(robots=2), TypeError, "robots"),
        (dict(generator="dataset"), ValueError, "dataset"),
        (dict(generator="dataset", dataset=np.zeros((9, 30))), ValueError, "dataset"),
        (dict(generator="dataset", dataset=np.full((20, 20), np.nan)), ValueError, "NaN"),
        (
            dict(generator="dataset", dataset=[np.zeros((20, 20)), np.array([1.0, np.inf])]),
            ValueError,
            "dataset",
        ),
        (dict(generator="dataset", dataset="terrain.tif"), TypeError, "dataset"),
    ],
)
def test_bad_config_names_the_field(kwargs, error, field):
    for make in (deepig.parallel_env, lambda **k: deepig.VecEnv(num_envs=2, **k)):
        with pytest.raises(error, match=field):
            make(**kwargs)


def test_bad_seeds_and_sizes():
    with pytest.raises(ValueError, match="num_envs"):
        deepig.VecEnv(num_envs=0)
    with pytest.raises(TypeError, match="num_envs"):
        deepig.VecEnv(num_envs="4")
    with pytest.raises(ValueError, match="num_threads"):
        deepig.VecEnv(num_envs=2, num_threads=0)
    vec = deepig.VecEnv(num_envs=2)
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=-3)
    with pytest.raises(ValueError, match="one seed per environment"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(TypeError, match="seed"):
        vec.reset(seed="x")
    env = deepig.parallel_env()
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed=1.5)
    with pytest.raises(ValueError, match="render_mode"):
        deepig.parallel_env(render_mode="ascii")


def test_reset_to_bad_input():
    world = deepig.World(deepig.make_config(num_robots=2))
    field = np.zeros((10, 10))
    with pytest.raises(ValueError, match="same cell"):
        world.reset_to(field, [[0, 0], [0, 0]])
    with pytest.raises(ValueError, match="off the grid"):
        world.reset_to(field, [[0, 0], [10, 0]])
    with pytest.raises(ValueError, match="off the grid"):
        world.reset_to(field, [[0, 0], [-1, 0]])
    with pytest.raises(ValueError, match="NaN"):
        world.reset_to(np.full((10, 10), np.nan), [[0, 0], [1, 1]])
    with pytest.raises(ValueError, match="field must be"):
        world.reset_to(np.zeros((5, 10)), [[0, 0], [1, 1]])
