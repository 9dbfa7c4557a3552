"""The RL-library adapters (issue 6): SB3, RLlib, TorchRL, Gymnasium registration.

Each library is skipped where it is missing (``make deps`` installs all of them); every
test that trains or collects really does so, briefly, and checks what came out.
"""

import subprocess
import sys

import deepig
import numpy as np
import pytest


def test_import_deepig_imports_no_rl_library():
    code = (
        "import sys, deepig, deepig.adapters; "
        "bad = [m for m in ('stable_baselines3', 'ray', 'torchrl') if m in sys.modules]; "
        "assert not bad, bad"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


# --- Gymnasium ---------------------------------------------------------------------------


def test_gymnasium_make_single_robot_replays_parallel_env():
    gymnasium = pytest.importorskip("gymnasium")
    env = gymnasium.make("deepig/DeepIG-v0", generator="gaussian", nt=30)
    obs, info = env.reset(seed=11)
    ref = deepig.parallel_env(generator="gaussian", nt=30)
    ref_obs, _ = ref.reset(seed=11)
    np.testing.assert_array_equal(obs, ref_obs["robot_0"])
    assert env.observation_space.contains(obs)
    actions = [3, 2, 2, 1, 0, 3, 3, 2] * 4
    for t, a in enumerate(actions[:30]):
        obs, reward, terminated, truncated, info = env.step(a)
        r_obs, r_rew, _, r_trunc, _ = ref.step({"robot_0": a})
        np.testing.assert_array_equal(obs, r_obs["robot_0"])
        assert reward == r_rew["robot_0"] and not terminated
        assert truncated == (t == 29)
    assert info["episode_auc"] == pytest.approx(ref.world.auc)
    with pytest.raises(ValueError, match="num_robots must be 1"):
        gymnasium.make("deepig/DeepIG-v0", num_robots=2)


def test_sb3_env_checker_accepts_the_gymnasium_env():
    pytest.importorskip("stable_baselines3")
    from deepig.adapters.gym import DeepIGEnv
    from stable_baselines3.common.env_checker import check_env

    check_env(DeepIGEnv(nt=20), warn=True)


# --- Stable-Baselines3 -------------------------------------------------------------------


def _sb3():
    pytest.importorskip("stable_baselines3")
    from deepig.adapters import sb3

    return sb3


def test_sb3_vec_env_spaces_seeds_and_lossless_uint8():
    sb3 = _sb3()
    from stable_baselines3.common.preprocessing import is_image_space

    env = sb3.SB3VecEnv(num_envs=3, num_threads=1, num_robots=2, generator="boxes")
    assert env.num_envs == 6
    assert is_image_space(env.observation_space, check_channels=True)
    assert env.observation_space.shape == (1, 42, 42) and env.action_space.n == 4
    env.seed(100)
    obs = env.reset()
    assert obs.shape == (6, 1, 42, 42) and obs.dtype == np.uint8
    for b in range(3):  # environment b was seeded with 100 + b, slot b * 2 + n is robot n
        ref, _ = deepig.parallel_env(num_robots=2, generator="boxes").reset(seed=100 + b)
        for n in range(2):
            np.testing.assert_array_equal(obs[b * 2 + n] / np.float32(255), ref[f"robot_{n}"])
    # The same step through the float32 mode (C++ writes into the adapter's buffers).
    fenv = sb3.SB3VecEnv(num_envs=3, num_threads=1, num_robots=2, observation="float32")
    fenv.seed(100)
    np.testing.assert_array_equal(fenv.reset(), obs / np.float32(255))
    rng = np.random.default_rng(0)
    prev = obs.copy()
    for _ in range(5):
        a = rng.integers(0, 4, 6)
        o, r, d, _ = env.step(a)
        fo, fr, fd, _ = fenv.step(a)
        np.testing.assert_array_equal(fo, o / np.float32(255))
        np.testing.assert_array_equal(r, fr)
        assert not d.any()
    assert not np.array_equal(prev, o)
    # SB3 stores the previous observation after stepping: it must survive one more step.
    kept, snapshot = o, o.copy()
    o2, *_ = env.step(rng.integers(0, 4, 6))
    np.testing.assert_array_equal(kept, snapshot)
    assert not np.array_equal(o2, snapshot)


def test_sb3_vec_env_episode_end_infos_and_autoreset():
    sb3 = _sb3()
    from stable_baselines3.common.vec_env import VecCheckNan

    inner = deepig.VecEnv(num_envs=2, num_threads=1, num_robots=2, nt=25)
    twin = deepig.VecEnv(num_envs=2, num_threads=1, num_robots=2, nt=25)  # stepped alongside
    env = VecCheckNan(sb3.SB3VecEnv(inner), raise_exception=True)
    env.seed(7)
    env.reset()
    twin.reset(seed=7)
    rng = np.random.default_rng(1)
    returns = np.zeros(4)
    prev_obs = None
    for t in range(25):
        actions = rng.integers(0, 4, 4)
        obs, rewards, dones, infos = env.step(actions)
        twin.step(actions.reshape(2, 2))
        assert rewards.shape == (4,) and rewards.dtype == np.float32
        returns += rewards
        assert len(infos) == 4 and all(isinstance(i, dict) for i in infos)
        if t < 24:
            assert not dones.any() and not any(infos)
            prev_obs = obs.copy()
    assert dones.all()
    final = inner.core.final_observations
    for slot, info in enumerate(infos):
        b, n = divmod(slot, 2)
        assert info["TimeLimit.truncated"] is True
        np.testing.assert_array_equal(info["terminal_observation"] / np.float32(255), final[b, n])
        assert info["episode"]["l"] == 25
        assert info["episode"]["r"] == pytest.approx(returns[slot], abs=1e-5)
        assert info["episode_auc"] == pytest.approx(inner.core.episode_auc[b])
    # Same-step autoreset: the observation is the next episode's first, not the last one.
    terminal = np.stack([i["terminal_observation"] for i in infos])
    assert not np.array_equal(obs, terminal) and not np.array_equal(prev_obs, terminal)
    np.testing.assert_array_equal(obs / np.float32(255), twin.observations.reshape(4, 1, 42, 42))


def test_sb3_vec_env_bad_input():
    sb3 = _sb3()
    with pytest.raises(ValueError, match="observation"):
        sb3.SB3VecEnv(num_envs=1, observation="rgb")
    with pytest.raises(ValueError, match="autoreset"):
        sb3.SB3VecEnv(deepig.VecEnv(num_envs=1, autoreset=False))
    with pytest.raises(ValueError, match="config fields"):
        sb3.SB3VecEnv(deepig.VecEnv(num_envs=1), rows=8)
    with pytest.raises(TypeError, match="env must be"):
        sb3.SB3VecEnv("boxes")
    env = sb3.SB3VecEnv(num_envs=2, num_threads=1)
    env.reset()
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(np.zeros(3, int))
    with pytest.raises(ValueError, match="not a valid action"):
        env.step(np.array([0, 7]))
    with pytest.raises(AttributeError, match="cannot set"):
        env.set_attr("rows", 3)
    with pytest.raises(ValueError, match="seed"):
        env.seed(-1)


def test_sb3_ppo_cnn_policy_trains_on_the_cpp_batch():
    sb3 = _sb3()
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecCheckNan

    torch.set_num_threads(2)
    env = VecCheckNan(
        sb3.SB3VecEnv(num_envs=4, num_threads=1, num_robots=2, generator="boxes"),
        raise_exception=True,
    )
    model = PPO(
        "CnnPolicy",
        env,
        n_steps=70,
        batch_size=140,
        n_epochs=2,
        policy_kwargs=dict(features_extractor_kwargs=dict(features_dim=64)),
        seed=0,
        device="cpu",
    )
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    model.learn(total_timesteps=4 * 560)  # 4 rollouts of 8 slots x 70 steps
    after = model.policy.state_dict()
    moved = [k for k in before if not torch.equal(before[k], after[k])]
    assert "features_extractor.cnn.0.weight" in moved and "action_net.weight" in moved
    logged = model.logger.name_to_value
    assert np.isfinite(logged["train/loss"]) and logged["train/n_updates"] > 0
    assert logged["train/approx_kl"] > 0  # the policy changed during the last update
    # Episode stats reached SB3's logger through infos["episode"] (one per slot per episode).
    assert len(model.ep_info_buffer) == 8 * 2
    assert all(e["l"] == 140 for e in model.ep_info_buffer)
    # The trained policy acts on the adapter's observations.
    actions, _ = model.predict(env.reset(), deterministic=True)
    assert actions.shape == (8,) and set(actions.tolist()) <= {0, 1, 2, 3}


def test_sb3_deepig_cnn_extractor_matches_mr_a3c_trunk():
    sb3 = _sb3()
    import torch

    env = sb3.SB3VecEnv(num_envs=1, num_threads=1)
    ex = sb3.DeepIGCNN(env.observation_space)
    assert ex.features_dim == 288  # 3 x 3 x 32, as the MR-A3C network
    assert ex(torch.zeros(5, 1, 42, 42)).shape == (5, 288)
    assert sb3.DeepIGCNN(env.observation_space, features_dim=64).features_dim == 64
    with pytest.raises(ValueError, match="observation_space"):
        from gymnasium import spaces

        sb3.DeepIGCNN(spaces.Box(0, 1, (4,)))


# --- RLlib -------------------------------------------------------------------------------


def test_rllib_ppo_one_training_iteration():
    ray = pytest.importorskip("ray")
    pytest.importorskip("ray.rllib")
    import torch
    from deepig.adapters import rllib

    env = rllib.make_env({"num_robots": 2, "nt": 30})
    obs, _ = env.reset(seed=3)
    assert set(obs) == {"robot_0", "robot_1"} and obs["robot_0"].shape == (42, 42, 1)
    ref, _ = deepig.parallel_env(num_robots=2, nt=30).reset(seed=3)
    np.testing.assert_array_equal(obs["robot_1"][:, :, 0], ref["robot_1"][0])
    with pytest.raises(ValueError, match="minibatch_size"):
        rllib.ppo_config(train_batch_size=10, minibatch_size=20)
    with pytest.raises(ValueError, match="num_robots"):
        rllib.ppo_config(num_robots=0)

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, ignore_reinit_error=True)
    try:
        algo = rllib.ppo_config(
            num_robots=2,
            rollout_fragment_length=60,
            train_batch_size=120,
            minibatch_size=60,
            num_epochs=1,
            nt=30,
        ).build_algo()
        module = algo.get_module(rllib.SHARED_POLICY)
        before = {k: v.detach().clone() for k, v in module.state_dict().items()}
        result = algo.train()
        after = algo.get_module(rllib.SHARED_POLICY).state_dict()
        assert any(not torch.equal(before[k], after[k]) for k in before)
        runners = result["env_runners"]
        assert runners["num_agent_steps_sampled_lifetime"]["robot_0"] >= 60
        assert runners["num_agent_steps_sampled_lifetime"]["robot_1"] >= 60
        assert set(runners["module_episode_returns_mean"]) == {rllib.SHARED_POLICY}
        assert np.isfinite(result["learners"][rllib.SHARED_POLICY]["total_loss"])
        algo.stop()
    finally:
        ray.shutdown()


