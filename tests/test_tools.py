"""Tests of the research tools in tools/ that compute results (not only print them)."""

from __future__ import annotations

import sys
from pathlib import Path

import deepig
import numpy as np
import pytest
from deepig import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
from average_weights import average  # noqa: E402


def _policy(value: float, steps: int, h: int = 6, w: int = 6) -> deepig.Policy:
    size = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(h, w))
    params = np.full(size, value, np.float32)
    params[0] = steps  # tells the checkpoints apart beyond their mean
    return deepig.Policy(params, h, w, {"env_steps": steps, "name": f"at {steps}"})


def test_average_is_the_mean_of_the_checkpoints_in_training_order(tmp_path):
    """The averaged policy's parameters are the element-wise mean (hand-computed); its
    metadata is the last checkpoint's by agent-steps, whatever the file names, with the
    counters of the checkpoints it averaged."""
    paths = []
    for name, value, steps in (("b", 1.0, 300), ("a", 4.0, 100), ("c", -2.0, 200)):
        paths.append(_policy(value, steps).save(tmp_path / f"{name}.ckpt"))
    avg = average(paths)
    expected = np.full(avg.params.size, (1.0 + 4.0 - 2.0) / 3, np.float32)
    expected[0] = (300 + 100 + 200) / 3
    np.testing.assert_allclose(avg.params, expected, rtol=1e-6)
    assert avg.metadata["name"] == "at 300"
    assert avg.metadata["averaged_from"] == {"checkpoints": 3, "env_steps": [100, 200, 300]}


def test_average_keeps_the_lstm_size(tmp_path):
    """Networks of 40 LSTM units average into one of 40 units (and not into the default
    256); a 40-unit and a 41-unit network cannot be averaged."""
    size = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(6, 6, 40))
    paths = [
        deepig.Policy(np.full(size, v, np.float32), 6, 6, {"env_steps": i}, hidden=40).save(
            tmp_path / f"{i}.ckpt"
        )
        for i, v in enumerate((1.0, 3.0))
    ]
    avg = average(paths)
    assert avg.hidden == 40
    np.testing.assert_allclose(avg.params, 2.0)
    other = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(6, 6, 41))
    paths.append(deepig.Policy(np.zeros(other, np.float32), 6, 6, hidden=41).save(tmp_path / "x"))
    with pytest.raises(ValueError, match="different sizes"):
        average(paths)


def test_average_refuses_networks_of_different_sizes(tmp_path):
    """Checkpoints of different observation sizes cannot be averaged: a ValueError."""
    a = _policy(1.0, 1).save(tmp_path / "a.ckpt")
    b = _policy(1.0, 2, 8, 8).save(tmp_path / "b.ckpt")
    with pytest.raises(ValueError, match="different sizes"):
        average([a, b])
    with pytest.raises(ValueError, match="at least one"):
        average([])


def test_widened_network_computes_what_the_original_did(tmp_path):
    """tools/widen_network.py: an LSTM of 40 units widened to 72 gives the same values,
    log-probabilities and (old units') LSTM state over six recurrent steps; the new units
    are drawn (they are live) but nothing reads them yet; the result saves and loads at
    its new size and records where it came from."""
    from widen_network import widen

    rng = np.random.default_rng(2)
    params = deepig.nn_init(4, 42, 42, 40)
    params = params + rng.normal(0.0, 0.05, params.shape).astype(np.float32)
    small = deepig.Policy(params, metadata={"name": "small"}, hidden=40)
    wide = widen(small, 72, seed=3)
    assert (wide.hidden, small.hidden) == (72, 40)
    assert wide.metadata["widened_from"] == [{"hidden": 40, "seed": 3}]
    assert widen(wide, 80, seed=4).metadata["widened_from"][-1] == {"hidden": 72, "seed": 4}
    named = wide.named_params()
    w_hh = named["lstm.weight_hh"].reshape(4, 72, 72)
    assert not w_hh[:, :40, 40:].any() and w_hh[:, 40:, :].any()
    assert not named["actor_linear.weight"][:, 40:].any()
    assert not named["critic_linear.weight"][:, 40:].any()
    s_small, s_wide = small.initial_state(8), wide.initial_state(8)
    for _ in range(6):
        obs = rng.random((8, 1, 42, 42), dtype=np.float32)
        a, b = small.evaluate_outputs(obs, s_small), wide.evaluate_outputs(obs, s_wide)
        np.testing.assert_allclose(b["log_probs"], a["log_probs"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["value"], a["value"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["h"][:, :40], a["h"], rtol=1e-5, atol=1e-6)
        assert np.abs(b["h"][:, 40:]).max() > 1e-3  # the new units carry a signal
        s_small, s_wide = (a["h"], a["c"]), (b["h"], b["c"])
    from widen_network import new_unit_use

    use = new_unit_use(wide, 40, episodes=1)  # nothing reads the new units yet
    assert use["logit_spread_new"] == 0.0 and use["greedy_changed"] == 0.0
    assert use["logit_spread_old"] > 0.0 and use["robot_steps"] == wide.env_config().nt
    back = deepig.Policy.load(wide.save(tmp_path / "wide.ckpt"))
    assert back.hidden == 72 and np.array_equal(back.params, wide.params)
    with pytest.raises(ValueError, match="hidden"):
        widen(small, 39)


def test_a_widened_network_trains_at_its_new_size(tmp_path):
    """Resuming a widened checkpoint trains the wide network (its size is taken from the
    checkpoint) and grows the heads' weights from the new units away from zero; asking
    the resumed run for another size is a ValueError naming hidden."""
    from widen_network import widen

    path = widen(deepig.Policy(deepig.nn_init(1, 42, 42, 16), hidden=16), 24).save(
        tmp_path / "w.ckpt"
    )
    trainer = deepig.Trainer(
        task="boxes", robots=1, resume=path, agent_steps=3000, threads=1, units=2, eval_episodes=1
    )
    policy = trainer.train()
    assert policy.hidden == 24
    assert np.abs(policy.named_params()["actor_linear.weight"][:, 16:]).max() > 0
    with pytest.raises(ValueError, match="hidden: the checkpoint's LSTM has 24 units"):
        deepig.Trainer(task="boxes", robots=1, resume=path, agent_steps=100, hidden=256)
