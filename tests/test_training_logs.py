"""Training statistics in curve rows, TensorBoard logs, and the new trainer options."""

import math
import struct

import deepig
import numpy as np
import pytest

STAT_KEYS = ("entropy", "policy_loss", "value_loss", "value_error", "grad_norm", "mean_reward")


def _read_scalars(logdir):
    """Every scalar of the TFRecord event files in ``logdir``: {tag: [(step, value)]}."""
    from tensorboardX.proto.event_pb2 import Event

    out = {}
    for path in sorted(logdir.glob("events.out.tfevents.*")):
        data = path.read_bytes()
        pos = 0
        while pos < len(data):
            (length,) = struct.unpack("<Q", data[pos : pos + 8])
            record = data[pos + 12 : pos + 12 + length]
            pos += 12 + length + 4
            event = Event.FromString(record)
            for v in event.summary.value:
                out.setdefault(v.tag, []).append((event.step, v.simple_value))
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    tr = deepig.Trainer(
        task="boxes",
        robots=2,
        threads=2,
        units=2,
        agent_steps=40_000,
        eval_interval=1.0,
        eval_episodes=4,
        progress=False,
        out=out,
        tensorboard=out / "tb",
        preset="paper",
        rows=6,
        cols=6,
        nt=40,
    )
    tr.train()
    # tensorboardX writes events from a background thread; close() waits for it, so the
    # file is complete before the tests read it.
    tr.tensorboard.close()
    return tr, out


def test_rows_carry_training_statistics(run):
    tr, _ = run
    trained = [r for r in tr.rows if r["train_updates"] > 0]
    assert len(trained) >= 2
    for r in trained:
        # Entropy of a 4-action policy lies in (0, log 4]; an untrained one is near log 4.
        assert 0 < r["entropy"] <= math.log(4) + 1e-9
        assert r["value_loss"] >= 0 and r["value_error"] >= 0 and r["grad_norm"] > 0
        assert 0 <= r["train_collision_rate"] <= 1
        assert r["steps_per_second"] > 0
        assert all(math.isfinite(r[k]) for k in STAT_KEYS)
    # The IG reward is >= 0 and a collision is -1, so the mean reward lies in [-1, 1] and
    # here, with two robots on 6 x 6, the first rows see collisions during training.
    assert any(r["train_collision_rate"] > 0 for r in trained)
    # Two robots on 6 x 6 meet, and an untrained policy puts about a quarter of its mass on
    # each move, some of them unsafe (docs/training.md, "Learned avoidance").
    assert all(0 <= r["unsafe_mass"] <= 1 for r in trained)
    assert any(r["unsafe_mass"] > 0 for r in trained)
    # Robot-steps summarised add up to the agent-steps trained (the first row has none).
    assert sum(r["train_robot_steps"] for r in tr.rows) == tr.agent_steps


def test_curve_csv_has_the_statistics(run):
    _, out = run
    curve = deepig.read_learning_curve(out / "learning_curve.csv")
    for key in STAT_KEYS + ("steps_per_second", "train_collision_rate", "unsafe_mass"):
        assert key in curve
    assert curve["entropy"][0] == 0.0 and curve["entropy"][-1] > 0


def test_tensorboard_has_every_row(run):
    tr, out = run
    scalars = _read_scalars(out / "tb")
    auc = dict(scalars["eval/auc_mean"])
    assert sorted(auc) == sorted(r["env_steps"] for r in tr.rows)
    for r in tr.rows:
        assert auc[r["env_steps"]] == pytest.approx(r["mean_auc"], rel=1e-6)
    entropy = dict(scalars["train/entropy"])
    for r in tr.rows:
        if r["train_updates"] > 0:
            assert entropy[r["env_steps"]] == pytest.approx(r["entropy"], rel=1e-6)
    for tag in (
        "train/grad_norm",
        "train/value_loss",
        "train/unsafe_mass",
        "perf/agent_steps_per_second",
    ):
        assert tag in scalars


def test_reward_scale_scales_the_value_targets():
    """With gamma 0 the value target is the scaled reward: a longer run at reward_scale
    100 ends with a much larger value loss than at 1 for the same rewards' statistics."""
    losses = {}
    for scale in (1.0, 100.0):
        tr = deepig.Trainer(
            task="boxes",
            threads=1,
            units=2,
            agent_steps=6_000,
            eval_episodes=0,
            progress=False,
            preset="paper",
            gamma=0.0,
            reward_scale=scale,
            eval_interval=1e6,
        )
        tr.train()
        last = tr.rows[-1]
        losses[scale] = (last["value_loss"], last["mean_reward"])
    # mean_reward is reported before scaling: both runs see rewards of the same size.
    assert losses[100.0][1] == pytest.approx(losses[1.0][1], rel=0.5)
    assert losses[100.0][0] > 100 * losses[1.0][0]