# --- TorchRL -----------------------------------------------------------------------------


def test_torchrl_rollout_and_collector_shapes():
    pytest.importorskip("torchrl")
    import torch
    from deepig.adapters import torchrl as trl
    from torchrl.collectors import Collector
    from torchrl.envs.utils import RandomPolicy

    env = trl.make_env(num_robots=3, seed=5, nt=40)
    batch = env.rollout(40, break_when_any_done=False)
    assert batch.batch_size == torch.Size([40])
    assert batch["robot", "observation"].shape == (40, 3, 1, 42, 42)
    assert batch["robot", "observation"].dtype == torch.float32
    assert batch["robot", "action"].shape == (40, 3)
    assert batch["next", "robot", "reward"].shape == (40, 3, 1)
    done = batch["next", "done"].reshape(40)
    assert done.nonzero().flatten().tolist() == [39]
    auc = batch["next", "robot", "info", "episode_auc"]
    assert torch.isnan(auc[:39]).all() and torch.isfinite(auc[39]).all() and (auc[39] > 0).all()
    # TorchRL resets once with the seed while building its specs; rollout() resets again,
    # which continues the world's stream: the rollout is the stream's second episode.
    penv = deepig.parallel_env(num_robots=3, nt=40)
    penv.reset(seed=5)
    ref, _ = penv.reset()
    np.testing.assert_array_equal(batch["robot", "observation"][0, 2].numpy(), ref["robot_2"])
    for t in range(40):
        acts = batch["robot", "action"][t].tolist()
        _, rew, _, _, _ = penv.step({f"robot_{i}": a for i, a in enumerate(acts)})
        np.testing.assert_allclose(
            batch["next", "robot", "reward"][t, :, 0].numpy(), [rew[f"robot_{i}"] for i in range(3)]
        )

    collector = Collector(
        lambda: trl.make_env(num_robots=2, seed=1, nt=50),
        RandomPolicy(trl.make_env(num_robots=2, nt=50).full_action_spec),
        frames_per_batch=100,
        total_frames=200,
    )
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2
    for b in batches:
        assert b["robot", "observation"].shape == (100, 2, 1, 42, 42)
        assert int(b["next", "done"].sum()) == 2  # two 50-step episodes per batch
