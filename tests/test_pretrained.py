"""The agents shipped in the package: load, verify, and be better than a random walk."""

from __future__ import annotations

import shutil

import deepig
import numpy as np
import pytest
from deepig import shipped as pt


def test_the_package_ships_agents_with_their_records() -> None:
    names = pt.available()
    assert "boxes-n1" in names
    for name in names:
        info = pt.info(name)
        assert info["name"] == name and info["env_steps"] > 0 and info["trained_on"]
        curve = deepig.read_learning_curve(pt.curve_path(name))
        assert len(curve["mean_auc"]) >= 2
        policy = pt.load_named(name)
        assert policy.metadata["task"] == info["task"]
        assert policy.metadata["robots"] == info["robots"]
        assert policy.metadata["env"]["estimator"] == info["estimator"]


def test_pretrained_loads_by_task_and_beats_a_random_walk() -> None:
    policy = deepig.pretrained("boxes", robots=1)
    assert policy.metadata["name"] == "boxes-n1"
    ev = deepig.evaluate({"agent": policy, "random": "random"}, episodes=50, seed=777)
    # A trained agent, not a fresh network: clearly better than the random walk.
    assert ev["agent"].auc_mean < 0.95 * ev["random"].auc_mean


def test_a_corrupted_shipped_checkpoint_is_rejected(tmp_path) -> None:
    src = pt.AGENTS_DIR / "boxes-n1.ckpt"
    bad = tmp_path / "bad.ckpt"
    shutil.copyfile(src, bad)
    data = bytearray(bad.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad.write_bytes(bytes(data))
    with pytest.raises(ValueError):
        deepig.Policy.load(bad)
    cut = tmp_path / "cut.ckpt"
    cut.write_bytes(src.read_bytes()[:1000])
    with pytest.raises(ValueError):
        deepig.Policy.load(cut)
    # The shipped file itself verifies and matches the learning curve's network size.
    assert np.asarray(deepig.Policy.load(src).params).size == sum(
        int(np.prod(s)) for _, s in deepig.nn_param_specs()
    )


def test_unknown_agents_name_what_ships() -> None:
    with pytest.raises(ValueError, match="shipped agents: .*boxes-n1"):
        deepig.pretrained("boxes", robots=9)
    with pytest.raises(ValueError, match="estimator must be"):
        deepig.pretrained("boxes", estimator="kalman")


def test_shipped_boxes_agent_beats_the_meander() -> None:
    """The shipped boxes-n1 (RESULTS.md, "Learning study", section 25): 0.80 of the
    meander's AUC on 1000 fresh episodes; on 100 others it must stay clearly below the
    meander, evaluated in the egocentric view it was trained in."""
    policy = deepig.pretrained("boxes", robots=1)
    assert policy.metadata["env"]["view"] == "egocentric"
    ev = deepig.evaluate({"agent": policy, "meander": "meander"}, episodes=100, seed=4242)
    assert ev["agent"].auc_mean < 0.95 * ev["meander"].auc_mean


def test_env_config_is_the_policys_own_environment_and_what_evaluate_runs() -> None:
    policy = pt.load_named("boxes-n2")
    own = deepig.config_dict(policy.env_config())
    trained = policy.metadata["env"]
    assert own["num_robots"] == 2 and own["generator"] == trained["generator"]
    assert (own["view"], own["others"]) == (trained["view"], trained["others"])
    other = deepig.config_dict(policy.env_config("gaussian", num_robots=3, others="ranked"))
    assert other["generator"] == "gaussian" and other["num_robots"] == 3
    assert other["others"] == "ranked" and other["view"] == trained["view"]
    assert (other["obs_height"], other["obs_width"]) == (policy.in_height, policy.in_width)
    # evaluate() runs the training environment (less its seed) with 3 robots, built here
    # by hand from the metadata: the same episodes give the same AUCs.
    fields = {k: v for k, v in trained.items() if k in deepig.CONFIG_FIELDS and k != "seed"}
    by_hand = deepig.make_config(**{**fields, "num_robots": 3})
    seeds = list(range(5, 9))
    by_config = deepig._core.evaluate_policy(policy.core, by_hand, seeds, True)
    np.testing.assert_array_equal(
        policy.evaluate(episodes=4, seed=5, num_robots=3)["auc"], by_config["auc"]
    )
    # deepig.evaluate gives the policy its own picture over the caller's (the task is
    # shared by every method there); Policy.env_config lets the caller's win.
    from deepig.evaluate import _policy_config

    shared = deepig.config_dict(_policy_config(policy, {"num_robots": 3, "view": "global"}))
    assert shared["view"] == trained["view"] == "egocentric" and shared["num_robots"] == 3
    assert deepig.config_dict(policy.env_config(view="global"))["view"] == "global"
    bare = deepig.Policy(policy.params, policy.in_height, policy.in_width)  # no metadata
    assert deepig.config_dict(_policy_config(bare, {"view": "egocentric"}))["view"] == "global"
    assert bare.observation_fields() == {
        "obs_height": policy.in_height,
        "obs_width": policy.in_width,
    }
