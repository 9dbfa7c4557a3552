"""The C++ MR-A3C trainer from Python: it learns, checkpoints, resumes, stops on Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import warnings

import deepig
import numpy as np
import pytest
from deepig.policy import Policy

SMALL = dict(rows=5, cols=5, nt=30, obs_height=10, obs_width=10)
HELD_OUT = 2_000_000_000


def _random_walk_auc(episodes, seed, **config):
    cfg = deepig.make_config(**config)
    world = deepig.World(cfg)
    rng = np.random.default_rng(0)
    aucs = []
    for s in range(seed, seed + episodes):
        world.reset(seed=s)
        while not world.truncated:
            world.step(rng.integers(0, 4, cfg.num_robots))
        aucs.append(world.auc)
    return np.array(aucs)


def test_short_training_beats_random_walk(tmp_path):
    trainer = deepig.Trainer(
        task="boxes",
        robots=1,
        minutes=0.75,
        threads=2,
        units=8,
        out=tmp_path,
        seed=1,
        eval_interval=5,
        eval_episodes=20,
        progress=False,
        lr=1e-3,
        **SMALL,
    )
    policy = trainer.train()
    learned = policy.evaluate(episodes=100, seed=HELD_OUT, greedy=True, **SMALL)["auc"]
    random = _random_walk_auc(100, HELD_OUT, **SMALL)
    # Clearly better: at least 10% lower mean AUC, and far outside the noise.
    assert learned.mean() < 0.9 * random.mean(), (learned.mean(), random.mean())
    se = np.sqrt(learned.var() / 100 + random.var() / 100)
    assert random.mean() - learned.mean() > 4 * se
    for name in ("checkpoint.ckpt", "learning_curve.csv", "learning_curve.png", "config.json"):
        assert (tmp_path / name).exists(), name
    curve = deepig.read_learning_curve(tmp_path / "learning_curve.csv")
    assert len(curve["mean_auc"]) >= 3 and curve["updates"][-1] > 0


def test_checkpoint_resume_and_rejections(tmp_path):
    t = deepig.Trainer(
        task="boxes",
        robots=2,
        agent_steps=2000,
        out=tmp_path,
        progress=False,
        eval_episodes=2,
        **SMALL,
    )
    t.train()
    ck = tmp_path / "checkpoint.ckpt"
    loaded = Policy.load(ck)
    np.testing.assert_array_equal(loaded.params, t.policy().params)
    assert loaded.metadata["task"] == "boxes" and loaded.metadata["updates"] == t.updates

    resumed = deepig.Trainer(
        task="boxes",
        robots=2,
        agent_steps=1000,
        resume=ck,
        progress=False,
        eval_episodes=2,
        **SMALL,
    )
    assert resumed.updates == t.updates
    resumed.train()
    assert resumed.updates > t.updates

    data = ck.read_bytes()
    (tmp_path / "short.ckpt").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated"):
        Policy.load(tmp_path / "short.ckpt")
    bad = bytearray(data)
    bad[len(bad) // 3] ^= 0xFF
    (tmp_path / "bad.ckpt").write_bytes(bytes(bad))
    with pytest.raises(ValueError, match="checksum"):
        Policy.load(tmp_path / "bad.ckpt")
    (tmp_path / "text.ckpt").write_text("not a checkpoint at all")
    with pytest.raises(ValueError, match="not a DeepIG checkpoint"):
        Policy.load(tmp_path / "text.ckpt")
    with pytest.raises(ValueError, match="another architecture"):
        deepig.Trainer(task="boxes", agent_steps=10, resume=ck, progress=False)  # 42x42 input


def test_resume_carries_what_the_network_saw_and_was_paid(tmp_path, capsys):
    """A resumed run keeps the checkpoint's ``others`` / ``reward_mode`` /
    ``auc_weighted_reward`` / ``collision_penalty`` unless the caller names them; a named
    different value wins, with a warning (docs/training.md, "Resuming")."""
    t = deepig.Trainer(
        task="boxes",
        robots=2,
        agent_steps=500,
        out=tmp_path,
        progress=False,
        eval_episodes=1,
        others="ranked",
        reward_mode="team",
        auc_weighted_reward=True,
        collision_penalty=4.0,
        **SMALL,
    )
    t.train()
    ck = tmp_path / "checkpoint.ckpt"
    kw = dict(task="boxes", robots=2, agent_steps=10, resume=ck, progress=False, **SMALL)
    carried = deepig.Trainer(**kw)
    c = deepig.config_dict(carried.env_config)
    assert (c["others"], c["reward_mode"], c["auc_weighted_reward"]) == ("ranked", "team", True)
    assert c["collision_penalty"] == 4.0
    assert "others='ranked' as the checkpoint was trained" in capsys.readouterr().err
    changed_note = "trained with others='ranked', this run uses others='alike'"
    with pytest.warns(UserWarning, match=changed_note):
        changed = deepig.Trainer(**kw, others="alike")
    c = deepig.config_dict(changed.env_config)
    assert (c["others"], c["reward_mode"], c["auc_weighted_reward"]) == ("alike", "team", True)
    # Naming the checkpoint's own values: no warning, no note.
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        deepig.Trainer(
            **kw, others="ranked", reward_mode="team", auc_weighted_reward=True, collision_penalty=4
        )
    assert "resume:" not in capsys.readouterr().err


def test_ctrl_c_stops_cleanly_and_saves(tmp_path):
    t = deepig.Trainer(
        task="boxes", robots=1, minutes=2, out=tmp_path, progress=False, eval_episodes=2, **SMALL
    )
    timer = threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        t.train()
    assert time.monotonic() - start < 20
    policy = Policy.load(tmp_path / "checkpoint.ckpt")
    np.testing.assert_array_equal(policy.params, t.policy().params)


def test_policy_act_batched_and_decentralised():
    policy = Policy(deepig.nn_init(3, 10, 10), 10, 10)
    rng = np.random.default_rng(0)
    obs = rng.random((2, 3, 1, 10, 10), dtype=np.float32)
    state = policy.initial_state(2, 3)
    actions, (h, c) = policy.act(obs, state)
    assert actions.shape == (2, 3) and h.shape == (2, 3, 256)
    # One Policy instance per robot (decentralised execution) gives the same actions.
    for e in range(2):
        for m in range(3):
            own = Policy(policy.params, 10, 10)
            a, (h1, c1) = own.act(obs[e, m][None], (state[0][e, m][None], state[1][e, m][None]))
            assert a[0] == actions[e, m]
            np.testing.assert_allclose(h1[0], h[e, m], rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="observations must have shape"):
        policy.act(obs[..., :9], state)
    with pytest.raises(ValueError, match="state arrays"):
        policy.act(obs, policy.initial_state(3))


@pytest.mark.parametrize(("hidden", "channels"), [(256, 32), (40, 32), (256, 64)])
def test_policy_to_torch_reproduces_cpp_outputs(hidden, channels):
    """The torch twin computes the C++ network's outputs, at the paper's size, at another
    LSTM size and at another filter count."""
    torch = pytest.importorskip("torch", reason="policy_to_torch needs torch (pip install torch)")
    params = deepig.nn_init(7, 42, 42, hidden, channels)
    policy = Policy(params, hidden=hidden, channels=channels)
    module = deepig.policy_to_torch(policy)
    rng = np.random.default_rng(1)
    obs = rng.random((5, 1, 42, 42), dtype=np.float32)
    h, c = (rng.standard_normal((5, hidden)).astype(np.float32) * 0.1 for _ in range(2))
    out = policy.evaluate_outputs(obs, (h, c))
    with torch.no_grad():
        value, logits, (th, tc) = module(
            torch.from_numpy(obs), (torch.from_numpy(h), torch.from_numpy(c))
        )
    np.testing.assert_allclose(out["value"], value[:, 0].numpy(), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(
        out["log_probs"], torch.log_softmax(logits, 1).numpy(), rtol=1e-4, atol=1e-5
    )
    np.testing.assert_allclose(out["h"], th.numpy(), rtol=1e-4, atol=1e-5)


def test_cli_train_writes_outputs(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "deepig.cli",
            "train",
            "--task",
            "boxes",
            "--robots",
            "2",
            "--agent-steps",
            "1500",
            "--rows",
            "5",
            "--eval-episodes",
            "2",
            "--auc-weighted-reward",
            "--collision-penalty",
            "2.5",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "done:" in r.stdout
    trained_env = json.loads((out / "config.json").read_text())["env"]
    assert trained_env["auc_weighted_reward"] is True and trained_env["collision_penalty"] == 2.5
    for name in ("checkpoint.ckpt", "learning_curve.csv", "learning_curve.png"):
        assert (out / name).exists()
    # Resumed, the weighted reward carries over unless switched off by name.
    for flag, expected in ((None, True), ("--no-auc-weighted-reward", False)):
        again = tmp_path / f"again-{expected}"
        cmd = [sys.executable, "-m", "deepig.cli", "train", "--task", "boxes", "--robots", "2"]
        cmd += ["--agent-steps", "200", "--rows", "5", "--eval-episodes", "1"]
        cmd += ["--resume", str(out / "checkpoint.ckpt"), "--out", str(again)]
        cmd += [flag] if flag else []
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        env = json.loads((again / "config.json").read_text())["env"]
        assert env["auc_weighted_reward"] is expected and env["collision_penalty"] == 2.5
        if flag:
            assert "trained with auc_weighted_reward=True" in r.stderr
    (out / "learning_curve.png").unlink()
    r = subprocess.run(
        [sys.executable, "-m", "deepig.cli", "plot-curve", str(out), "--reference", "meander"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "meander: mean AUC" in r.stdout and (out / "learning_curve.png").exists()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "deepig.cli",
            "baselines",
            "--episodes",
            "5",
            "--planners",
            "random",
            "meander",
            "posterior",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert "| meander |" in r.stdout
    # The boxes-only planner has a number for boxes and none for the Gaussian fields.
    row = next(line for line in r.stdout.splitlines() if line.startswith("| posterior |"))
    assert "+-" in row.split("|")[2] and "n/a (boxes only)" in row.split("|")[3]


def test_bad_trainer_options():
    with pytest.raises(ValueError, match="budget"):
        deepig.Trainer(task="boxes")
    with pytest.raises(ValueError, match="threads"):
        deepig.Trainer(task="boxes", minutes=1, threads=0, progress=False)
    with pytest.raises(ValueError, match="gamma"):
        deepig.Trainer(task="boxes", minutes=1, gamma=2.0, progress=False)
    with pytest.raises(TypeError, match="unknown config field"):
        deepig.Trainer(task="boxes", minutes=1, learning_rate=0.1, progress=False)


def test_hidden_sets_the_lstm_size_end_to_end(tmp_path):
    """hidden=H trains a network with an LSTM of H units: the trainer, its checkpoint, the
    loaded policy, its state arrays and its evaluation all have H, and so has the network
    of ``deepig train --hidden H``; bad sizes are errors naming hidden (the Ray trainer's
    refusal: test_distributed.py; the torch twin: test_policy_to_torch_reproduces_cpp_outputs)."""
    t = deepig.Trainer(
        task="boxes",
        robots=2,
        agent_steps=1500,
        hidden=48,
        out=tmp_path,
        eval_episodes=1,
        progress=False,
        **SMALL,
    )
    assert t.train().hidden == 48
    loaded = Policy.load(tmp_path / "checkpoint.ckpt")
    assert loaded.hidden == 48 and loaded.initial_state(3)[0].shape == (3, 48)
    assert loaded.params.size == sum(int(np.prod(s)) for _, s in deepig.nn_param_specs(10, 10, 48))
    assert np.isfinite(loaded.evaluate(episodes=2)["auc"]).all()
    with pytest.raises(ValueError, match=r"hidden must be in \[1, 1024\]"):
        Policy(loaded.params, 10, 10, hidden=0)
    with pytest.raises(ValueError, match="params"):
        Policy(loaded.params, 10, 10)  # 256 units need more parameters
    # Initialised as PyTorch's LSTMCell(288, H): U(+-1 / sqrt(H)).
    w_hh = Policy(deepig.nn_init(0, 42, 42, 64), hidden=64).named_params()["lstm.weight_hh"]
    assert 0.9 / 8 < np.abs(w_hh).max() <= 1 / 8
    for bad in (0, 1025):
        with pytest.raises(ValueError, match="hidden"):
            deepig.Trainer(task="boxes", agent_steps=100, hidden=bad, progress=False)
    with pytest.raises(TypeError, match="hidden"):
        deepig.Trainer(task="boxes", agent_steps=100, hidden=2.5, progress=False)
    cli = tmp_path / "cli"
    r = subprocess.run(
        [sys.executable, "-m", "deepig.cli", "train", "--task", "boxes", "--rows", "5"]
        + ["--agent-steps", "300", "--eval-episodes", "1", "--hidden", "20", "--out", str(cli)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert Policy.load(cli / "checkpoint.ckpt").hidden == 20


def test_channels_sets_the_filter_count_end_to_end(tmp_path):
    """channels=F trains a network of F filters per convolution: the trainer, its
    checkpoint, the loaded policy and its evaluation all have F, and so has the network of
    ``deepig train --channels F``; bad counts are errors naming channels, in the trainer
    and in Policy (the Ray trainer refuses other counts: test_distributed.py)."""
    t = deepig.Trainer(
        task="boxes",
        robots=2,
        agent_steps=1500,
        channels=40,
        out=tmp_path,
        eval_episodes=1,
        progress=False,
        **SMALL,
    )
    assert t.train().channels == 40
    loaded = Policy.load(tmp_path / "checkpoint.ckpt")
    assert loaded.channels == 40 and loaded.hidden == 256
    specs = deepig.nn_param_specs(10, 10, 256, 40)
    assert loaded.params.size == sum(int(np.prod(s)) for _, s in specs)
    assert dict(specs)["conv3.weight"] == (40, 40, 3, 3)
    assert np.isfinite(loaded.evaluate(episodes=2)["auc"]).all()
    with pytest.raises(ValueError, match=r"channels must be in \[1, 256\]"):
        Policy(loaded.params, 10, 10, channels=0)
    with pytest.raises(ValueError, match="params"):
        Policy(loaded.params, 10, 10)  # 32 filters need fewer parameters
    for bad in (0, 257):
        with pytest.raises(ValueError, match="channels"):
            deepig.Trainer(task="boxes", agent_steps=100, channels=bad, progress=False)
    with pytest.raises(TypeError, match="channels"):
        deepig.Trainer(task="boxes", agent_steps=100, channels=2.5, progress=False)
    with pytest.raises(ValueError, match="channels"):
        deepig.nn_init(0, 42, 42, 256, 0)
    cli = tmp_path / "cli"
    r = subprocess.run(
        [sys.executable, "-m", "deepig.cli", "train", "--task", "boxes", "--rows", "5"]
        + ["--agent-steps", "300", "--eval-episodes", "1", "--channels", "8", "--out", str(cli)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stderr
    assert Policy.load(cli / "checkpoint.ckpt").channels == 8


def test_one_evaluation_loop_for_policies_and_planners():
    """A learned Policy runs through the planners' loop and matches the C++ evaluator."""
    policy = Policy(deepig.nn_init(2))
    env = deepig.VecEnv(num_envs=4, num_robots=2, nt=40)
    looped = deepig.planners.run_episodes(policy, env, seed=300)
    fast = policy.evaluate(episodes=4, seed=300, num_robots=2, nt=40)
    np.testing.assert_allclose(looped["auc"], fast["auc"], rtol=1e-12)
    np.testing.assert_array_equal(looped["collisions"], fast["collisions"])
