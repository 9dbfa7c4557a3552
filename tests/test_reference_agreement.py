"""The C++ core agrees, step by step, with the independent plain-NumPy reference."""

import deepig
import numpy as np
import pytest
from numpy_reference import ReferenceEnv, viridis_gray_lut

CASES = [
    dict(num_robots=1),
    dict(num_robots=4),
    dict(num_robots=3, reward_mode="team"),
    dict(num_robots=4, eta=1.5),
    dict(num_robots=2, generator="gaussian"),
    dict(num_robots=3, render="estimate", generator="gp"),
    dict(num_robots=3, rows=7, cols=13, obs_height=30, obs_width=50, nt=60),
    dict(num_robots=2, rows=3, cols=3, obs_height=9, obs_width=9, nt=30, delta=0.3, eta=0.3),
    dict(num_robots=1, view="egocentric"),
    dict(num_robots=4, view="egocentric", eta=1.5),
    dict(num_robots=3, rows=7, cols=13, obs_height=30, obs_width=50, nt=60, view="egocentric"),
    dict(num_robots=2, rows=3, cols=3, obs_height=5, obs_width=7, nt=30, view="egocentric"),
    dict(num_robots=3, render="estimate", generator="gp", view="egocentric"),
    dict(num_robots=4, others="ranked"),
    dict(num_robots=3, view="egocentric", others="ranked", eta=1.5),
    dict(num_robots=2, rows=3, cols=3, obs_height=5, obs_width=7, nt=30, others="ranked"),
    dict(num_robots=3, eta=1.5, auc_weighted_reward=True),
    dict(num_robots=2, reward_mode="team", nt=40, auc_weighted_reward=True),
    dict(num_robots=4, eta=1.5, collision_penalty=3.5, auc_weighted_reward=True),
    dict(num_robots=3, reward_mode="team", eta=1.5, collision_penalty=0.25),
]


def _reference_for(config: deepig.Config) -> ReferenceEnv:
    return ReferenceEnv(
        config.rows,
        config.cols,
        config.num_robots,
        nt=config.nt,
        delta=config.delta,
        eta=config.eta,
        phi=config.phi,
        reward_mode=config.reward_mode,
        obs_height=config.obs_height,
        obs_width=config.obs_width,
        render=config.render,
        view=config.view,
        others=config.others,
        auc_weighted_reward=config.auc_weighted_reward,
        collision_penalty=config.collision_penalty,
    )


@pytest.mark.parametrize("case", CASES, ids=lambda c: ",".join(f"{k}={v}" for k, v in c.items()))
def test_world_matches_numpy_reference(case):
    config = deepig.make_config(**case)
    world = deepig.World(config)
    ref = _reference_for(config)
    rng = np.random.default_rng(0)
    collisions = 0
    for episode in range(2):
        world.reset(seed=100 + episode)
        ref_obs = ref.reset(world.field, world.positions, z=world.measurements)
        np.testing.assert_array_equal(world.observations(), ref_obs)
        while not world.truncated:
            actions = rng.integers(0, 4, config.num_robots)
            world.step(actions)
            obs, rewards, nrmse, collided, truncated = ref.step(actions)
            np.testing.assert_array_equal(world.positions, ref.positions)
            np.testing.assert_array_equal(world.observations(), obs)
            np.testing.assert_allclose(world.rewards, rewards, rtol=0, atol=1e-6)
            assert world.nrmse == pytest.approx(nrmse, abs=1e-12)
            np.testing.assert_array_equal(world.collided, collided)
            collisions += int(np.sum(collided))
            assert world.truncated == truncated
            np.testing.assert_allclose(world.estimate, ref.estimate, rtol=0, atol=1e-12)
    if "collision_penalty" in case:  # the penalty was paid, not only configured
        assert collisions > 0


def test_noisy_measurements_match_reference_given_the_same_noise():
    """With noise, the reference is fed the C++ measurements (z = p + noise)."""
    config = deepig.make_config(num_robots=3, noise_std=0.5, nt=80, generator="gaussian")
    world = deepig.World(config)
    ref = _reference_for(config)
    rng = np.random.default_rng(1)
    for seed in range(3):
        world.reset(seed=seed)
        obs = ref.reset(world.field, world.positions, z=world.measurements)
        np.testing.assert_array_equal(world.observations(), obs)
        while not world.truncated:
            actions = rng.integers(0, 4, config.num_robots)
            world.step(actions)
            obs, rewards, nrmse, _, _ = ref.step(actions, z=world.measurements)
            np.testing.assert_array_equal(world.observations(), obs)
            np.testing.assert_allclose(world.rewards, rewards, atol=1e-6)
            assert world.nrmse == pytest.approx(nrmse, abs=1e-12)


def test_vec_env_matches_numpy_reference():
    vec = deepig.VecEnv(num_envs=3, num_threads=2, num_robots=3, nt=50)
    refs = [_reference_for(vec.config) for _ in range(3)]
    obs, info = vec.reset(seed=7)
    for i, ref in enumerate(refs):
        np.testing.assert_array_equal(obs[i], ref.reset(vec.field(i), info["positions"][i]))
    rng = np.random.default_rng(2)
    for _ in range(49):
        actions = rng.integers(0, 4, (3, 3))
        obs, rewards, _, truncated, info = vec.step(actions)
        for i, ref in enumerate(refs):
            r_obs, r_rew, r_nrmse, _, r_trunc = ref.step(actions[i])
            np.testing.assert_array_equal(obs[i], r_obs)
            np.testing.assert_allclose(rewards[i], r_rew, atol=1e-6)
            assert info["nrmse"][i] == pytest.approx(r_nrmse, abs=1e-12)
            assert not truncated[i] and not r_trunc


def test_cpp_viridis_gray_lut_equals_opencv_python():
    """One measured cell renders as LUT[128] (v = 0.5): check every level via the renderer."""
    lut = viridis_gray_lut()
    config = deepig.make_config(rows=1, cols=256, obs_height=1, obs_width=256, num_robots=1, nt=300)
    world = deepig.World(config)
    field = np.arange(256, dtype=float)[None, :]
    world.reset_to(field, [[0, 0]])
    for _ in range(255):
        world.step([3])
    img = world.observations()[0, 0, 0]
    # Pixel c shows cell c normalised over [0, 255]: level c (robot bar on the last cell).
    np.testing.assert_array_equal(img[:255], lut[:255])