@pytest.mark.parametrize(
    "options, match",
    [
        (dict(epochs=0), "epochs"),
        (dict(epochs=101), "epochs"),
        (dict(clip_ratio=0.0), "clip_ratio"),
        (dict(reward_scale=0.0), "reward_scale"),
        (dict(reward_scale=float("nan")), "reward_scale"),
    ],
)
def test_bad_trainer_options_name_themselves(options, match):
    with pytest.raises(ValueError, match=match):
        deepig.Trainer(agent_steps=10, progress=False, **options)


def test_normalize_advantage_must_be_a_bool():
    with pytest.raises(TypeError, match="normalize_advantage"):
        deepig.Trainer(agent_steps=10, progress=False, normalize_advantage=1)


def test_several_epochs_make_one_update_per_epoch():
    tr = deepig.Trainer(
        task="boxes",
        threads=1,
        units=2,
        agent_steps=2_000,
        eval_episodes=0,
        progress=False,
        preset="paper",
        epochs=3,
        tmax=20,
        nt=40,
        eval_interval=1e6,
    )
    tr.train()
    # Rollouts of 20 steps x 2 units (one robot): 40 agent-steps each, 3 updates each.
    rollouts = tr.agent_steps // 40
    assert tr.updates == 3 * rollouts
    assert np.isfinite(tr.policy().params).all()


def test_plot_training_stats_adds_the_team_panels(tmp_path):
    """Curves with a nonzero unsafe_mass add two panels (training collisions, unsafe mass);
    a curve without the column (an older run) is drawn beside them; one-robot curves,
    whose team statistics are 0, keep the eight panels."""
    from deepig import plots
    from PIL import Image

    base = ("wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate,steps_per_second,"
            "entropy,policy_loss,value_loss,value_error,grad_norm,mean_reward,"
            "train_collision_rate")
    old = tmp_path / "old.csv"
    old.write_text(base + "\n0,0,0,20,1,0,0,0,0,0,0,0,0,0\n1,100,5,19,1,0,9,1.2,0,0.1,0.1,3,0,0\n")
    new = tmp_path / "new.csv"
    new.write_text(base + ",unsafe_mass\n0,0,0,20,1,0,0,0,0,0,0,0,0,0,0\n"
                   "1,100,5,19,1,0,9,1.2,0,0.1,0.1,3,0,0.01,0.2\n")
    alone = tmp_path / "alone.csv"
    alone.write_text(base + ",unsafe_mass\n0,0,0,20,1,0,0,0,0,0,0,0,0,0,0\n"
                     "1,100,5,19,1,0,9,1.2,0,0.1,0.1,3,0,0,0\n")
    wide = plots.plot_training_stats({"old": old, "new": new}, tmp_path / "wide.png")
    narrow = plots.plot_training_stats({"one robot": alone}, tmp_path / "narrow.png")
    w_wide, h_wide = Image.open(wide).size
    w_narrow, h_narrow = Image.open(narrow).size
    assert h_wide == h_narrow
    assert w_wide / w_narrow == pytest.approx(17.5 / 14, rel=0.02)  # 2 x 5 against 2 x 4


def test_plot_training_stats_adds_the_teacher_panel(tmp_path):
    """A curve trained with a teacher (nonzero teacher_prob) adds its panel: nine panels
    in 2 x 5 against the eight in 2 x 4 of the same curve without a teacher."""
    from deepig import plots
    from PIL import Image

    header = ("wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate,steps_per_second,"
              "entropy,policy_loss,value_loss,value_error,grad_norm,mean_reward,"
              "train_collision_rate,unsafe_mass,teacher_prob\n")
    first = "0,0,0,20,1,0,0,0,0,0,0,0,0,0,0,0\n"
    taught, plain = tmp_path / "taught.csv", tmp_path / "plain.csv"
    taught.write_text(header + first + "1,100,5,19,1,0,9,1.2,0,0.1,0.1,3,0,0,0,0.4\n")
    plain.write_text(header + first + "1,100,5,19,1,0,9,1.2,0,0.1,0.1,3,0,0,0,0\n")
    wide = plots.plot_training_stats({"taught": taught}, tmp_path / "wide.png")
    narrow = plots.plot_training_stats({"plain": plain}, tmp_path / "narrow.png")
    assert Image.open(wide).size[0] / Image.open(narrow).size[0] == pytest.approx(
        17.5 / 14, rel=0.02
    )
